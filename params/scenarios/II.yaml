# Case II: the same motion; the simulator applies 2 N at each end effector, perpendicular to
# link 3, once joint 1 has moved 36.5 deg (the paper's trigger, at about 4.9 s).
# Joint 1 rises by r(t) and joint 2 by -r(t), so links 2 and 3 keep their orientation (link 3
# tilted 45 deg down) and the tips move towards each other; r is the paper's near-exponential
# rise (Fig. 4) with time constant 1.12 s: 37 deg at 5 s, 95 % by 7 s. The pads touch at r = 37 deg.
# The simulator side of the case (contact on/off, external force) is SimParams::with_case.
scenario:
  duration_s: 12.0
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.12}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.12}]}
    left_joint_3: {initial_rad: -0.7853981633974483}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.12}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.12}]}
    right_joint_3: {initial_rad: -0.7853981633974483}
