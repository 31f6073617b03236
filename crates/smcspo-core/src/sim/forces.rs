//! The force laws of the world, as pure functions (so that tests can check them directly).

/// Hunt–Crossley normal force of two bodies in contact:
///
/// `F = max(0, k δⁿ (1 + 1.5 α δ̇))` for penetration `δ > 0`, else 0,
///
/// with stiffness `k` (N/mⁿ), exponent `n`, damping `α` (s/m) and penetration rate `δ̇` (m/s,
/// positive while approaching). The elastic part is Hertzian for `n = 1.5`; the damping part
/// vanishes with `δ`, so the force is continuous at first touch, and the `max` keeps it
/// repulsive while the bodies separate fast (no sticky pull).
#[inline]
pub fn hunt_crossley(k: f64, n: f64, alpha: f64, delta: f64, delta_dot: f64) -> f64 {
    if delta <= 0.0 {
        return 0.0;
    }
    let elastic = k * if n == 1.5 {
        delta * delta.sqrt()
    } else {
        delta.powf(n)
    };
    (elastic * (1.0 + 1.5 * alpha * delta_dot)).max(0.0)
}

/// Raised-cosine envelope of an external force profile at `tau = t − t₀` after its start:
///
/// `s(τ) = up(τ) · down(τ − d)`, `up(τ) = ½ (1 − cos(π τ / T))` on `[0, T]` (0 before, 1 after),
/// `down(τ) = ½ (1 + cos(π τ / T))` on `[0, T]` (1 before, 0 after),
///
/// with ramp time `T = ramp` and hold `d = duration` (none: no ramp down). `T = 0` gives steps.
/// `s` is C¹, so the integrator sees no jump when `T > 0`.
#[inline]
pub fn envelope(tau: f64, ramp: f64, duration: Option<f64>) -> f64 {
    if tau < 0.0 {
        return 0.0;
    }
    let up = if tau < ramp {
        0.5 * (1.0 - (std::f64::consts::PI * tau / ramp).cos())
    } else {
        1.0
    };
    let down = match duration {
        None => 1.0,
        Some(d) => {
            let td = tau - d;
            if td <= 0.0 {
                1.0
            } else if td < ramp {
                0.5 * (1.0 + (std::f64::consts::PI * td / ramp).cos())
            } else {
                0.0
            }
        }
    };
    up * down
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hunt_crossley_is_continuous_and_repulsive() {
        assert_eq!(hunt_crossley(580.0, 1.5, 5.0, 0.0, 1.0), 0.0);
        assert_eq!(hunt_crossley(580.0, 1.5, 5.0, -0.01, 1.0), 0.0);
        // k = 230 N/m^1.5 gives about 2 N at the 45° reference's 42 mm overlap (the default
        // 500 gives 4.3 N there; in cases III/IV the arms stop at 23–25 mm, about 2 N).
        let delta = 0.4 * (45f64.to_radians().sin() - 37f64.to_radians().sin());
        let f = hunt_crossley(230.0, 1.5, 0.0, delta, 0.0);
        assert!((f - 230.0 * delta.powf(1.5)).abs() < 1e-12);
        assert!((f - 2.0).abs() < 0.05, "{f}");
        // Fast separation would pull: clamped to zero.
        assert_eq!(hunt_crossley(580.0, 1.5, 5.0, 0.01, -1.0), 0.0);
        assert_eq!(
            hunt_crossley(580.0, 2.0, 0.0, 0.01, 0.0),
            580.0 * 0.01f64.powf(2.0)
        );
    }

    #[test]
    fn envelope_ramps() {
        assert_eq!(envelope(-0.1, 0.2, None), 0.0);
        assert_eq!(envelope(0.0, 0.2, None), 0.0);
        assert!((envelope(0.1, 0.2, None) - 0.5).abs() < 1e-15);
        assert_eq!(envelope(0.2, 0.2, None), 1.0);
        assert_eq!(envelope(5.0, 0.2, None), 1.0);
        assert_eq!(envelope(1.0, 0.2, Some(1.0)), 1.0);
        assert!((envelope(1.1, 0.2, Some(1.0)) - 0.5).abs() < 1e-15);
        assert_eq!(envelope(1.2, 0.2, Some(1.0)), 0.0);
        assert_eq!(envelope(0.0, 0.0, None), 1.0);
    }
}
