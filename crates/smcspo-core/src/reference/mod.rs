//! References per joint, shared by our controller and the simulator's built-in one.
//!
//! - A configured reference ([`JointReference`]): a start position plus a sum of moves. Each
//!   move is a shape `s(τ)` rising from 0 to 1, scaled by an amplitude and started at a time,
//!   so that the paper's near-exponential rise, a step and hold, and rise-then-return are all
//!   one form. The paper's cases are such references (presets).
//! - Trajectories received while running ([`trajectory`]), as a joint trajectory controller
//!   takes them, on top of the configured reference or of a hold where the joint was found.

pub mod trajectory;

use crate::params::{check_positive, check_range, ParamError};
use serde::Deserialize;

pub use trajectory::{References, Trajectory, TrajectoryError, TrajectoryPoint};

/// Desired position, velocity and acceleration of a joint.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Desired {
    pub q: f64,
    pub qd: f64,
    pub qdd: f64,
}

/// Shape of one move.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(rename_all = "snake_case")]
pub enum Shape {
    /// The paper's "almost exponentially increasing" rise (Fig. 4), made smooth: the step
    /// response of a critically damped third-order lag, `s = 1 − (1 + x + x²/2) e^{−x}`,
    /// `x = τ/T`. It starts with zero velocity and acceleration and approaches 1 exponentially
    /// (95 % at x ≈ 6.3).
    Exponential,
    /// The paper's rise as drawn, "almost exponentially increasing" with "the initial rapid
    /// start" (section 4.2): the first-order step response `s = 1 − e^{−x}`, `x = τ/T`, which
    /// starts with velocity `1/T` (a jump from rest) and approaches 1 exponentially (95 % at
    /// x ≈ 3).
    FirstOrder,
    /// Quintic `10x³ − 15x⁴ + 6x⁵` over `x = τ/T ∈ [0, 1]`: rest to rest in exactly `T`.
    Quintic,
    /// A step at the move's start, then hold (velocity and acceleration are zero).
    Step,
}

/// One move: from `start_s`, add `amplitude_rad · s((t − start_s)/time_constant_s)`.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Move {
    pub shape: Shape,
    pub start_s: f64,
    pub amplitude_rad: f64,
    /// T of the shape (s); ignored by `step`.
    #[serde(default = "one")]
    pub time_constant_s: f64,
}

fn one() -> f64 {
    1.0
}

/// Reference of one joint.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointReference {
    /// Position at t = 0 (rad); also where the joint is held before any move.
    pub initial_rad: f64,
    #[serde(default)]
    pub moves: Vec<Move>,
}

impl Move {
    /// `(s, ṡ, s̈)` of the shape at time `t` (absolute).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        let tau = t - self.start_s;
        if tau < 0.0 {
            return (0.0, 0.0, 0.0);
        }
        let tc = self.time_constant_s;
        match self.shape {
            Shape::Step => (1.0, 0.0, 0.0),
            Shape::Exponential => {
                let x = tau / tc;
                let e = (-x).exp();
                (
                    1.0 - (1.0 + x + 0.5 * x * x) * e,
                    0.5 * x * x * e / tc,
                    (x - 0.5 * x * x) * e / (tc * tc),
                )
            }
            Shape::FirstOrder => {
                let e = (-tau / tc).exp();
                (1.0 - e, e / tc, -e / (tc * tc))
            }
            Shape::Quintic => {
                if tau >= tc {
                    return (1.0, 0.0, 0.0);
                }
                let x = tau / tc;
                let (x2, x3) = (x * x, x * x * x);
                (
                    10.0 * x3 - 15.0 * x3 * x + 6.0 * x3 * x2,
                    (30.0 * x2 - 60.0 * x3 + 30.0 * x2 * x2) / tc,
                    (60.0 * x - 180.0 * x2 + 120.0 * x3) / (tc * tc),
                )
            }
        }
    }
}

impl JointReference {
    pub fn eval(&self, t: f64) -> Desired {
        let mut d = Desired {
            q: self.initial_rad,
            qd: 0.0,
            qdd: 0.0,
        };
        for m in &self.moves {
            let (s, sd, sdd) = m.eval(t);
            d.q += m.amplitude_rad * s;
            d.qd += m.amplitude_rad * sd;
            d.qdd += m.amplitude_rad * sdd;
        }
        d
    }

    pub fn validate(&self, key: &str) -> Result<(), ParamError> {
        check_range(&format!("{key}.initial_rad"), self.initial_rad, -1e3, 1e3)?;
        for (i, m) in self.moves.iter().enumerate() {
            let k = format!("{key}.moves[{i}]");
            check_range(&format!("{k}.start_s"), m.start_s, 0.0, 1e7)?;
            check_range(&format!("{k}.amplitude_rad"), m.amplitude_rad, -1e3, 1e3)?;
            check_positive(&format!("{k}.time_constant_s"), m.time_constant_s)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn num_check(m: Move) {
        let h = 1e-6;
        for k in 1..200 {
            let t = m.start_s + k as f64 * 0.013 * m.time_constant_s;
            let (s0, sd, sdd) = m.eval(t);
            let (sp, sdp, _) = m.eval(t + h);
            let (sm, sdm, _) = m.eval(t - h);
            assert!(((sp - sm) / (2.0 * h) - sd).abs() < 1e-6, "{m:?} ṡ at {t}");
            assert!(
                ((sdp - sdm) / (2.0 * h) - sdd).abs() < 1e-5,
                "{m:?} s̈ at {t}"
            );
            assert!((-1e-12..=1.0 + 1e-12).contains(&s0));
        }
    }

    #[test]
    fn shapes_are_smooth_and_consistent() {
        for shape in [Shape::Exponential, Shape::Quintic] {
            let m = Move {
                shape,
                start_s: 0.5,
                amplitude_rad: 1.0,
                time_constant_s: 1.3,
            };
            num_check(m);
            // zero initial velocity and acceleration
            let (s, sd, sdd) = m.eval(0.5);
            assert_eq!((s, sd, sdd), (0.0, 0.0, 0.0));
        }
        let e = Move {
            shape: Shape::Exponential,
            start_s: 0.0,
            amplitude_rad: 1.0,
            time_constant_s: 1.0,
        };
        assert!((e.eval(6.3).0 - 0.95).abs() < 0.01);
        // The first-order rise: smooth after its start, which it leaves at velocity 1/T.
        let f = Move {
            shape: Shape::FirstOrder,
            start_s: 0.5,
            amplitude_rad: 1.0,
            time_constant_s: 2.0,
        };
        num_check(f);
        assert_eq!(f.eval(0.5), (0.0, 0.5, -0.25));
        assert_eq!(f.eval(0.4), (0.0, 0.0, 0.0));
        assert!((f.eval(0.5 + 2.0 * 3.0f64.ln() * 1.0).0 - 2.0 / 3.0).abs() < 1e-12);
    }

    #[test]
    fn moves_add_up() {
        let r = JointReference {
            initial_rad: 0.1,
            moves: vec![
                Move {
                    shape: Shape::Step,
                    start_s: 1.0,
                    amplitude_rad: 0.5,
                    time_constant_s: 1.0,
                },
                Move {
                    shape: Shape::Quintic,
                    start_s: 2.0,
                    amplitude_rad: -0.5,
                    time_constant_s: 1.0,
                },
            ],
        };
        assert_eq!(r.eval(0.5).q, 0.1);
        assert_eq!(r.eval(1.5).q, 0.6);
        assert!((r.eval(3.5).q - 0.1).abs() < 1e-15);
    }
}
