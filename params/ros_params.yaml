# ROS 2 parameters of the two nodes of package smcspo, in the params-file layout that
# `--ros-args --params-file FILE` and launch files (`<param from="FILE"/>`) take. The values are
# the nodes' built-in defaults (tests/ros2/test_nodes_interop.py checks both: that the nodes
# come up with these values, and that a node started without this file has the same ones).
#
# Left out on purpose:
# - file paths (robot_description_file, control_params_file, sim_params_file): their defaults
#   are the package's own urdf/ and params/ files, found from the working directory or the
#   build's source tree; launch/smcspo.launch.xml sets them from $(find-pkg-share smcspo).
#   An empty robot_description_file makes the node wait for /robot_description instead.
# - joints (both nodes): empty by default, meaning the model's joint order
#   (left_joint_1..3, right_joint_1..3); rcl's YAML parser cannot read an empty list ([]), so
#   write it only with names, e.g. joints: [right_joint_1, ..., left_joint_3].
# - stats_file (simulator): empty by default (no statistics file).
# - loop_period (simulator): 0 by default (the scenario runs once); launch_scripts/soak.sh sets
#   it to run case IV again and again.

# Shared by every node started with this file.
/**:
  ros__parameters:
    # Paper case I..IV: the controller follows its reference, the simulator applies its
    # contact and external force. Keep both nodes on the same case.
    scenario: "IV"
    # Arms as NAME:TIP_LINK; NAME gives the topics NAME_arm/reaction_wrench and the wrench
    # frame is TIP_LINK.
    arms: ["left:left_ee", "right:right_ee"]

smcspo_controller:
  ros__parameters:
    # Startup only: model (tau = M(q) a3 u + h from the URDF) | paper (the paper's eq 28-30).
    decoupling: "model"
    # Live: spo (tau_ext = M psi, the paper's method) | momentum (generalized momentum observer).
    estimator: "spo"
    # Live, all joints, the design rule of eq 27 (see params/control.yaml):
    lambda_d: 120.0   # observer bandwidth (rad/s), 1 .. 1e4
    eps0: 0.01        # observer boundary layer (rad), 1e-6 .. 10
    eps: 1.0          # controller boundary layer (rad/s), 1e-6 .. 1e3
    # No valid joint_states for this long (s, wall clock): hold the safe command.
    state_timeout: 0.05
    # The safe command: gravity (compensation at the last measured position) | zero.
    safe_command: "gravity"

dual_arm_sim:
  ros__parameters:
    # realtime: publish joint_states at rate_hz | lockstep: one step per received command.
    mode: "realtime"
    rate_hz: 1000.0           # joint_states rate in real time (Hz), 1 .. 10000
    # Hold the last effort command this long (s), then apply zero effort.
    command_timeout: 0.1
    # Encoder noise on joint_states (amplitude, hold time and seed from the sim params file).
    noise: true
