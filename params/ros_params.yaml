# ROS 2 parameters of the two nodes of package smcspo, in the params-file layout that
# `--ros-args --params-file FILE` and launch files (`<param from="FILE"/>`) take.
# Generated from the nodes' parameter tables (src/param_docs.rs; a test keeps it so):
# the values are the nodes' defaults. Left out: file paths (their defaults are the
# package's own files), empty strings and lists (rcl cannot read `[]`), and the
# parameters whose defaults are the core's files (control.yaml: decoupling, estimator,
# lambda_d, eps0, eps; sim.yaml: noise), so that this file and those cannot disagree:
# set them here, or with -p, to override the core file.

# Shared by every node started with this file.
/**:
  ros__parameters:
    # preset (params/scenarios/: I..IV, baxter, hold) or a YAML path
    scenario: "IV"
    # hold this CPU wake-up latency (µs, /dev/cpu_dma_latency) while running; -1: none
    cpu_dma_latency_us: 0
    # outputs: reliable | best_effort
    qos_reliability: "reliable"
    # outputs: volatile | transient_local
    qos_durability: "volatile"
    # outputs: keep-last depth
    qos_depth: 10

smcspo_controller:
  ros__parameters:
    # no valid joint_states for this long (s, wall clock): the safe command
    state_timeout: 0.05
    # while stale: gravity (compensation at the last position) | zero
    safe_command: "gravity"

dual_arm_sim:
  ros__parameters:
    # realtime (joint_states at rate_hz) | lockstep (one step per command)
    mode: "realtime"
    # joint_states rate in real time (Hz)
    rate_hz: 1000.0
    # hold the last effort this long (s), then zero
    command_timeout: 0.1
    # real time: restart the world at t = 0 every this many s (0: never)
    loop_period: 0.0
    # lockstep: joint_states readers to await before the first step
    lockstep_subscribers: 1
    # ramp (s) of ~/apply_wrench and ~/clear_wrenches
    apply_wrench_ramp: 0.1
