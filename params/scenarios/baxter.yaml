# Baxter (Rethink Robotics), both 7-joint arms, from the URDF example-robot-data ships
# (urdf/baxter/). The grippers' finger joints (prismatic, one mimicking the other) and the head's
# pan joint are on no arm's path: locked at 0 (closed, facing forward), their links carried by the
# wrist and the torso. The arms start folded down (gravity takes at most 29 % of any joint's
# effort limit: the URDF has no model of Baxter's shoulder springs), the shoulders swing out and
# back while the elbows and wrists roll, and a wrench is pushed onto the left hand and released.
robot:
  urdf: urdf/baxter/baxter.urdf
  arms: [{name: left, tip: left_gripper}, {name: right, tip: right_gripper}]
sim:
  initial_positions:
    left: [0.0, 0.6, 0.0, 2.0, 0.0, -0.5, 0.0]
    right: [0.0, 0.6, 0.0, 2.0, 0.0, -0.5, 0.0]
  noise:
    enabled: false
  # 10 N down and 4 N outwards (world frame) plus 0.5 N m about the world y axis on the left
  # hand's origin, from 2.5 s, ramped over 0.3 s, held 2 s, released over 0.3 s.
  external:
    - link: left_gripper
      frame: world
      force: [0.0, 4.0, -10.0]
      torque: [0.0, 0.5, 0.0]
      start: {time_s: 2.5}
      ramp_s: 0.3
      duration_s: 2.0
scenario:
  duration_s: 8.0
  # Shoulders (s0) swing out by 0.4 rad and back, elbows roll (e0) and wrists twist (w2) by 0.3
  # rad; s1, e1, w0, w1 hold their initial positions.
  reference:
    left_s0: {initial_rad: 0.0, moves: [{shape: exponential, start_s: 0.5, amplitude_rad: 0.4, time_constant_s: 0.5}, {shape: quintic, start_s: 5.5, amplitude_rad: -0.4, time_constant_s: 1.5}]}
    right_s0: {initial_rad: 0.0, moves: [{shape: exponential, start_s: 0.5, amplitude_rad: -0.4, time_constant_s: 0.5}, {shape: quintic, start_s: 5.5, amplitude_rad: 0.4, time_constant_s: 1.5}]}
    left_e0: {initial_rad: 0.0, moves: [{shape: quintic, start_s: 1.0, amplitude_rad: 0.3, time_constant_s: 1.0}]}
    right_e0: {initial_rad: 0.0, moves: [{shape: quintic, start_s: 1.0, amplitude_rad: -0.3, time_constant_s: 1.0}]}
    left_w2: {initial_rad: 0.0, moves: [{shape: quintic, start_s: 1.0, amplitude_rad: 0.3, time_constant_s: 1.0}]}
    right_w2: {initial_rad: 0.0, moves: [{shape: quintic, start_s: 1.0, amplitude_rad: -0.3, time_constant_s: 1.0}]}
