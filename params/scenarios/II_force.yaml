# Case II_force: our case II before it followed the paper (II.yaml): the same motion; the
# simulator applies 2 N at each end effector itself, perpendicular to link 3, once the TRUE
# joint 1 has moved 36.5 deg (at about 4.9 s). The paper applies a torque at the end effector's
# joint actuator, triggered by the reference: that is II.yaml.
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
  # No contact: the reference would drive the pads into each other from r = 37 deg.
  contact:
    enabled: false
  # 2 N along each end effector's -z (perpendicular to link 3 in the arm's plane, down and away
  # from the other arm while the hand is tilted 45 deg down: -0.4 N m at joint 3), from when the
  # TRUE position of the arm's joint 1 has moved 36.5 deg (0.6370 rad) from its initial value
  # (latched), raised-cosine ramp of 0.2 s.
  external:
    - {link: left_ee, frame: link, force: [0.0, 0.0, -2.0], start: {joint: left_joint_1, above_rad: 0.6370451769779303}, ramp_s: 0.2}
    - {link: right_ee, frame: link, force: [0.0, 0.0, -2.0], start: {joint: right_joint_1, above_rad: 0.6370451769779303}, ramp_s: 0.2}
scenario:
  duration_s: 12.0
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.12}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.12}]}
    left_joint_3: {initial_rad: -0.7853981633974483}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.12}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.12}]}
    right_joint_3: {initial_rad: -0.7853981633974483}
