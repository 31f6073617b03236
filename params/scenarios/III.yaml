# Case III: the end effectors collide at about 5.4 s and press together while the reference
# rises to 43 deg; at 9 s both arms return home in 1 s, so the contact is gone before 10 s.
# Joint 1 rises by r(t) and joint 2 by -r(t), so links 2 and 3 keep their orientation (link 3
# tilted 45 deg down) and the tips move towards each other; r is the paper's near-exponential
# rise (Fig. 4) with time constant 1.12 s: 37 deg at 5 s, 95 % by 7 s. The pads touch at r = 37 deg.
# The paper's dual 3-link arm (urdf/dual_arm.urdf): links 1-3 of each arm, the end effector's
# origin at the 2 cm contact pad (docs/geometry.md).
robot:
  urdf: urdf/dual_arm.urdf
  arms: [{name: left, tip: left_ee}, {name: right, tip: right_ee}]
sim:
  # Home: link 1 hanging down, link 2 horizontal towards the other arm, link 3 (the hand) tilted
  # 45 deg down; the tips are 0.281 m apart at z = 0.059 m. The references start here.
  initial_positions:
    left: [-1.5707963267948966, 1.5707963267948966, -0.7853981633974483]
    right: [-1.5707963267948966, 1.5707963267948966, -0.7853981633974483]
  # The pads: 2 cm spheres at the end-effector origins, touching at r = 37 deg.
  contact:
    enabled: true
    pairs: [{a: left_ee, b: right_ee, radius_a: 0.02, radius_b: 0.02}]
scenario:
  duration_s: 12.0
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7504915783575618, time_constant_s: 1.12}, {shape: quintic, start_s: 9.0, amplitude_rad: -0.7504915783575618, time_constant_s: 1.0}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7504915783575618, time_constant_s: 1.12}, {shape: quintic, start_s: 9.0, amplitude_rad: 0.7504915783575618, time_constant_s: 1.0}]}
    left_joint_3: {initial_rad: -0.7853981633974483}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7504915783575618, time_constant_s: 1.12}, {shape: quintic, start_s: 9.0, amplitude_rad: -0.7504915783575618, time_constant_s: 1.0}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7504915783575618, time_constant_s: 1.12}, {shape: quintic, start_s: 9.0, amplitude_rad: 0.7504915783575618, time_constant_s: 1.0}]}
    right_joint_3: {initial_rad: -0.7853981633974483}
