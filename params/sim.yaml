# Simulated dual-arm world (smcspo::sim::SimParams). These are the defaults the code uses when a
# key is left out (a test keeps this file and SimParams::default() equal); unknown keys are an
# error. Scenario presets (the paper's cases I-IV) are applied on top with
# SimParams::with_case / for_case: I and II contact off, II adds the `external` profile shown
# (commented out) below, III and IV contact on. Geometry and signs: docs/geometry.md.
sim:
  # Physics step, s (0 < dt <= 0.01). 1 kHz resolves the contact (period ~0.1 s) and the
  # controller's boundary layers with a wide margin, and is the paper's rate.
  dt: 0.001
  # rk4 (accurate: 4th order, 4 dynamics evaluations a step) | semi_implicit (1 evaluation, first
  # order, energy errors accumulate: a quick preview).
  integrator: rk4
  # Joint positions at t = 0, rad, joints 1..3 root to tip: [-pi/2, pi/2, -pi/4], link 1 hanging
  # down, link 2 horizontal towards the other arm, the hand (link 3) tilted 45 deg down; the
  # tips are 0.281 m apart at z = 0.059 m. The scenarios' references start here as well.
  initial_positions:
    left: [-1.5707963267948966, 1.5707963267948966, -0.7853981633974483]
    right: [-1.5707963267948966, 1.5707963267948966, -0.7853981633974483]
  # tau_f = -viscous*qd - coulomb*tanh(qd/velocity_scale). Off: the paper's model has none, so
  # any friction would show up in the estimate. Scalars apply to every joint; a list gives 3
  # values (each arm) or 6 (model order). Keep (viscous + coulomb/velocity_scale)*dt well below
  # the last joint's inertia (4.6e-3 kg m^2) or the explicit integrators become unstable.
  friction:
    viscous: 0.0        # N m s/rad
    coulomb: 0.0        # N m
    velocity_scale: 0.1 # rad/s
  # Clamp commands at the URDF effort limits (10 N m per joint), as a real drive would.
  effort_saturation: true
  # Hunt-Crossley contact between the end-effector spheres:
  # F = max(0, k d^n (1 + 1.5 alpha d_dot)) along the line of centres, pushing apart only.
  contact:
    enabled: false      # case I default; cases III and IV switch it on
    radius:             # m, the URDF's 2 cm contact pads
      left: 0.02
      right: 0.02
    # The reference (joint 1 +r, joint 2 -r) brings the pads together at r = 37 deg. Case IV
    # backs off at 7 s (r ~ 42.7 deg: a reference overlap of 2 * 0.2 (sin 42.7 - sin 37) = 31 mm),
    # case III holds 43 deg (32 mm); the arms give way by about a quarter, so k = 500 N/m^1.5
    # gives measured peaks of 2.0 N (IV) and 1.8 N (III), the headline 2 N.
    stiffness: 500.0    # N/m^1.5
    exponent: 1.5       # Hertz, sphere on sphere
    # Restitution e ~ 1 - alpha v_in: nearly elastic at the reference's ~3 mm/s closing speed
    # (e ~ 0.99); faster rebounds (tens of mm/s) lose 10-30 % of their speed per bounce.
    damping: 5.0        # s/m
  # External force profiles; none by default (case I). Case II's preset, for reference:
  # 2 N along each end effector's -z (perpendicular to link 3 in the arm's plane, pointing down
  # and away from the other arm while the hand is tilted 45 deg down: -0.4 N m at joint 3), from when the TRUE position of <arm>_joint_1 has moved 36.5 deg from its
  # initial value (joint 1 carries the reference motion; latched), raised-cosine ramp of 0.2 s.
  #   - arm: both            # an arm name, or both
  #     frame: ee            # ee | world
  #     force: [0.0, 0.0, -2.0]   # N
  #     torque: [0.0, 0.0, 0.0]   # N m
  #     start: { joint: "{arm}_joint_1", above_rad: 0.6370451769779303 }   # or { time_s: 3.0 }
  #     ramp_s: 0.2
  #     duration_s: 2.0      # optional: ramp down after this many s (left out: stays on)
  external: []
  # Encoder noise: uniform in [-a, a], a new independent draw per joint every hold_s of sim time,
  # from ChaCha8 seeded with `seed`: the paper's noise test (0.08 deg, 0.1 s, seed 0).
  noise:
    enabled: true
    amplitude_rad: 0.0013962634   # 0.08 deg
    hold_s: 0.1
    seed: 0
