//! Per-joint sliding perturbation observer (SPO) and sliding mode control law (SMC), with the
//! design rule of eqs (26)–(27). Each joint is treated as the decoupled double integrator
//! `θ̈ = α3 ū + ψ` (eq 30), `ψ` lumping everything the decoupling did not cancel.

use serde::Deserialize;

/// Boundary-layer saturation, eq (18): `x` inside `|x| ≤ 1`, `sign(x)` outside.
#[inline]
pub fn sat(x: f64) -> f64 {
    x.clamp(-1.0, 1.0)
}

/// [`sat`] as two selects (the same value for every input, NaN included), which vectorise
/// where `clamp`'s NaN handling does not.
#[inline]
fn sat_select(x: f64) -> f64 {
    let y = if x < -1.0 { -1.0 } else { x };
    if y > 1.0 {
        1.0
    } else {
        y
    }
}

/// Design inputs of one joint: the observer bandwidth `λd` and the two boundary layers.
/// Any gain may be overridden; the rest follow the design rule.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct JointDesign {
    /// Observer bandwidth λd (rad/s): the triple pole of the observer's error polynomial.
    pub lambda_d: f64,
    /// Observer boundary layer ε0 on the estimation error θ̃1 (rad).
    pub eps0: f64,
    /// Controller boundary layer ε on the sliding variable ŝ (rad/s).
    pub eps: f64,
    #[serde(default)]
    pub k1: Option<f64>,
    #[serde(default)]
    pub k2: Option<f64>,
    #[serde(default)]
    pub alpha3: Option<f64>,
    /// Sliding-surface slope c (1/s); the rule gives c = λd.
    #[serde(default)]
    pub c: Option<f64>,
    /// Switching gain K (rad/s²); the rule gives K = λd ε.
    #[serde(default)]
    pub k_switch: Option<f64>,
    /// Optional linear observer terms of eq (32) (default 0).
    #[serde(default)]
    pub alpha1: f64,
    #[serde(default)]
    pub alpha2: f64,
}

/// All gains of one joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    pub k1: f64,
    pub k2: f64,
    pub eps0: f64,
    pub alpha1: f64,
    pub alpha2: f64,
    pub alpha3: f64,
    pub c: f64,
    pub k_switch: f64,
    pub eps: f64,
}

impl Gains {
    /// Eq (27): the observer polynomial `λ³ + (k1/ε0)λ² + (k2/ε0)λ + α3²(k2/ε0)` has a triple
    /// root at `−λd` when `k1/ε0 = 3λd`, `k2/ε0 = 3λd²`, `α3 = √(λd/3)`; the sliding surface
    /// takes `c = K/ε = λd`.
    pub fn from_design(d: &JointDesign) -> Gains {
        let l = d.lambda_d;
        Gains {
            k1: d.k1.unwrap_or(3.0 * l * d.eps0),
            k2: d.k2.unwrap_or(3.0 * l * l * d.eps0),
            eps0: d.eps0,
            alpha1: d.alpha1,
            alpha2: d.alpha2,
            alpha3: d.alpha3.unwrap_or((l / 3.0).sqrt()),
            c: d.c.unwrap_or(l),
            k_switch: d.k_switch.unwrap_or(l * d.eps),
            eps: d.eps,
        }
    }

    /// Coefficients `[a2, a1, a0]` of the observer's linear error polynomial
    /// `λ³ + a2 λ² + a1 λ + a0` inside the boundary layer (eq 26).
    pub fn observer_polynomial(&self) -> [f64; 3] {
        let l1 = self.k1 / self.eps0 + self.alpha1;
        let l2 = self.k2 / self.eps0 + self.alpha2;
        [l1, l2, self.alpha3 * self.alpha3 * l2]
    }
}

/// Observer state of one joint: `θ̂1` (position), `θ̂2` (velocity), `θ̂3` (eq 21's auxiliary
/// state, `θ3 = α3 θ2 − ψ/α3`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SpoState {
    pub x1: f64,
    pub x2: f64,
    pub x3: f64,
}

impl SpoState {
    /// Start at the measured position, at rest, with the perturbation estimate `psi0`
    /// (`θ̂3 = α3 θ̂2 − ψ̂/α3`, so that eq (22) returns `psi0`).
    pub fn at(theta: f64, psi0: f64, g: &Gains) -> SpoState {
        SpoState {
            x1: theta,
            x2: 0.0,
            x3: -psi0 / g.alpha3,
        }
    }

    /// Start at the measured position and velocity `omega` with the perturbation estimate
    /// `psi0` (`θ̂3 = α3 θ̂2 − ψ̂/α3`): the restart of an arm already moving, whose velocity the
    /// observer would otherwise have to find from a saturated position error.
    pub fn moving(theta: f64, omega: f64, psi0: f64, g: &Gains) -> SpoState {
        SpoState {
            x1: theta,
            x2: omega,
            x3: g.alpha3 * omega - psi0 / g.alpha3,
        }
    }

    /// Finite and within physical bounds (|θ̂| < 1e6 rad, |θ̂̇| < 1e6 rad/s, |ψ̂| < 1e9 rad/s²).
    pub fn is_sane(&self) -> bool {
        self.x1.abs() < 1e6 && self.x2.abs() < 1e6 && self.x3.abs() < 1e9
    }

    /// Eq (22): `ψ̂ = α3 (α3 θ̂2 − θ̂3)`.
    #[inline]
    pub fn psi(&self, g: &Gains) -> f64 {
        g.alpha3 * (g.alpha3 * self.x2 - self.x3)
    }

    /// Time derivative, eqs (19)–(21) with (32)'s linear terms, for measured `theta` and
    /// control `u_bar`:
    /// `θ̂̇1 = θ̂2 − k1 sat(θ̃1/ε0) − α1 θ̃1`,
    /// `θ̂̇2 = α3 ū − k2 sat(θ̃1/ε0) − α2 θ̃1 + ψ̂`,
    /// `θ̂̇3 = α3² (ū − θ̂3 + α3 θ̂2)`.
    /// `inv_eps0` is `1/ε0`, hoisted out of the integration loop.
    #[inline]
    fn derivative(&self, theta: f64, u_bar: f64, g: &Gains, inv_eps0: f64) -> SpoState {
        let e = self.x1 - theta;
        let s = sat(e * inv_eps0);
        let a3 = g.alpha3;
        SpoState {
            x1: self.x2 - g.k1 * s - g.alpha1 * e,
            x2: a3 * u_bar - g.k2 * s - g.alpha2 * e + self.psi(g),
            x3: a3 * a3 * (u_bar - self.x3 + a3 * self.x2),
        }
    }

    #[inline]
    fn axpy(&self, h: f64, d: &SpoState) -> SpoState {
        SpoState {
            x1: self.x1 + h * d.x1,
            x2: self.x2 + h * d.x2,
            x3: self.x3 + h * d.x3,
        }
    }

    /// Advance by `dt` from the previous measurement `theta_prev` to the new one `theta`, with
    /// the measurement interpolated linearly over the interval (first-order hold: the samples
    /// are of a continuous motion) and the control held (it was applied as a zero-order hold),
    /// by RK4 in sub-steps no longer than `max_substep`.
    pub fn advance(
        &mut self,
        theta_prev: f64,
        theta: f64,
        u_bar: f64,
        g: &Gains,
        dt: f64,
        max_substep: f64,
    ) {
        let n = (dt / max_substep).ceil().clamp(1.0, 1000.0);
        let h = dt / n;
        let slope = (theta - theta_prev) / n;
        let inv = 1.0 / g.eps0;
        for i in 0..n as usize {
            let th0 = theta_prev + slope * i as f64;
            let (th_mid, th1) = (th0 + 0.5 * slope, th0 + slope);
            let k1 = self.derivative(th0, u_bar, g, inv);
            let k2 = self.axpy(h / 2.0, &k1).derivative(th_mid, u_bar, g, inv);
            let k3 = self.axpy(h / 2.0, &k2).derivative(th_mid, u_bar, g, inv);
            let k4 = self.axpy(h, &k3).derivative(th1, u_bar, g, inv);
            self.x1 += h / 6.0 * (k1.x1 + 2.0 * k2.x1 + 2.0 * k3.x1 + k4.x1);
            self.x2 += h / 6.0 * (k1.x2 + 2.0 * k2.x2 + 2.0 * k3.x2 + k4.x2);
            self.x3 += h / 6.0 * (k1.x3 + 2.0 * k2.x3 + 2.0 * k3.x3 + k4.x3);
        }
    }
}

/// Joints advanced together by [`advance_all`]: the lanes of one batch.
const LANES: usize = 2;

/// [`SpoState::advance`] for every joint at once (same `dt`, same sub-steps), bit for bit the
/// same result: the joints go through the RK4 stages in batches of [`LANES`] laid out as
/// arrays, which the compiler turns into SIMD, instead of one joint after another.
pub fn advance_all(
    states: &mut [SpoState],
    theta_prev: &[f64],
    theta: &[f64],
    u_bar: &[f64],
    gains: &[Gains],
    dt: f64,
    max_substep: f64,
) {
    let n_j = states.len();
    assert!(
        theta_prev.len() == n_j && theta.len() == n_j && u_bar.len() == n_j && gains.len() == n_j,
        "advance_all: inputs of different lengths"
    );
    let n = (dt / max_substep).ceil().clamp(1.0, 1000.0);
    let h = dt / n;
    for start in (0..n_j).step_by(LANES) {
        let len = (n_j - start).min(LANES);
        // Unused lanes compute on zeros with the first joint's gains and are dropped.
        let mut x = [[0.0; LANES]; 3];
        let (mut th_prev, mut slope, mut u) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        let mut g = [[0.0; LANES]; 7];
        for l in 0..LANES {
            let j = start + l.min(len - 1);
            let gj = &gains[j];
            g[0][l] = gj.k1;
            g[1][l] = gj.k2;
            g[2][l] = gj.alpha1;
            g[3][l] = gj.alpha2;
            g[4][l] = gj.alpha3;
            g[5][l] = 1.0 / gj.eps0;
            g[6][l] = gj.alpha3 * gj.alpha3;
            if l < len {
                let st = &states[j];
                x = set_lane(x, l, [st.x1, st.x2, st.x3]);
                th_prev[l] = theta_prev[j];
                slope[l] = (theta[j] - theta_prev[j]) / n;
                u[l] = u_bar[j];
            }
        }
        let deriv = |x: &[[f64; LANES]; 3], th: &[f64; LANES]| {
            let mut d = [[0.0; LANES]; 3];
            for l in 0..LANES {
                let (x1, x2, x3) = (x[0][l], x[1][l], x[2][l]);
                let a3 = g[4][l];
                let e = x1 - th[l];
                let s = sat_select(e * g[5][l]);
                let psi = a3 * (a3 * x2 - x3);
                d[0][l] = x2 - g[0][l] * s - g[2][l] * e;
                d[1][l] = a3 * u[l] - g[1][l] * s - g[3][l] * e + psi;
                d[2][l] = g[6][l] * (u[l] - x3 + a3 * x2);
            }
            d
        };
        let axpy = |x: &[[f64; LANES]; 3], hh: f64, d: &[[f64; LANES]; 3]| {
            let mut y = *x;
            for r in 0..3 {
                for l in 0..LANES {
                    y[r][l] += hh * d[r][l];
                }
            }
            y
        };
        for i in 0..n as usize {
            let mut th0 = [0.0; LANES];
            let (mut th_mid, mut th1) = ([0.0; LANES], [0.0; LANES]);
            for l in 0..LANES {
                th0[l] = th_prev[l] + slope[l] * i as f64;
                th_mid[l] = th0[l] + 0.5 * slope[l];
                th1[l] = th0[l] + slope[l];
            }
            let k1 = deriv(&x, &th0);
            let k2 = deriv(&axpy(&x, h / 2.0, &k1), &th_mid);
            let k3 = deriv(&axpy(&x, h / 2.0, &k2), &th_mid);
            let k4 = deriv(&axpy(&x, h, &k3), &th1);
            for r in 0..3 {
                for l in 0..LANES {
                    x[r][l] += h / 6.0 * (k1[r][l] + 2.0 * k2[r][l] + 2.0 * k3[r][l] + k4[r][l]);
                }
            }
        }
        for (l, st) in states[start..start + len].iter_mut().enumerate() {
            *st = SpoState {
                x1: x[0][l],
                x2: x[1][l],
                x3: x[2][l],
            };
        }
    }
}

#[inline]
fn set_lane(mut x: [[f64; LANES]; 3], l: usize, v: [f64; 3]) -> [[f64; LANES]; 3] {
    x[0][l] = v[0];
    x[1][l] = v[1];
    x[2][l] = v[2];
    x
}

pub use crate::reference::Desired;

/// Estimated sliding variable, eq (15), `ŝ = θ̂̇1 − θ̇d + c (θ̂1 − θd)` with the observer's
/// `θ̂̇1 = θ̂2 − k1 sat(θ̃1/ε0)`: `ŝ = θ̂2 − k1 sat(θ̃1/ε0) − θ̇d + c (θ̂1 − θd)`. Inside the
/// observer's boundary layer this is the corrected (docs/paper-notes.md) `θ̂2 − (k1/ε0) θ̃1 − θ̇d + c (θ̂1 − θd)`.
#[inline]
pub fn sliding_variable(x: &SpoState, theta: f64, d: &Desired, g: &Gains) -> f64 {
    let e = x.x1 - theta;
    x.x2 - g.k1 * sat(e / g.eps0) - d.qd + g.c * (x.x1 - d.q)
}

/// The SMC law, eq (23) without the unmeasurable θ̃2 term (docs/paper-notes.md). Imposing
/// `ŝ̇ = −K sat(ŝ/ε)` on the ŝ above, with σ = sat(θ̃1/ε0) and σ' = 1 inside the observer's
/// boundary layer (0 outside, where σ is constant), gives
/// `α3 ū = −K sat(ŝ/ε) + (k2 + c k1 − σ' k1²/ε0) σ + θ̈d − c (θ̂2 − θ̇d) − ψ̂`.
/// Inside the layer this is exactly the corrected law (docs/paper-notes.md),
/// `ū = (1/α3) { −K sat(ŝ/ε) + [k2/ε0 + c k1/ε0 − (k1/ε0)²] θ̃1 + θ̈d − c (θ̂2 − θ̇d) − ψ̂ }`;
/// outside it the θ̃1 term stays bounded, consistent with the observer's saturated correction
/// (the linear form would grow without bound there and destabilise the loop).
#[inline]
pub fn control_law(x: &SpoState, theta: f64, d: &Desired, g: &Gains) -> f64 {
    let e = x.x1 - theta;
    let r = e / g.eps0;
    let sigma = sat(r);
    let inside = if r.abs() <= 1.0 { 1.0 } else { 0.0 };
    let s = sliding_variable(x, theta, d, g);
    (-g.k_switch * sat(s / g.eps)
        + (g.k2 + g.c * g.k1 - inside * g.k1 * g.k1 / g.eps0) * sigma
        + d.qdd
        - g.c * (x.x2 - d.qd)
        - x.psi(g))
        / g.alpha3
}

#[cfg(test)]
mod tests {
    use super::*;

    fn design(l: f64) -> JointDesign {
        JointDesign {
            lambda_d: l,
            eps0: 0.01,
            eps: 0.5,
            k1: None,
            k2: None,
            alpha3: None,
            c: None,
            k_switch: None,
            alpha1: 0.0,
            alpha2: 0.0,
        }
    }

    #[test]
    fn design_rule_gives_a_triple_pole() {
        for l in [10.0, 80.0, 150.0] {
            let g = Gains::from_design(&design(l));
            let [a2, a1, a0] = g.observer_polynomial();
            // (λ + λd)³ = λ³ + 3λd λ² + 3λd² λ + λd³
            assert!((a2 - 3.0 * l).abs() < 1e-9 * l);
            assert!((a1 - 3.0 * l * l).abs() < 1e-9 * l * l);
            assert!((a0 - l * l * l).abs() < 1e-9 * l * l * l);
            assert_eq!(g.c, l);
            assert!((g.k_switch / g.eps - l).abs() < 1e-12);
        }
    }

    #[test]
    fn overrides_win() {
        let mut d = design(100.0);
        d.k1 = Some(1.0);
        d.c = Some(7.0);
        let g = Gains::from_design(&d);
        assert_eq!(g.k1, 1.0);
        assert_eq!(g.c, 7.0);
        assert_eq!(g.k2, 3.0 * 100.0 * 100.0 * 0.01);
    }

    /// A known double integrator `θ̈ = α3 ū + ψ` with a known constant disturbance ψ and a
    /// known input: the observer, fed the position alone, recovers velocity and ψ.
    #[test]
    fn observer_converges_on_double_integrator() {
        let g = Gains::from_design(&design(60.0));
        let psi_true = -3.0;
        let (mut th, mut om) = (0.2, 0.0);
        let mut x = SpoState::at(th, 0.0, &g);
        let dt = 1e-4;
        for k in 0..20_000 {
            let t = k as f64 * dt;
            let u = (2.0 * t).sin();
            // exact integration of the plant over dt with u, ψ constant
            let acc = g.alpha3 * u + psi_true;
            let prev = th;
            th += om * dt + 0.5 * acc * dt * dt;
            om += acc * dt;
            x.advance(prev, th, u, &g, dt, 1e-3);
        }
        assert!((x.x1 - th).abs() < 1e-6, "{} vs {th}", x.x1);
        assert!((x.x2 - om).abs() < 1e-3, "{} vs {om}", x.x2);
        assert!((x.psi(&g) - psi_true).abs() < 1e-2, "{}", x.psi(&g));
    }

    /// The batched advance is the per-joint one, bit for bit, for any number of joints and
    /// sub-steps, inside and outside the boundary layer.
    #[test]
    fn advance_all_equals_advance() {
        for n_j in 1..=9 {
            let gains: Vec<Gains> = (0..n_j)
                .map(|j| {
                    let mut d = design(40.0 + 15.0 * j as f64);
                    d.alpha1 = 0.5 * j as f64;
                    d.alpha2 = 2.0 * j as f64;
                    Gains::from_design(&d)
                })
                .collect();
            let start: Vec<SpoState> = (0..n_j)
                .map(|j| SpoState {
                    x1: 0.1 * j as f64,
                    x2: -0.3 + 0.2 * j as f64,
                    x3: 0.05 * j as f64,
                })
                .collect();
            // Joint j's measurement moves by 0.004 j: some inside ε0 = 0.01, some outside.
            let prev: Vec<f64> = (0..n_j).map(|j| 0.1 * j as f64 + 0.001).collect();
            let now: Vec<f64> = (0..n_j).map(|j| prev[j] + 0.004 * j as f64).collect();
            let u: Vec<f64> = (0..n_j).map(|j| (j as f64).sin()).collect();
            for (dt, sub) in [(1e-3, 1.4e-3), (5e-3, 1e-3), (0.0123, 2e-3)] {
                let mut batch = start.clone();
                advance_all(&mut batch, &prev, &now, &u, &gains, dt, sub);
                for j in 0..n_j {
                    let mut one = start[j];
                    one.advance(prev[j], now[j], u[j], &gains[j], dt, sub);
                    assert_eq!(batch[j], one, "{n_j} joints, joint {j}, dt {dt}");
                }
            }
        }
    }

    /// The closed loop of SMC + SPO on the double integrator tracks a moving reference despite
    /// an unknown disturbance.
    #[test]
    fn smc_tracks_with_disturbance() {
        let g = Gains::from_design(&design(100.0));
        let (mut th, mut om) = (0.0, 0.0);
        let mut x = SpoState::at(th, 0.0, &g);
        let dt = 1e-3;
        let mut u = 0.0;
        let mut worst: f64 = 0.0;
        for k in 1..5000 {
            let t = k as f64 * dt;
            let psi_true = if t > 2.0 { 20.0 } else { 0.0 } + 5.0 * (t).cos();
            // plant, fine steps
            let prev = th;
            for _ in 0..10 {
                let acc = g.alpha3 * u + psi_true;
                th += om * dt / 10.0 + 0.5 * acc * (dt / 10.0).powi(2);
                om += acc * dt / 10.0;
            }
            x.advance(prev, th, u, &g, dt, 1e-3);
            let d = Desired {
                q: 0.5 * (1.0 - (-t).exp()),
                qd: 0.5 * (-t).exp(),
                qdd: -0.5 * (-t).exp(),
            };
            u = control_law(&x, th, &d, &g);
            if t > 1.0 {
                worst = worst.max((th - d.q).abs());
            }
        }
        assert!(worst < 5e-3, "max tracking error {worst}");
    }
}
