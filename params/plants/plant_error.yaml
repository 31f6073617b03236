# A plant that is not the model (issue 13), for the paper's arm: an overlay for any preset on
# urdf/dual_arm.urdf (I-IV), given on top of it with --params, e.g.
#   smcspo scenario I --params params/plants/plant_error.yaml --noise off
#   smcspo scenario IV --params params/plants/plant_error.yaml --noise off
# (the ROS simulator node: sim_params_file:=<this file>). The controller keeps the preset's model
# (urdf/dual_arm.urdf, no friction); the simulated plant has
# - link 3 of both arms 10 % heavier and a 0.1 kg payload at each end effector
#   (urdf/dual_arm_plant_error.urdf: its header says what differs);
# - joint friction on every joint, tau_f = -b qd - c tanh(qd / v_s): viscous b = 0.05 N m s/rad,
#   Coulomb c = 0.1 N m, smoothed over v_s = 0.05 rad/s (no Stribeck term).
# The explicit integrator stays stable: near rest friction acts as a damping b + c/v_s, and
# (b + c/v_s) dt / I_min = (0.05 + 2) * 0.001 / 4.6e-3 = 0.45 < 1 (I_min: link 3 about joint 3).
# What it does to the estimates: docs/plants.md. The true external torque is still only the
# contact's.
sim:
  plant_urdf: urdf/dual_arm_plant_error.urdf
  friction:
    viscous: 0.05        # N m s/rad
    coulomb: 0.1         # N m
    stribeck: 0.0        # N m
    velocity_scale: 0.05 # rad/s
