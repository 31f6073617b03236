# The simulated world (smcspo::sim::SimParams), for any robot. These are the defaults the code
# uses when a key is left out (a test keeps this file and SimParams::default() equal); unknown
# keys are an error. A preset (params/scenarios/<name>.yaml: the paper's cases I-IV, baxter) gives
# its robot's initial positions, contacts and forces on top. Geometry and signs: docs/geometry.md.
sim:
  # Physics step, s (0 < dt <= 0.01). 1 kHz resolves the contact (period ~0.1 s) and the
  # controller's boundary layers with a wide margin.
  dt: 0.001
  # rk4 (accurate: 4th order, 4 dynamics evaluations a step) | semi_implicit (1 evaluation, first
  # order, energy errors accumulate: a quick preview).
  integrator: rk4
  # Joint positions at t = 0, rad (m for prismatic joints): an arm name -> one value per joint
  # (root to tip), or a joint name -> its value. Joints not given start at 0 clamped into their
  # URDF limits. The presets (params/scenarios/) give their robot's.
  initial_positions: {}
  # Locked joints (moving joints on no arm's path: fingers, a gripper below the tip, a head):
  # name -> position; the others are held at 0 clamped into their limits, <mimic> joints follow.
  locked_joints: {}
  # Joint friction, per joint (a plant that is not the model: docs/plants.md):
  # tau_f = -viscous*qd - (coulomb + stribeck*exp(-(qd/stribeck_velocity)^2))*tanh(qd/velocity_scale)
  # viscous b, Coulomb c and the Stribeck breakaway s above Coulomb, fading over
  # stribeck_velocity; the sign is smoothed over velocity_scale so that RK4 sees smooth
  # dynamics (crate smcspo_core::friction; the controller's `control.friction` is the same family). Off:
  # the paper's model has none, so any friction shows up in the estimate. Scalars apply to every
  # joint; a list gives one value per joint of an arm (applied to every arm of that size) or one
  # per joint (model order). Keep (viscous + (coulomb+stribeck)/velocity_scale)*dt well below the
  # smallest joint inertia (4.6e-3 kg m^2 on the paper's arm) or the explicit integrators become
  # unstable.
  friction:
    viscous: 0.0        # N m s/rad
    coulomb: 0.0        # N m
    stribeck: 0.0       # N m, breakaway torque above Coulomb
    velocity_scale: 0.1 # rad/s
    stribeck_velocity: 0.1 # rad/s
  # Clamp commands at the URDF effort limits, as a real drive would.
  effort_saturation: true
  # Hunt-Crossley contact between spheres fixed to named links:
  # F = max(0, k d^n (1 + 1.5 alpha d_dot)) along the line of centres, pushing apart only. Only
  # the listed pairs touch; e.g.
  #   pairs: [{a: left_ee, b: right_ee, radius_a: 0.02, radius_b: 0.02, offset_a: [0, 0, 0]}]
  contact:
    enabled: false
    pairs: []
    # On the paper's arm the reference (joint 1 +r, joint 2 -r) brings the pads together at
    # r = 37 deg; case IV backs off at 7 s (r ~ 42.7 deg: a reference overlap of
    # 2 * 0.2 (sin 42.7 - sin 37) = 31 mm), case III holds 43 deg (32 mm); the arms give way by
    # about a quarter, so k = 500 N/m^1.5 gives measured peaks of 2.0 N (IV) and 1.8 N (III).
    stiffness: 500.0    # N/m^1.5
    exponent: 1.5       # Hertz, sphere on sphere
    # Restitution e ~ 1 - alpha v_in: nearly elastic at the reference's ~3 mm/s closing speed
    # (e ~ 0.99); faster rebounds (tens of mm/s) lose 10-30 % of their speed per bounce.
    damping: 5.0        # s/m
  # External wrenches on named links (Gazebo's and mujoco_ros2_control's apply-wrench), none by
  # default; each: force (N) and torque (N m) in the link frame (frame: link) or the world's
  # (frame: world), applied at `point` (m, link frame), raised-cosine ramp up over ramp_s from
  # the start, ramp down after duration_s (left out: stays on). The start is a time or the TRUE
  # position of a joint exceeding its initial value by above_rad (latched). E.g.
  #   - link: left_ee
  #     frame: link          # link | world
  #     point: [0.0, 0.0, 0.0]
  #     force: [0.0, 0.0, -2.0]
  #     torque: [0.0, 0.0, 0.0]
  #     start: { time_s: 3.0 }   # or { joint: left_joint_1, above_rad: 0.637 }
  #     ramp_s: 0.2
  #     duration_s: 2.0
  external: []
  # Pure torque disturbances on named joints (N m; N on a prismatic joint), same timing keys:
  #   - {joint: left_joint_3, torque: 0.4, start: {time_s: 3.0}, ramp_s: 0.2, duration_s: 2.0}
  joint_torques: []
  # Actuator dynamics between the saturated command and the joint (a plant that is not the
  # model: docs/plants.md). First-order lag dtau_a/dt = (sat(tau_cmd) - tau_a)/T, solved
  # exactly with the command held over each step (stable for any T, even below dt; RK4 gets the
  # step's exact impulse); T = 0: the command acts at once. Then ripple tau_r = amplitude*sin(per_turn*q) is added (absolute N m;
  # per_turn periods per joint revolution, e.g. 6 for 6 pole pairs; revolute joints only). The
  # torque that acts, tau_a + tau_r, is the truth's applied_effort and joint_states.effort.
  # Per joint: a scalar, one value per joint of an arm, or one per joint (model order).
  actuator:
    time_constant_s: 0.0   # s, T (0: ideal)
    ripple:
      amplitude: 0.0       # N m
      per_turn: 6.0        # periods per revolution
  # Encoder models on the measured positions (the truth and the velocities are unaffected):
  # q_meas = Q(q + w) + the held noise below, w white Gaussian (std dev white_noise_rad, a new
  # draw per joint every physics step, from `noise.seed` on its own stream), Q quantization
  # to 2 pi/counts_per_turn on revolute joints (null: none) and resolution_m on prismatic ones
  # (needed there when counts_per_turn is set). E.g. a 17-bit encoder: counts_per_turn: 131072.
  # Independent of noise.enabled (--noise off switches off the held noise only).
  encoder:
    counts_per_turn: null  # counts per revolution (>= 2)
    resolution_m: null     # m, prismatic joints
    white_noise_rad: 0.0   # rad (m on prismatic joints), std dev
  # Encoder noise: uniform in [-a, a], a new independent draw per joint every hold_s of sim time,
  # from ChaCha8 seeded with `seed`: the paper's noise test (0.08 deg, 0.1 s, seed 0).
  noise:
    enabled: true
    amplitude_rad: 0.0013962634   # 0.08 deg
    hold_s: 0.1
    seed: 0
  # The simulated robot's own joint-space controller, for an estimator that only watches (the
  # controller node's observe mode): none (the efforts come from outside, joint_effort) |
  # pd_gravity (tau = Kp e + Kd e_dot + g(q), Kp_i = w^2 M_ii(q0), Kd_i = 2 zeta w M_ii(q0)) |
  # computed_torque (tau = M(q) (qdd_d + Kd e_dot + Kp e) + h(q, qd), Kp = w^2, Kd = 2 zeta w),
  # w = 2 pi bandwidth_hz, clamped at the URDF effort limits. It follows the preset's
  # scenario.reference (the motion our controller follows in that case) and trajectories
  # received on the simulator's ~/joint_trajectory; it needs real time (not lockstep).
  plant_controller:
    kind: none
    bandwidth_hz: 5.0   # Hz; keep 2 pi bandwidth_hz / rate_hz well below 1
    damping_ratio: 1.0  # zeta (1: critically damped)
  # The plant's own URDF (absolute, or relative to the package's data directory like
  # robot.urdf), same arms and joints as the robot's: the world integrates it while the
  # controller keeps the robot's model (mass, inertia and payload errors). null: the plant is
  # the model. E.g. urdf/dual_arm_plant_error.urdf (params/plants/plant_error.yaml).
  plant_urdf: null
