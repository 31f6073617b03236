# Case IV: rise and fall. The rise to 45 deg pushes the pads together from about 5 s with a
# rising force; at 7 s both arms back off by 10 deg in 0.3 s, removing the force.
# Joint 1 rises by r(t) and joint 2 by -r(t), so links 2 and 3 stay horizontal and the tips
# move towards each other. The simulator side of the case is SimParams::with_case (src/sim).
scenario:
  duration_s: 10.0
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.28}, {shape: quintic, start_s: 7.0, amplitude_rad: -0.17453292519943295, time_constant_s: 0.3}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.28}, {shape: quintic, start_s: 7.0, amplitude_rad: 0.17453292519943295, time_constant_s: 0.3}]}
    left_joint_3: {initial_rad: 0.0}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7853981633974483, time_constant_s: 1.28}, {shape: quintic, start_s: 7.0, amplitude_rad: -0.17453292519943295, time_constant_s: 0.3}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7853981633974483, time_constant_s: 1.28}, {shape: quintic, start_s: 7.0, amplitude_rad: 0.17453292519943295, time_constant_s: 0.3}]}
    right_joint_3: {initial_rad: 0.0}
