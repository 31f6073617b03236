# SMCSPO controller parameters (the `control:` section). Units: SI, angles in radians.
# Table 2 of the paper (the SMCSPO design parameters) did not survive; these follow the design
# rule of eq 27 from one bandwidth and two boundary layers (see README, "Design parameters").
control:
  # model: τ = M(θ̂) α3 ū + h(θ̂, θ̂̇) from the URDF; paper: τ = A α3 ū (the paper's eq 28–30)
  decoupling: model
  # spo: τ̂_ext = M ψ̂ (the paper's method); momentum: De Luca's generalized momentum observer
  estimator: spo
  design:
    # Observer bandwidth λd (rad/s): triple pole at −λd, so ψ̂ lags ψ by about 3/λd = 25 ms
    # (target ≤ 30 ms); higher λd shortens the lag but amplifies measurement noise:
    # under the paper's held noise the estimate's RMS grows as λd^1.5 and its peaks as λd²
    # (measured, case I: docs/method.md).
    lambda_d: 120.0
    # Observer boundary layer ε0 (rad): 7x the position noise (±0.08° = ±0.0014 rad), so the
    # observer stays linear under noise and impacts; and k2 = 3 λd² ε0 = 432 rad/s² must exceed
    # the largest perturbation |ψ| (the sliding condition): 2 N at the tip gives up to ~250.
    eps0: 0.01
    # Controller boundary layer ε on ŝ (rad/s); K = λd ε.
    eps: 1.0
  # Per-joint replacements of `design`, e.g. left_joint_3: {lambda_d: 120.0, eps0: 0.01, eps: 1.0}
  joint_design: {}
  # Damping μ of F̂ = J (JᵀJ + μ²I)⁻¹ τ̂ (m): small against the arm's 0.6 m reach.
  wrench_damping: 0.001
  # Bandwidth K_O of the momentum observer (1/s): α3² = λd/3, the SPO's own ψ̂ lag.
  momentum_gain: 40.0
  # A measurement gap longer than this (s) re-initialises the observers from the measurement.
  max_dt_s: 0.05
  # The estimate is marked invalid for this long (s) after a (re)start.
  warmup_s: 0.1
  # When running observers restart (a silence or a gap longer than max_dt_s the plant ran
  # through), the command ramps from the one the plant last had (the held safe command or the
  # last control command) to the control law's over this long (s); 0 switches at once.
  resume_ramp_s: 0.05
  # The plant's joint friction as the controller knows it (the simulator's family:
  # tau_f = -viscous*qd - (coulomb + stribeck*exp(-(qd/stribeck_velocity)^2))*tanh(qd/velocity_scale)),
  # compensated in the decoupling and so kept out of the estimate; `smcspo identify` fits it.
  # Scalars apply to every joint; a list gives one value per joint of an arm or per joint.
  friction:
    viscous: 0.0        # N m s/rad
    coulomb: 0.0        # N m
    stribeck: 0.0       # N m
    velocity_scale: 0.1 # rad/s
    stribeck_velocity: 0.1 # rad/s
  # Bodies the URDF lacks (a tool, a grasped object), merged into the model, e.g.
  #   - {link: left_ee, mass: 0.1, com: [0, 0, 0], inertia: [ixx, ixy, ixz, iyy, iyz, izz]}
  # (centre of mass and inertia about it in the link's frame; `smcspo identify` fits them).
  payload: []
  # A tare (~/tare: at rest, the mean estimate becomes the zero) needs the arm at rest: over
  # the last tare_rest_s every joint within tare_max_speed * tare_rest_s (5 mrad) of where it is
  # now (theta-hat), i.e. no mean speed above tare_max_speed (rad/s) over any stretch ending now.
  # Judged on the excursion, not on a mean speed: the paper's noise moves theta-hat by up to
  # 2.8 mrad at each draw, a creeping plant's excursion grows with the window (docs/compensation.md).
  tare_max_speed: 0.003
  tare_rest_s: 1.0
  # A tare averages the estimate over this long (s, an exponential average), so that the
  # position noise is not frozen into the zero.
  tare_window_s: 0.2
  # Jump rejection (docs/noise.md; off: the paper's observer as it is): a measured position
  # further from the extrapolation of the last two than max_acceleration * dt^2 is a step of
  # the encoder reading, not motion; it is taken out and returns with time constant decay_s.
  # A deviation that goes on at the next sample is motion and is given back at once; nothing
  # is absorbed then until the samples have kept within the bound for holdoff_s (so that
  # white noise, which deviates on most samples, passes as it is).
  jump_rejection:
    enabled: false
    max_acceleration: 200.0  # rad/s^2
    decay_s: 1.0             # s
    holdoff_s: 0.05          # s
# Contact and collision detection from the estimate (docs/detection.md: how these were chosen
# from the paper's noise and case III, and the trade-off). Per arm and level, a channel above
# its threshold for raise_s raises the level; every channel below release_ratio x its threshold
# for release_s releases it. Judged only while the estimate is valid.
detection:
  # On a raised collision: none | hold (position, where the estimate has the arm) | zero_effort;
  # latched until ~/clear_collision or ~/reset (the node's collision_reaction parameter).
  reaction: none
  contact:
    # |tau_ext_j| (N m): a scalar for every joint, a list (every joint, or one arm's for every
    # arm) or {joint_name: value} (joints not named: unused).
    joint_torque: 0.05
    # |F| (N) and |N| (N m) per axis of the wrench in the base frame (the URDF's root link, at
    # the end effector): fx, fy, fz, nx, ny, nz; 0 or absent: unused.
    wrench: {}
    release_ratio: 0.5
    # The paper's noise keeps |tau_ext| above 0.05 N m for at most 49 ms at a time (3 seeds x
    # 10 min): 80 ms rejects it; case III is raised about 0.35 s after the first touch.
    raise_s: 0.08
    release_s: 0.03
  collision:
    joint_torque: 0.1
    wrench: {}
    release_ratio: 0.5
    # The noise: at most 40 ms above 0.1 N m.
    raise_s: 0.06
    release_s: 0.03
