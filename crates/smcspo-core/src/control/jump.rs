//! Jump rejection on the measured positions: an option beside the paper's observer for encoder
//! noise that comes in steps (the paper's: a new ±0.08° draw held for 0.1 s).
//!
//! Why. Inside its boundary layer the SPO is a linear third-order filter with a triple pole at
//! `−λd` (eq 26), and ψ̂ is in effect the measured position's second derivative through it. A
//! position step `δ` then gives a ψ̂ transient of order `δ λd²` (2.8 mrad at λd = 120 rad/s:
//! 40 rad/s², about 1.4 N·m on the paper's joint 1), as large as case IV's true peak. Lowering λd
//! trades it for lag (`δ λd²` against `3/λd`): `docs/noise.md` measures that frontier.
//!
//! What. A real joint cannot jump: from one sample to the next its position follows the last
//! velocity up to `½ θ̈ dt²`. With `c_k = θ_k − b` the corrected measurement and
//! `d_k = c_k − (c_{k−1} + (c_{k−1} − c_{k−2}) dt_k / dt_{k−1})` its deviation from the
//! linear extrapolation (`≈ θ̈ dt²` for a smooth motion), a sample with `|d_k| > a_max dt_k²`
//! implies an acceleration no joint has: it is taken as a step of the measurement, and the
//! offset `b` absorbs it (`b += d_k`, so `c_k` is the extrapolation). `b` then returns to zero
//! with time constant `decay_s`, so the step enters the observer as a slow exponential: a
//! velocity change of `δ / decay_s` (2.8 mrad/s at 1 s) instead of a step, whose ψ̂ transient is
//! of order `δ λd / decay_s`, `λd · decay_s` (120) times smaller; a true offset (an encoder
//! re-zeroed) is followed within a few `decay_s`. Steps are judged on the measurement with the
//! absorbed steps taken out but not their return, so the return is never taken for motion.
//!
//! A step is one sample's event: the next sample agrees with the new level. A motion faster
//! than `a_max` (an impact, a joint driven hard) deviates again on the next sample: then the
//! absorbed step is given back at once (`b −= d_k`, the history restored), so real motion is
//! seen one sample late, never lost (and nothing is absorbed until the samples have kept within
//! the bound for `holdoff_s`), and the controller acting on the corrected measurement
//! cannot be led away from the true one. A smooth motion, a contact that decelerates the arm
//! over milliseconds, and encoder quantization finer than `a_max dt²` pass untouched; a step
//! smaller than that passes too (its transient is then at most `a_max dt² λd²`-sized). White
//! noise above `a_max dt²` deviates on almost every sample: after its first give-back the
//! hold-off never ends and the filter passes the measurement as it is (it is for steps, not
//! for white noise; `docs/noise.md` measures both).

use serde::Deserialize;

/// `control.jump_rejection`: off by default (the paper's observer as it is).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct JumpRejection {
    pub enabled: bool,
    /// The largest joint acceleration taken as physical (rad/s², m/s² for a prismatic joint):
    /// a sample further than `max_acceleration · dt²` from the extrapolation is a step.
    pub max_acceleration: f64,
    /// Time constant (s) with which an absorbed step returns into the measurement.
    pub decay_s: f64,
    /// After a deviation was given back (it was motion, or the noise is not steps), nothing
    /// is absorbed until the samples have kept within the bound for this long (s).
    pub holdoff_s: f64,
}

impl Default for JumpRejection {
    fn default() -> Self {
        JumpRejection {
            enabled: false,
            max_acceleration: 200.0,
            decay_s: 1.0,
            holdoff_s: 0.05,
        }
    }
}

/// One joint's jump rejection.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JumpFilter {
    /// Sum of the steps absorbed: steps are judged on `u = θ − absorbed`, which has none.
    absorbed: f64,
    /// What is subtracted from the measurement now: the absorbed steps, each returning with
    /// `decay_s` (kept apart from `absorbed`, so that the return is not itself judged).
    pub offset: f64,
    /// The last two `u` and the interval between them.
    u1: f64,
    u2: f64,
    dt1: f64,
    /// Samples seen since the last reset (0, 1, 2 = enough history).
    seen: u8,
    /// What the previous sample absorbed, until the next one confirms it was a step.
    pending: f64,
    /// Time left (s) before steps are absorbed again after a give-back; any deviation beyond
    /// the bound meanwhile starts it over.
    quiet: f64,
    /// Steps absorbed (and kept) since the last reset.
    pub jumps: u64,
    /// Deviations given back because the next sample deviated again (real motion).
    pub given_back: u64,
}

impl JumpFilter {
    /// Start again from `theta` (no offset, no history): after a restart of the observers.
    pub fn reset(&mut self, theta: f64) {
        *self = JumpFilter {
            u1: theta,
            seen: 1,
            ..JumpFilter::default()
        };
    }

    /// The corrected measurement for `theta` sampled `dt` after the previous one (`dt > 0`).
    pub fn apply(&mut self, theta: f64, dt: f64, p: &JumpRejection) -> f64 {
        if self.seen == 0 {
            self.reset(theta);
            return theta;
        }
        let decay = (-dt / p.decay_s).exp();
        self.offset *= decay;
        let bound = p.max_acceleration * dt * dt;
        let mut u = theta - self.absorbed;
        if self.seen >= 2 && self.dt1 > 0.0 {
            let predicted = self.u1 + (self.u1 - self.u2) * (dt / self.dt1);
            if self.pending != 0.0 && (u - predicted).abs() > bound {
                // Deviating again: the last "step" was motion. Give it back, with the history.
                let back = self.pending;
                self.absorbed -= back;
                self.offset -= back * decay;
                self.u1 += back;
                self.jumps -= 1;
                self.given_back += 1;
                u = theta - self.absorbed;
                self.pending = 0.0;
                self.quiet = p.holdoff_s;
            } else {
                self.pending = 0.0;
                let d = u - predicted;
                if self.quiet > 0.0 {
                    self.quiet = if d.abs() > bound {
                        p.holdoff_s
                    } else {
                        self.quiet - dt
                    };
                } else if d.abs() > bound {
                    self.absorbed += d;
                    self.offset += d;
                    self.pending = d;
                    self.jumps += 1;
                    u = predicted;
                }
            }
        }
        self.u2 = self.u1;
        self.u1 = u;
        self.dt1 = dt;
        self.seen = self.seen.saturating_add(1).min(2);
        theta - self.offset
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on() -> JumpRejection {
        JumpRejection {
            enabled: true,
            ..JumpRejection::default()
        }
    }

    /// A smooth motion (acceleration below the bound) passes unchanged, to rounding.
    #[test]
    fn a_smooth_motion_passes() {
        let mut f = JumpFilter::default();
        let dt = 1e-3;
        for k in 0..5000 {
            let t = k as f64 * dt;
            let th = 0.5 * (3.0 * t).sin() + 0.2 * t * t; // |θ̈| ≤ 4.9 rad/s²
            let c = f.apply(th, dt, &on());
            assert!((c - th).abs() < 1e-12, "{k}: {c} vs {th}");
        }
        assert_eq!(f.jumps, 0);
    }

    /// A held step of the measurement is absorbed at once and returns with the decay: the
    /// corrected signal's velocity changes by at most `δ / decay_s` (the return's start).
    #[test]
    fn a_step_is_absorbed_and_returns_slowly() {
        let p = on();
        let mut f = JumpFilter::default();
        let dt = 1e-3;
        let delta = 2.0e-3;
        let mut out = Vec::new();
        for k in 0..3000 {
            let th = 0.1 + if k >= 1000 { delta } else { 0.0 };
            out.push(f.apply(th, dt, &p));
        }
        assert_eq!(f.jumps, 1);
        assert!((out[1000] - 0.1).abs() < 1e-15, "{}", out[1000]);
        // After one decay time 1/e of the step is still absorbed.
        let absorbed = 0.1 + delta - out[1999];
        assert!(
            (absorbed - delta * (-1.0f64).exp()).abs() < 1e-5,
            "{absorbed}"
        );
        let max_acc = out
            .windows(3)
            .map(|w| ((w[2] - 2.0 * w[1] + w[0]) / (dt * dt)).abs())
            .fold(0.0, f64::max);
        assert!(max_acc < 1.01 * delta / (p.decay_s * dt), "{max_acc}");
    }

    /// A motion faster than the bound is given back on the next sample: the corrected signal
    /// follows it one sample late and is then the measurement again.
    #[test]
    fn fast_real_motion_is_given_back() {
        let p = on();
        let mut f = JumpFilter::default();
        let dt = 1e-3;
        for k in 0..100 {
            let t = k as f64 * dt;
            // From 50 ms, 1000 rad/s² (5x the bound).
            let th = if k >= 50 {
                500.0 * (t - 0.049).powi(2)
            } else {
                0.0
            };
            let c = f.apply(th, dt, &p);
            if k == 50 {
                assert_eq!(c, 0.0, "the first sample is taken for a step");
            } else {
                assert!((c - th).abs() < 1e-12, "{k}: {c} vs {th}");
            }
        }
        assert_eq!((f.jumps, f.given_back), (0, 1));
        assert!(f.offset.abs() < 1e-15);
    }

    /// White noise beyond the bound: after the first give-back the measurement passes as is.
    #[test]
    fn white_noise_passes_through() {
        let p = on();
        let mut f = JumpFilter::default();
        let dt = 1e-3;
        // A deterministic pseudo-random sequence, ±0.9 mrad (4.5x the bound per sample).
        let mut x: u64 = 0x9E3779B97F4A7C15;
        let mut late = 0;
        for k in 0..5000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let th = 0.3 + 9e-4 * ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0);
            let c = f.apply(th, dt, &p);
            if k > 100 && c != th {
                late += 1;
            }
        }
        assert!(
            f.given_back >= 1 && late == 0,
            "{f:?}, {late} samples changed"
        );
    }

    /// A step smaller than `max_acceleration · dt²` is left alone; a reset forgets the offset.
    #[test]
    fn small_steps_pass_and_reset_forgets() {
        let p = on();
        let mut f = JumpFilter::default();
        let dt = 1e-3;
        for k in 0..10 {
            f.apply(if k >= 5 { 1.5e-4 } else { 0.0 }, dt, &p);
        }
        assert_eq!((f.jumps, f.offset), (0, 0.0));
        for k in 0..10 {
            f.apply(if k >= 5 { 1.0 } else { 0.0 }, dt, &p);
        }
        assert_eq!(f.jumps, 1);
        f.reset(1.0);
        assert_eq!((f.offset, f.jumps), (0.0, 0));
        assert_eq!(f.apply(1.0, dt, &p), 1.0);
    }
}
