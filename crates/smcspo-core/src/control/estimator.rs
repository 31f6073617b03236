//! External joint-torque estimators behind one trait: the SPO's perturbation scaled by the
//! inertia (the paper's method) and the generalized momentum observer (De Luca et al. 2003,
//! the field's standard baseline). Both see the position measurement only, through the SPO's
//! estimates, and the torque applied over the last interval: the command in control mode, the
//! measured effort in observe mode.

use crate::model::{self, Chain, ChainData};
use nalgebra::{DMatrix, DVector};
use serde::Deserialize;

/// Which estimator produces τ̂_ext.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum EstimatorKind {
    Spo,
    Momentum,
}

impl EstimatorKind {
    pub fn as_str(&self) -> &'static str {
        match self {
            EstimatorKind::Spo => "spo",
            EstimatorKind::Momentum => "momentum",
        }
    }
}

impl std::str::FromStr for EstimatorKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "spo" => Ok(EstimatorKind::Spo),
            "momentum" => Ok(EstimatorKind::Momentum),
            _ => Err(format!(
                "unknown estimator '{s}' (expected spo or momentum)"
            )),
        }
    }
}

/// What one arm's estimator sees in a control cycle.
pub struct EstimatorInput<'a> {
    pub chain: &'a Chain,
    /// Time since the previous cycle (s); 0 on (re)initialisation.
    pub dt: f64,
    /// Estimated position θ̂1 and velocity θ̂2 of the arm's joints.
    pub q: &'a [f64],
    pub qd: &'a [f64],
    /// Torque applied over the interval that ends now (`dt` long): the previous command in
    /// control mode, the measured effort in observe mode.
    pub tau_applied: &'a [f64],
    /// The joint friction the model knows, `τ̂_f(θ̂̇)` at this cycle's velocity (zero without
    /// a friction model): it acts on the links besides τ.
    pub friction: &'a [f64],
    /// The SPO's perturbation estimate ψ̂ per joint.
    pub psi: &'a [f64],
    /// The inertia that maps ψ̂ to torque: M(θ̂) in `model` decoupling, A in `paper`.
    pub inertia: &'a DMatrix<f64>,
    /// Bias h(θ̂, θ̂̇) = C θ̂̇ + g (model decoupling) or zero (paper).
    pub bias: &'a DVector<f64>,
}

/// An estimator of the external joint torque of one arm.
pub trait TorqueEstimator: Send {
    fn kind(&self) -> EstimatorKind;
    /// Start again from rest, keeping the current estimate as the starting output (so that a
    /// restart does not jump); `None` starts from zero.
    fn reset(&mut self, start: Option<&[f64]>);
    /// One cycle; writes τ̂_ext into `out`.
    fn update(&mut self, input: &EstimatorInput, out: &mut [f64]);
}

/// The paper's estimate: `τ̂_ext = B ψ̂` with `B` the decoupling inertia. With model decoupling
/// ψ ≈ M⁻¹ τ_ext (eq 30 with the model's h cancelled), so this is the external torque; with the
/// paper's constant A it also carries gravity, Coriolis and coupling (eq 8).
#[derive(Default)]
pub struct SpoEstimator;

impl TorqueEstimator for SpoEstimator {
    fn kind(&self) -> EstimatorKind {
        EstimatorKind::Spo
    }
    fn reset(&mut self, _start: Option<&[f64]>) {}
    fn update(&mut self, input: &EstimatorInput, out: &mut [f64]) {
        let n = out.len();
        for (i, o) in out.iter_mut().enumerate() {
            *o = (0..n).map(|j| input.inertia[(i, j)] * input.psi[j]).sum();
        }
    }
}

/// Generalized momentum observer: `r = K_O (p − p(0) − ∫ (τ + τ̂_f − h + Ṁ q̇ + r) dt)` with
/// `p = M q̇`, using `ṗ = τ + τ_f + Cᵀ q̇ − g + τ_ext` and `Cᵀ q̇ = Ṁ q̇ − C q̇` (τ̂_f the
/// friction model's torque, zero without one). Then
/// `ṙ = K_O (τ_ext − r)`: a first-order lag of bandwidth `K_O`. Fed the SPO's velocity
/// estimate. Always uses the URDF model (it is model-based by construction). Over an
/// interval the model terms are those of its start and τ the torque applied over it.
pub struct MomentumObserver {
    gain: f64,
    data: ChainData,
    p0: DVector<f64>,
    integral: DVector<f64>,
    /// `−h + Ṁ q̇ + r` of the previous cycle: with the applied τ, integrated over the
    /// interval that followed it.
    rate: DVector<f64>,
    r: DVector<f64>,
    m_dot_v: DVector<f64>,
    started: bool,
}

impl MomentumObserver {
    pub fn new(chain: &Chain, gain: f64) -> Self {
        let n = chain.nv();
        MomentumObserver {
            gain,
            data: ChainData::new(chain),
            p0: DVector::zeros(n),
            integral: DVector::zeros(n),
            rate: DVector::zeros(n),
            r: DVector::zeros(n),
            m_dot_v: DVector::zeros(n),
            started: false,
        }
    }

    /// `Ṁ q̇` by a central difference of M along q̇ (two CRBA calls, no allocation).
    fn m_dot_times_v(&mut self, chain: &Chain, q: &[f64], v: &[f64]) {
        const H: f64 = 1e-6;
        let n = q.len();
        let mut qq = [0.0; 16];
        let qq = &mut qq[..n];
        for i in 0..n {
            qq[i] = q[i] + H * v[i];
        }
        model::crba(chain, &mut self.data, qq);
        for i in 0..n {
            self.m_dot_v[i] = (0..n).map(|j| self.data.mass[(i, j)] * v[j]).sum::<f64>();
        }
        for i in 0..n {
            qq[i] = q[i] - H * v[i];
        }
        model::crba(chain, &mut self.data, qq);
        for i in 0..n {
            let minus: f64 = (0..n).map(|j| self.data.mass[(i, j)] * v[j]).sum();
            self.m_dot_v[i] = (self.m_dot_v[i] - minus) / (2.0 * H);
        }
    }
}

impl TorqueEstimator for MomentumObserver {
    fn kind(&self) -> EstimatorKind {
        EstimatorKind::Momentum
    }

    fn reset(&mut self, start: Option<&[f64]>) {
        self.started = false;
        match start {
            Some(s) => self.r.copy_from_slice(s),
            None => self.r.fill(0.0),
        }
    }

    fn update(&mut self, input: &EstimatorInput, out: &mut [f64]) {
        let n = out.len();
        // Momentum with the model's M (not the decoupling inertia, which may be A).
        model::crba(input.chain, &mut self.data, input.q);
        let mut p = [0.0; 16];
        for (i, pi) in p.iter_mut().take(n).enumerate() {
            *pi = (0..n).map(|j| self.data.mass[(i, j)] * input.qd[j]).sum();
        }
        if !self.started || input.dt <= 0.0 {
            // Start so that r keeps its value: p(0) − ∫ = p − r/K.
            self.p0.as_mut_slice()[..n].copy_from_slice(&p[..n]);
            for (int, r) in self.integral.iter_mut().zip(self.r.iter()) {
                *int = -r / self.gain;
            }
            self.started = true;
        } else {
            for (i, &pi) in p.iter().enumerate().take(n) {
                self.integral[i] += (input.tau_applied[i] + self.rate[i]) * input.dt;
                self.r[i] = self.gain * (pi - self.p0[i] - self.integral[i]);
            }
        }
        // The rate for the coming interval, with this cycle's model terms.
        model::bias(input.chain, &mut self.data, input.q, input.qd);
        let h = self.data.tau.clone_owned_into_stack();
        self.m_dot_times_v(input.chain, input.q, input.qd);
        for (i, hi) in h.iter().enumerate().take(n) {
            self.rate[i] = -hi + input.friction[i] + self.m_dot_v[i] + self.r[i];
        }
        out.copy_from_slice(&self.r.as_slice()[..n]);
    }
}

/// Copy a short vector onto the stack (chains here have at most 16 joints).
trait StackCopy {
    fn clone_owned_into_stack(&self) -> [f64; 16];
}

impl StackCopy for DVector<f64> {
    fn clone_owned_into_stack(&self) -> [f64; 16] {
        let mut a = [0.0; 16];
        let n = self.len().min(16);
        a[..n].copy_from_slice(&self.as_slice()[..n]);
        a
    }
}
