# An impact: case III's arms and pads driven into each other at speed, for collision detection
# (docs/detection.md). The motion of case III (joint 1 +r(t), joint 2 -r(t): the tips move
# towards each other) with a quintic rise from 1 s to r = 38 deg in 1.5 s: the pads meet at
# r = 37 deg at 2.28 s while the joints still turn at 0.21 rad/s (case III: 0.062 rad/s), on a
# contact 20 times stiffer than the default. The reference stops 1 deg past the touch, so the
# arms press with 1.2 N m on joint 1 (one that pushes on into a stiff contact drives the joints
# into their limits and the arms buckle: paper_III.yaml); from 5 s both return home in 1 s.
# The true joint-1 torque passes 0.1 N m 15 ms after the first touch.
robot:
  urdf: urdf/dual_arm.urdf
  arms: [{name: left, tip: left_ee}, {name: right, tip: right_ee}]
sim:
  initial_positions:
    left: [-1.5707963267948966, 1.5707963267948966, -0.7853981633974483]
    right: [-1.5707963267948966, 1.5707963267948966, -0.7853981633974483]
  # The pads: 2 cm spheres at the end-effector origins; Hunt-Crossley k = 1e4 N/m^1.5.
  contact:
    enabled: true
    pairs: [{a: left_ee, b: right_ee, radius_a: 0.02, radius_b: 0.02}]
    stiffness: 1.0e4
scenario:
  duration_s: 7.0
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: quintic, start_s: 1.0, amplitude_rad: 0.6632251157578453, time_constant_s: 1.5}, {shape: quintic, start_s: 5.0, amplitude_rad: -0.6632251157578453, time_constant_s: 1.0}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: quintic, start_s: 1.0, amplitude_rad: -0.6632251157578453, time_constant_s: 1.5}, {shape: quintic, start_s: 5.0, amplitude_rad: 0.6632251157578453, time_constant_s: 1.0}]}
    left_joint_3: {initial_rad: -0.7853981633974483}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: quintic, start_s: 1.0, amplitude_rad: 0.6632251157578453, time_constant_s: 1.5}, {shape: quintic, start_s: 5.0, amplitude_rad: -0.6632251157578453, time_constant_s: 1.0}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: quintic, start_s: 1.0, amplitude_rad: -0.6632251157578453, time_constant_s: 1.5}, {shape: quintic, start_s: 5.0, amplitude_rad: 0.6632251157578453, time_constant_s: 1.0}]}
    right_joint_3: {initial_rad: -0.7853981633974483}
