# Case III: the end effectors collide. The rise to 41 deg drives the pads together at about
# 37 deg (t = 5 s); at 9 s both arms return home in 1.5 s, so the contact is gone before 10 s.
# Joint 1 rises by r(t) and joint 2 by -r(t), so links 2 and 3 stay horizontal and the tips
# move towards each other. The simulator side of the case is SimParams::with_case (src/sim).
scenario:
  duration_s: 12.0
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7155849933176751, time_constant_s: 1.28}, {shape: quintic, start_s: 9.0, amplitude_rad: -0.7155849933176751, time_constant_s: 1.5}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7155849933176751, time_constant_s: 1.28}, {shape: quintic, start_s: 9.0, amplitude_rad: 0.7155849933176751, time_constant_s: 1.5}]}
    left_joint_3: {initial_rad: 0.0}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: 0.7155849933176751, time_constant_s: 1.28}, {shape: quintic, start_s: 9.0, amplitude_rad: -0.7155849933176751, time_constant_s: 1.5}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: exponential, start_s: 0.0, amplitude_rad: -0.7155849933176751, time_constant_s: 1.28}, {shape: quintic, start_s: 9.0, amplitude_rad: 0.7155849933176751, time_constant_s: 1.5}]}
    right_joint_3: {initial_rad: 0.0}
