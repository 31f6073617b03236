# Case II, as the paper states it (section 4.2): "External force is applied at the joint actuator
# of the end effector" once "the input trajectory is greater than 36.5 degrees": a torque
# disturbance on each arm's joint 3 (the end effector's joint), started when the REFERENCE of
# joint 1 has moved 36.5 deg (at 4.893 s), no collision. The end-effector force of our earlier
# case II is II_force.yaml.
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
  # -0.4 N m at each joint 3 (what II_force's 2 N puts on joint 3), raised-cosine ramp of 0.2 s;
  # the paper gives no magnitude (the `paper` presets size it to its 0.035 N m estimate). The
  # start is set by scenario.reference_starts below (time_s here is replaced).
  joint_torques:
    - {joint: left_joint_3, torque: -0.4, start: {time_s: 0.0}, ramp_s: 0.2}
    - {joint: right_joint_3, torque: -0.4, start: {time_s: 0.0}, ramp_s: 0.2}
scenario:
  duration_s: 12.0
  # The paper's trigger: the reference (not the true position) of joint 1 past 36.5 deg
  # (0.6370 rad) from its start, solved from the reference when the parameters are read.
  reference_starts:
    - {profile: joint_torques, index: 0, joint: left_joint_1, above_rad: 0.6370451769779303}
    - {profile: joint_torques, index: 1, joint: right_joint_1, above_rad: 0.6370451769779303}
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.12}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.12}]}
    left_joint_3: {initial_rad: -0.7853981633974483}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.12}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.12}]}
    right_joint_3: {initial_rad: -0.7853981633974483}
