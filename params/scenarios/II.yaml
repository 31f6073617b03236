# Case II: the same motion; the simulator applies 2 N at each end effector, perpendicular to
# link 3 (0.4 N m at the last joint), once joint 1 has moved 36.5 deg (the paper's trigger).
# Joint 1 rises by r(t) and joint 2 by -r(t), so links 2 and 3 stay horizontal and the tips
# move towards each other. The simulator side of the case is SimParams::with_case (src/sim).
scenario:
  duration_s: 12.0
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.28}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.28}]}
    left_joint_3: {initial_rad: 0.0}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.28}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.28}]}
    right_joint_3: {initial_rad: 0.0}
