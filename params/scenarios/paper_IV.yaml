# Case IV with the paper's magnitudes: rise and fall. The contact starts at 5.18 s and the force
# rises while the reference pushes on; "at 7 seconds, the external force is removed": the arms
# back off by 10 deg in 0.5 s from 7 s.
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
  # A stiff contact, so that the arms stop at it ("the end effectors of the manipulators cannot
  # go forward after they collide"): Hunt-Crossley k = 1e5 N/m^1.5 on the 2 cm pads, 200 times
  # the default's (peak overlap 0.5 mm, against 23-25 mm in III/IV; docs/paper_vs_ours.md).
  contact:
    enabled: true
    pairs: [{a: left_ee, b: right_ee, radius_a: 0.02, radius_b: 0.02}]
    stiffness: 1.0e5
    damping: 5.0
scenario:
  duration_s: 10.0
  # The paper's rise, held from 5.25 s where it has passed the pads' touching angle (37.0 deg) by
  # 0.1 deg: a second first-order move of -(40 - 37.1) deg with the same 2 s cancels the rest of
  # the rise exactly (r stays 37.1 deg, velocity continuous). SMCSPO compensates what it
  # estimates, so a reference that keeps pushing into a stiff contact drives the joints into
  # their 10 N m limits and the arms buckle (measured at 40 deg with k = 1e5 and 1e6).
  reference:
    left_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: first_order, start_s: 0.0, amplitude_rad: 0.6981317007977318, time_constant_s: 2.0}, {shape: first_order, start_s: 5.248337434243017, amplitude_rad: -0.05061454830783553, time_constant_s: 2.0}, {shape: quintic, start_s: 7.0, amplitude_rad: -0.17453292519943295, time_constant_s: 0.5}]}
    left_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: first_order, start_s: 0.0, amplitude_rad: -0.6981317007977318, time_constant_s: 2.0}, {shape: first_order, start_s: 5.248337434243017, amplitude_rad: 0.05061454830783553, time_constant_s: 2.0}, {shape: quintic, start_s: 7.0, amplitude_rad: 0.17453292519943295, time_constant_s: 0.5}]}
    left_joint_3: {initial_rad: -0.7853981633974483}
    right_joint_1: {initial_rad: -1.5707963267948966, moves: [{shape: first_order, start_s: 0.0, amplitude_rad: 0.6981317007977318, time_constant_s: 2.0}, {shape: first_order, start_s: 5.248337434243017, amplitude_rad: -0.05061454830783553, time_constant_s: 2.0}, {shape: quintic, start_s: 7.0, amplitude_rad: -0.17453292519943295, time_constant_s: 0.5}]}
    right_joint_2: {initial_rad: 1.5707963267948966, moves: [{shape: first_order, start_s: 0.0, amplitude_rad: -0.6981317007977318, time_constant_s: 2.0}, {shape: first_order, start_s: 5.248337434243017, amplitude_rad: 0.05061454830783553, time_constant_s: 2.0}, {shape: quintic, start_s: 7.0, amplitude_rad: 0.17453292519943295, time_constant_s: 0.5}]}
    right_joint_3: {initial_rad: -0.7853981633974483}
