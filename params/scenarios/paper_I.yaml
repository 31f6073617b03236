# Case I with the paper's magnitudes: free motion, no force, no contact, no noise.
# The paper's magnitudes (docs/paper_vs_ours.md): the reference as the paper draws it, "almost
# exponentially increasing from 0 to 8 seconds" with "the initial rapid start" (section 4.2): a
# first-order rise r(t) = 40 deg (1 - e^(-t/2 s)) of joint 1, and -r(t) of joint 2 (links 2 and 3
# keep their orientation, the tips move towards each other). It leaves rest at 20 deg/s, passes
# 36.5 deg at 4.87 s and the pads' touching angle of 37 deg at 5.18 s ("after 5 seconds, when the
# angle is greater than 37 degrees"), 98 % by 8 s. The 40 deg and 2 s are ours: the figures are
# lost; they give the text's 36.5 deg near 5 s ("for the first 4 seconds ... no external force";
# the error "zero after 4 seconds of external force (i.e., at 9 seconds)").
robot:
  urdf: urdf/dual_arm.urdf
  arms: [{name: left, tip: left_ee}, {name: right, tip: right_ee}]
sim:
  initial_positions:
    left: [-1.5707963267948966, 1.5707963267948966, -0.7853981633974483]
    right: [-1.5707963267948966, 1.5707963267948966, -0.7853981633974483]
  # The paper adds noise only in case II (Fig. 9).
  noise:
    enabled: false
  contact:
    enabled: false
scenario:
  duration_s: 12.0
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: first_order, start_s: 0.0, amplitude_rad: 0.6981317007977318, time_constant_s: 2.0}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: first_order, start_s: 0.0, amplitude_rad: -0.6981317007977318, time_constant_s: 2.0}]}
    left_joint_3: {initial_rad: -0.7853981633974483}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: first_order, start_s: 0.0, amplitude_rad: 0.6981317007977318, time_constant_s: 2.0}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: first_order, start_s: 0.0, amplitude_rad: -0.6981317007977318, time_constant_s: 2.0}]}
    right_joint_3: {initial_rad: -0.7853981633974483}
