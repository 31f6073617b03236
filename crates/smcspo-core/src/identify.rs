//! Identification of what the model lacks: joint friction ([`crate::friction`]) and a payload
//! per arm ([`crate::model::Payload`]), by linear least squares on the model's regressor, from
//! measured joint positions and the torques the actuators applied (a `joint_states` stream).
//!
//! The plant is `M(q) q̈ + h(q, q̇) = τ + τ_f(q̇) + τ_ext` with `τ_ext = 0` (free motion). The
//! inverse dynamics are linear in the inertial parameters of every body,
//! `π = [m, m c, I_O]` (mass, first moment, rotational inertia about the body's origin:
//! 10 numbers), and the friction torque is linear in `(b, c, s)` for fixed velocities `v_s`,
//! `v_st`. A payload fixed to link `L` adds its `π` to the body carrying `L`, so
//!
//! `τ − RNEA_model(q, q̇, q̈) = Y_L(q, q̇, q̈) π_L − Y_f(q̇) (b, c, s)`
//!
//! with `Y_L` the regressor of the payload's parameters (built from RNEA itself, exactly: RNEA
//! is linear in `π`) and `Y_f` [`FrictionModel::regressor`]. A mass, centre-of-mass or inertia
//! error of the body carrying `L` is the same shape as a payload there, and is absorbed by it.
//! `q̇`, `q̈` come from a Savitzky–Golay fit (a cubic over a sliding window) of the measured
//! positions, the torque is smoothed by the same filter, so that both sides see the same
//! band; `v_s` (and `v_st`) are chosen on a grid by the smallest residual. Parameters that the
//! motion cannot tell apart (a planar arm never shows some inertia products) get the
//! minimum-norm solution; the payload is then made physical (inertia eigenvalues clamped,
//! triangle inequality restored), which changes no torque the motion showed beyond what the
//! report's residual after projection says.

use crate::friction::{Friction, FrictionModel};
use crate::model::spatial::Inertia;
use crate::model::{self, Attach, Chain, ChainData, Model, Payload};
use crate::params::PerJoint;
use crate::reference::{Trajectory, TrajectoryPoint};
use nalgebra::{DMatrix, DVector, Matrix3, SymmetricEigen, Vector3};

/// A recorded run: uniformly sampled measured positions, and the torque applied over each
/// sampling interval (`tau[k]` acted over `[t[k], t[k+1])`), model joint order, row-major.
#[derive(Clone, Debug, Default)]
pub struct Recording {
    pub n: usize,
    pub t: Vec<f64>,
    pub q: Vec<f64>,
    pub tau: Vec<f64>,
}

impl Recording {
    pub fn new(n: usize) -> Recording {
        Recording {
            n,
            ..Default::default()
        }
    }

    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    pub fn push(&mut self, t: f64, q: &[f64], tau: &[f64]) {
        self.t.push(t);
        self.q.extend_from_slice(q);
        self.tau.extend_from_slice(tau);
    }
}

/// Below this RMS speed over the recording (rad/s, m/s) a joint is said not to be excited: the
/// excitation's is about 0.1 rad/s per 0.1 rad of amplitude.
pub const MIN_EXCITATION_RMS_SPEED: f64 = 0.01;

/// Why a robot's reports could not be made a [`Recording`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportsError {
    #[error("{got} reports; at least 3 are needed")]
    TooFew { got: usize },
    #[error("report {index}: the stamp {t} s is not after the previous one, {prev} s")]
    NotIncreasing { index: usize, t: f64, prev: f64 },
    #[error(
        "a gap of {gap} s after t = {t} s (the median interval is {median} s): identification needs a continuous recording; cut it there"
    )]
    Gap { t: f64, gap: f64, median: f64 },
}

/// A [`Recording`] from a robot's state reports as a driver publishes them (`joint_states`:
/// stamps that jitter, positions measured at the stamp, and the effort that acted up to it,
/// which is what a drive's current reading or a simulator's applied command gives):
/// `t` strictly increasing, `q` and `effort` row-major with `n` values per report.
///
/// Resampled at the median interval `dt` from the first stamp: positions by linear
/// interpolation; the torque over `[g, g + dt)` is the effort of the first report at or after
/// the interval's middle (the report that covers it). A gap over 3 `dt` is refused, naming it.
pub fn recording_from_reports(
    t: &[f64],
    q: &[f64],
    effort: &[f64],
    n: usize,
) -> Result<Recording, ReportsError> {
    if t.len() < 3 {
        return Err(ReportsError::TooFew { got: t.len() });
    }
    // Not after (a NaN is not either).
    let after = |w: &[f64]| w[1].partial_cmp(&w[0]) == Some(std::cmp::Ordering::Greater);
    if let Some(i) = t.windows(2).position(|w| !after(w)) {
        return Err(ReportsError::NotIncreasing {
            index: i + 1,
            t: t[i + 1],
            prev: t[i],
        });
    }
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(f64::total_cmp);
    let dt = dts[dts.len() / 2];
    if let Some(i) = t.windows(2).position(|w| w[1] - w[0] > 3.0 * dt) {
        return Err(ReportsError::Gap {
            t: t[i],
            gap: t[i + 1] - t[i],
            median: dt,
        });
    }
    let (t0, last) = (t[0], t[t.len() - 1]);
    let mut rec = Recording::new(n);
    let mut qi = vec![0.0; n];
    // k: the report at or after the grid point; m: the one at or after the interval's middle.
    let (mut k, mut m) = (0usize, 0usize);
    for i in 0.. {
        let g = t0 + i as f64 * dt;
        let mid = g + 0.5 * dt;
        if mid > last {
            break;
        }
        while t[k] < g {
            k += 1;
        }
        while t[m] < mid {
            m += 1;
        }
        if k == 0 || t[k] == g {
            qi.copy_from_slice(&q[k * n..(k + 1) * n]);
        } else {
            let w = (g - t[k - 1]) / (t[k] - t[k - 1]);
            let (a, b) = (&q[(k - 1) * n..k * n], &q[k * n..(k + 1) * n]);
            for ((x, a), b) in qi.iter_mut().zip(a).zip(b) {
                *x = a + w * (b - a);
            }
        }
        rec.push(g, &qi, &effort[m * n..(m + 1) * n]);
    }
    Ok(rec)
}

/// What to fit.
#[derive(Clone, Debug)]
pub struct IdentifyOptions {
    /// The payload link of each arm (default: the arm's tip link); empty strings: none.
    pub payload_links: Option<Vec<String>>,
    /// Fit viscous and Coulomb friction per joint.
    pub friction: bool,
    /// Fit the Stribeck term too.
    pub stribeck: bool,
    /// Half-width of the Savitzky–Golay window (samples).
    pub half_window: usize,
    /// Samples before this time are not used (s): the controller's start.
    pub skip_s: f64,
    /// Candidate smoothing velocities `v_s` (rad/s).
    pub velocity_scales: Vec<f64>,
    /// Candidate Stribeck velocities `v_st` (rad/s).
    pub stribeck_velocities: Vec<f64>,
}

impl Default for IdentifyOptions {
    fn default() -> Self {
        IdentifyOptions {
            payload_links: None,
            friction: true,
            stribeck: false,
            half_window: 15,
            skip_s: 1.0,
            velocity_scales: vec![0.01, 0.02, 0.03, 0.05, 0.07, 0.1, 0.15, 0.2],
            stribeck_velocities: vec![0.05, 0.1, 0.2, 0.4],
        }
    }
}

/// The fit and how well it explains the torques.
#[derive(Clone, Debug)]
pub struct Identified {
    pub friction: Friction,
    pub payload: Vec<Payload>,
    /// Samples used.
    pub samples: usize,
    /// Per joint (model order): RMS of the applied torque, of `τ − RNEA_model` (what the model
    /// alone leaves unexplained), and of the residual after the fit (with the payload as
    /// written, i.e. after making it physical), N·m.
    pub torque_rms: Vec<f64>,
    pub residual_before: Vec<f64>,
    pub residual_after: Vec<f64>,
    /// Joint names, model order.
    pub joints: Vec<String>,
    /// What the fit could not represent (a lighter plant than the model, an unphysical
    /// inertia made physical, a coefficient held at zero).
    pub notes: Vec<String>,
}

/// Why identification failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IdentifyError {
    #[error(
        "the recording has {got} samples; at least {need} are needed after skipping {skip_s} s"
    )]
    TooShort {
        got: usize,
        need: usize,
        skip_s: f64,
    },
    #[error("the recording has {got} values per sample, the model {expected} joints")]
    Width { expected: usize, got: usize },
    #[error("sample {index}: {what} is not finite")]
    NonFinite { index: usize, what: &'static str },
    #[error("the samples are not uniform: interval {dt} s at sample {index}, median {median} s")]
    NotUniform { index: usize, dt: f64, median: f64 },
    #[error("payload link '{link}': {reason}")]
    PayloadLink { link: String, reason: String },
    #[error("the motion does not excite the parameters: the regressor has rank 0")]
    NoExcitation,
}

/// A smooth multi-sine excitation about `q0`: every joint of the model moves through a sum of
/// five harmonics of 0.1 Hz (phases differ per joint, so that the joints' motions are not
/// collinear), with amplitude `amplitude` rad kept 0.05 rad inside the joint's limits, faded
/// in and out over 1 s, sampled every 20 ms with its exact velocity and acceleration (the
/// trajectory's quintic segments then follow it closely).
pub fn excitation(model: &Model, q0: &[f64], duration: f64, amplitude: f64) -> Trajectory {
    let limits: Vec<_> = model
        .chains
        .iter()
        .flat_map(|c| c.joints.iter().map(|j| j.limits))
        .collect();
    let n = q0.len();
    let amp: Vec<f64> = (0..n)
        .map(|j| {
            let room = (limits[j].upper - q0[j]).min(q0[j] - limits[j].lower) - 0.05;
            amplitude.min(room.max(0.0))
        })
        .collect();
    const HARMONICS: [f64; 5] = [1.0, 2.0, 3.0, 5.0, 7.0];
    let w0 = 2.0 * std::f64::consts::PI * 0.1;
    let fade = 1.0f64.min(duration / 4.0);
    let mut points = Vec::new();
    let step = 0.02;
    let count = (duration / step).floor() as usize;
    for i in 1..=count {
        let t = i as f64 * step;
        // Envelope e(t): raised cosine in over `fade`, out over the last `fade`.
        let (e, de, dde) = envelope(t, duration, fade);
        let mut p = Vec::with_capacity(n);
        let mut v = Vec::with_capacity(n);
        let mut a = Vec::with_capacity(n);
        for j in 0..n {
            let (mut s, mut ds, mut dds) = (0.0, 0.0, 0.0);
            for (h, &k) in HARMONICS.iter().enumerate() {
                let w = k * w0;
                let phase = 0.7 * (j * 5 + h) as f64 + 0.3 * (j as f64).powi(2);
                let c = 1.0 / (HARMONICS.len() as f64 * k.sqrt());
                s += c * (w * t + phase).sin();
                ds += c * w * (w * t + phase).cos();
                dds -= c * w * w * (w * t + phase).sin();
            }
            let aj = amp[j];
            p.push(q0[j] + aj * e * s);
            v.push(aj * (de * s + e * ds));
            a.push(aj * (dde * s + 2.0 * de * ds + e * dds));
        }
        points.push(TrajectoryPoint {
            time_from_start: t,
            positions: p,
            velocities: v,
            accelerations: a,
        });
    }
    Trajectory {
        start: None,
        joint_names: model.joint_names(),
        points,
    }
}

/// Raised-cosine fade in over `[0, fade]` and out over `[duration − fade, duration]`: value
/// and its two derivatives.
fn envelope(t: f64, duration: f64, fade: f64) -> (f64, f64, f64) {
    use std::f64::consts::PI;
    let ramp = |x: f64| -> (f64, f64, f64) {
        let a = PI * x / fade;
        (
            0.5 * (1.0 - a.cos()),
            0.5 * PI / fade * a.sin(),
            0.5 * (PI / fade).powi(2) * a.cos(),
        )
    };
    if t < fade {
        ramp(t)
    } else if t > duration - fade {
        let (e, de, dde) = ramp((duration - t).max(0.0));
        (e, -de, dde)
    } else {
        (1.0, 0.0, 0.0)
    }
}

/// Savitzky–Golay coefficients for a cubic over `2h + 1` samples: the value, first and second
/// derivative (per sample, per sample²) at the centre, as weights on the window.
fn savitzky_golay(h: usize) -> [Vec<f64>; 3] {
    let m = 2 * h + 1;
    let mut v = DMatrix::zeros(m, 4);
    for i in 0..m {
        let x = i as f64 - h as f64;
        for p in 0..4 {
            v[(i, p)] = x.powi(p as i32);
        }
    }
    let vt = v.transpose();
    let normal = (&vt * &v)
        .try_inverse()
        .expect("Vandermonde of distinct points");
    let coef = normal * vt; // 4 × m
    [
        coef.row(0).iter().copied().collect(),
        coef.row(1).iter().copied().collect(),
        coef.row(2).iter().map(|c| 2.0 * c).collect(),
    ]
}

/// Per arm: the body carrying the payload link, its pose there, and the model's chain with
/// each of ten probe inertias added to that body; `basis` maps the probes' torques to the
/// regressor columns of `π` in the link frame.
struct PayloadRegressor {
    arm: usize,
    link: String,
    probes: Vec<Chain>,
    /// `Π⁻¹`: probe i has parameters `Π[:, i]` (link frame); columns = ΔT Π⁻¹.
    basis_inv: DMatrix<f64>,
}

/// `π = [m, m c, I_O(xx, xy, xz, yy, yz, zz)]` of an inertia, in its frame.
fn params_of(i: &Inertia) -> [f64; 10] {
    let c = i.com;
    let m = i.mass;
    let io = i.inertia_com + m * (Matrix3::identity() * c.dot(&c) - c * c.transpose());
    [
        m,
        m * c.x,
        m * c.y,
        m * c.z,
        io[(0, 0)],
        io[(0, 1)],
        io[(0, 2)],
        io[(1, 1)],
        io[(1, 2)],
        io[(2, 2)],
    ]
}

/// The inertia of parameters `π` (mass > 0).
fn inertia_of(p: &[f64]) -> Inertia {
    let m = p[0];
    let c = Vector3::new(p[1], p[2], p[3]) / m;
    let io = Matrix3::new(p[4], p[5], p[6], p[5], p[7], p[8], p[6], p[8], p[9]);
    Inertia {
        mass: m,
        com: c,
        inertia_com: io - m * (Matrix3::identity() * c.dot(&c) - c * c.transpose()),
    }
}

impl PayloadRegressor {
    fn new(model: &Model, arm: usize, link: &str) -> Result<PayloadRegressor, IdentifyError> {
        let err = |reason: &str| IdentifyError::PayloadLink {
            link: link.to_string(),
            reason: reason.to_string(),
        };
        let (attach, pose) = model
            .link_placement(link)
            .ok_or_else(|| err("no such link in the model"))?;
        let Attach::Body { arm: a, body } = attach else {
            return Err(err("it is fixed to the world"));
        };
        if a != arm {
            return Err(err("it is carried by another arm"));
        }
        // Ten probes with independent parameters: a point mass at the origin and at each
        // axis, and pure rotational inertias (not physical alone, but RNEA is linear in π).
        let mut probes_in_link = vec![Inertia {
            mass: 1.0,
            com: Vector3::zeros(),
            inertia_com: Matrix3::zeros(),
        }];
        for axis in 0..3 {
            let mut c = Vector3::zeros();
            c[axis] = 0.1;
            probes_in_link.push(Inertia {
                mass: 1.0,
                com: c,
                inertia_com: Matrix3::zeros(),
            });
        }
        for (r, c) in [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)] {
            let mut i = Matrix3::zeros();
            i[(r, c)] = 0.01;
            i[(c, r)] = 0.01;
            probes_in_link.push(Inertia {
                mass: 0.0,
                com: Vector3::zeros(),
                inertia_com: i,
            });
        }
        let mut basis = DMatrix::zeros(10, 10);
        let mut probes = Vec::new();
        for (k, p) in probes_in_link.iter().enumerate() {
            let pk = params_of(p);
            for r in 0..10 {
                basis[(r, k)] = pk[r];
            }
            let mut chain = model.chains[arm].clone();
            let add = p.transformed(&pose);
            let b = &mut chain.bodies[body];
            // Add the spatial inertias (parallel axis), also for the massless probes.
            let total = b.mass + add.mass;
            let com = (b.com * b.mass + add.com * add.mass) / total;
            let shift = |i: &Inertia| {
                let d = i.com - com;
                i.inertia_com + i.mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose())
            };
            *b = Inertia {
                mass: total,
                com,
                inertia_com: shift(b) + shift(&add),
            };
            probes.push(chain);
        }
        let basis_inv = basis.try_inverse().expect("independent probes");
        Ok(PayloadRegressor {
            arm,
            link: link.to_string(),
            probes,
            basis_inv,
        })
    }
}

/// Fit friction and payloads to a recording on `model` (the controller's model, without the
/// payloads to find).
pub fn identify(
    model: &Model,
    rec: &Recording,
    opts: &IdentifyOptions,
) -> Result<Identified, IdentifyError> {
    let n = model.nv();
    if rec.n != n {
        return Err(IdentifyError::Width {
            expected: n,
            got: rec.n,
        });
    }
    for (k, (q, tau)) in rec.q.chunks(n).zip(rec.tau.chunks(n)).enumerate() {
        if !rec.t[k].is_finite() {
            return Err(IdentifyError::NonFinite {
                index: k,
                what: "the time",
            });
        }
        if q.iter().any(|x| !x.is_finite()) {
            return Err(IdentifyError::NonFinite {
                index: k,
                what: "a position",
            });
        }
        if tau.iter().any(|x| !x.is_finite()) {
            return Err(IdentifyError::NonFinite {
                index: k,
                what: "a torque",
            });
        }
    }
    let h = opts.half_window.max(2);
    let start = rec
        .t
        .iter()
        .position(|&t| t >= opts.skip_s)
        .unwrap_or(rec.len());
    let need = 2 * h + 50;
    if rec.len() < start + need {
        return Err(IdentifyError::TooShort {
            got: rec.len(),
            need: start + need,
            skip_s: opts.skip_s,
        });
    }
    let mut dts: Vec<f64> = rec.t.windows(2).map(|w| w[1] - w[0]).collect();
    dts.sort_by(f64::total_cmp);
    let dt = dts[dts.len() / 2];
    if let Some(i) = rec
        .t
        .windows(2)
        .position(|w| ((w[1] - w[0]) - dt).abs() > 0.1 * dt)
    {
        return Err(IdentifyError::NotUniform {
            index: i + 1,
            dt: rec.t[i + 1] - rec.t[i],
            median: dt,
        });
    }

    // Payload regressors per arm.
    let links: Vec<String> = match &opts.payload_links {
        Some(l) => l.clone(),
        None => model.chains.iter().map(|c| c.tip_link.clone()).collect(),
    };
    let mut payloads = Vec::new();
    for (arm, link) in links.iter().enumerate().take(model.chains.len()) {
        if !link.is_empty() {
            payloads.push(PayloadRegressor::new(model, arm, link)?);
        }
    }

    // Filtered q, q̇, q̈ and τ at every usable sample.
    let [c0, c1, c2] = savitzky_golay(h);
    let centres: Vec<usize> = (start.max(h + 1)..rec.len() - h).collect();
    let m = centres.len();
    let mut q_f = vec![0.0; m * n];
    let mut v_f = vec![0.0; m * n];
    let mut a_f = vec![0.0; m * n];
    let mut tau_f = vec![0.0; m * n];
    for (r, &k) in centres.iter().enumerate() {
        for j in 0..n {
            let (mut q, mut v, mut a, mut tau) = (0.0, 0.0, 0.0, 0.0);
            for w in 0..=2 * h {
                let s = k + w - h;
                let x = rec.q[s * n + j];
                q += c0[w] * x;
                v += c1[w] * x;
                a += c2[w] * x;
                // The torque at the sample instant: the mean of the intervals on either side.
                tau += c0[w] * 0.5 * (rec.tau[(s - 1) * n + j] + rec.tau[s * n + j]);
            }
            q_f[r * n + j] = q;
            v_f[r * n + j] = v / dt;
            a_f[r * n + j] = a / (dt * dt);
            tau_f[r * n + j] = tau;
        }
    }

    // Targets and payload columns (independent of the friction grid).
    let n_pay = 10 * payloads.len();
    let mut y = vec![0.0; m * n];
    let mut pay_cols = DMatrix::zeros(m * n, n_pay.max(1));
    let mut data: Vec<ChainData> = model.chains.iter().map(ChainData::new).collect();
    let mut probe_data: Vec<Vec<ChainData>> = payloads
        .iter()
        .map(|p| p.probes.iter().map(ChainData::new).collect())
        .collect();
    let offsets: Vec<usize> = model
        .chains
        .iter()
        .scan(0, |o, c| {
            let here = *o;
            *o += c.nv();
            Some(here)
        })
        .collect();
    for r in 0..m {
        for (a, chain) in model.chains.iter().enumerate() {
            let (o, k) = (offsets[a], chain.nv());
            let row = r * n + o;
            let (q, v, acc) = (&q_f[row..row + k], &v_f[row..row + k], &a_f[row..row + k]);
            let base = model::rnea(chain, &mut data[a], q, v, acc, None).clone_owned();
            for i in 0..k {
                y[row + i] = tau_f[row + i] - base[i];
            }
            for (p, pr) in payloads.iter().enumerate() {
                if pr.arm != a {
                    continue;
                }
                let mut dt_probe = DMatrix::zeros(k, 10);
                for (i, chain_p) in pr.probes.iter().enumerate() {
                    let t = model::rnea(chain_p, &mut probe_data[p][i], q, v, acc, None);
                    for jj in 0..k {
                        dt_probe[(jj, i)] = t[jj] - base[jj];
                    }
                }
                let cols = dt_probe * &pr.basis_inv;
                for jj in 0..k {
                    for c in 0..10 {
                        pay_cols[(row + jj, 10 * p + c)] = cols[(jj, c)];
                    }
                }
            }
        }
    }

    let joints = model.joint_names();
    let rms = |v: &[f64], j: usize| -> f64 {
        (v.iter().skip(j).step_by(n).map(|x| x * x).sum::<f64>() / m as f64).sqrt()
    };
    let torque_rms: Vec<f64> = (0..n).map(|j| rms(&tau_f, j)).collect();
    let residual_before: Vec<f64> = (0..n).map(|j| rms(&y, j)).collect();

    // Friction grid: fit for each (v_s, v_st), keep the best.
    let fric_per_joint = match (opts.friction, opts.stribeck) {
        (false, _) => 0,
        (true, false) => 2,
        (true, true) => 3,
    };
    let vs_grid: &[f64] = if opts.friction {
        &opts.velocity_scales
    } else {
        &[0.1]
    };
    let vst_grid: &[f64] = if opts.stribeck {
        &opts.stribeck_velocities
    } else {
        &[0.1]
    };
    // (residual, v_s, v_st, fit)
    let mut best: Option<(f64, f64, f64, FrictionFit)> = None;
    for &vs in vs_grid {
        for &vst in vst_grid {
            let fm = FrictionModel {
                viscous: vec![0.0; n],
                coulomb: vec![0.0; n],
                stribeck: vec![0.0; n],
                velocity_scale: vs,
                stribeck_velocity: vst,
            };
            let fit = fit_nonnegative_friction(&pay_cols, n_pay, &y, &v_f, n, fric_per_joint, &fm)?;
            if best.as_ref().is_none_or(|b| fit.ss < b.0) {
                best = Some((fit.ss, vs, vst, fit));
            }
        }
    }
    let (_, vs, vst, FrictionFit { x, dropped, .. }) = best.expect("a grid point");
    let mut notes = Vec::new();
    // A joint that hardly moved tells nothing of its friction (a recording of a robot at rest,
    // an excitation that was never run).
    for (j, name) in joints.iter().enumerate() {
        let rms = (v_f.iter().skip(j).step_by(n).map(|v| v * v).sum::<f64>() / m as f64).sqrt();
        if rms < MIN_EXCITATION_RMS_SPEED {
            notes.push(format!(
                "{name}: hardly moved (RMS speed {rms:.2e} rad/s, under {MIN_EXCITATION_RMS_SPEED}): its friction is not identified; run an excitation (smcspo identify --write-excitation)"
            ));
        }
    }

    // Friction coefficients.
    let mut viscous = vec![0.0; n];
    let mut coulomb = vec![0.0; n];
    let mut stribeck = vec![0.0; n];
    for j in 0..n {
        for f in 0..fric_per_joint {
            let col = n_pay + fric_per_joint * j + f;
            let val = x[col];
            match f {
                0 => viscous[j] = val,
                1 => coulomb[j] = val,
                _ => stribeck[j] = val,
            }
        }
    }
    for &(col, value) in &dropped {
        // Below what any drive shows: the fit's noise around a zero coefficient.
        if value < -1e-4 {
            let j = (col - n_pay) / fric_per_joint;
            let name = ["viscous", "coulomb", "stribeck"][(col - n_pay) % fric_per_joint];
            notes.push(format!(
                "{}: {name} friction fitted negative ({value:.2e}), held at 0",
                joints[j]
            ));
        }
    }

    // Payloads, made physical.
    let mut payload = Vec::new();
    let mut pay_used = vec![0.0; n_pay];
    for (p, pr) in payloads.iter().enumerate() {
        let pi: Vec<f64> = (0..10).map(|c| x[10 * p + c]).collect();
        let m_fit = pi[0];
        if m_fit <= 1e-4 {
            notes.push(format!(
                "{}: fitted mass {m_fit:.4} kg: {}",
                pr.link,
                if m_fit < -1e-4 {
                    "the plant is lighter than the model there, which no payload can represent: \
                     correct the URDF"
                } else {
                    "no payload"
                }
            ));
            continue;
        }
        let (inertia, changed) = physical(&inertia_of(&pi));
        if changed {
            notes.push(format!(
                "{}: the fitted rotational inertia was not physical (parts the motion does not \
                 show); its eigenvalues were clamped to a physical tensor",
                pr.link
            ));
        }
        let used = params_of(&inertia);
        pay_used[10 * p..10 * p + 10].copy_from_slice(&used);
        payload.push(Payload::from_inertia(pr.link.clone(), &inertia));
    }

    // Residual with what is written out.
    let fm = FrictionModel {
        viscous: viscous.clone(),
        coulomb: coulomb.clone(),
        stribeck: stribeck.clone(),
        velocity_scale: vs,
        stribeck_velocity: vst,
    };
    let mut resid = y.clone();
    for (row, r) in resid.iter_mut().enumerate() {
        let j = row % n;
        let mut pred = -fm.torque(j, v_f[row]);
        for (c, u) in pay_used.iter().enumerate() {
            pred += pay_cols[(row, c)] * u;
        }
        *r -= pred;
    }
    let residual_after: Vec<f64> = (0..n).map(|j| rms(&resid, j)).collect();

    let per = |v: Vec<f64>| PerJoint::List(v);
    Ok(Identified {
        friction: Friction {
            viscous: per(viscous),
            coulomb: per(coulomb),
            stribeck: per(stribeck),
            velocity_scale: vs,
            stribeck_velocity: vst,
        },
        payload,
        samples: m,
        torque_rms,
        residual_before,
        residual_after,
        joints,
        notes,
    })
}

/// A solution of [`fit_nonnegative_friction`].
struct FrictionFit {
    x: DVector<f64>,
    /// Friction columns held at zero, with the (negative) value they had.
    dropped: Vec<(usize, f64)>,
    /// Residual sum of squares.
    ss: f64,
}

/// Least squares for `[payload π; friction]` with the friction coefficients held
/// non-negative (a negative one is dropped and the fit repeated).
fn fit_nonnegative_friction(
    pay_cols: &DMatrix<f64>,
    n_pay: usize,
    y: &[f64],
    v: &[f64],
    n: usize,
    per_joint: usize,
    fm: &FrictionModel,
) -> Result<FrictionFit, IdentifyError> {
    let rows = y.len();
    let cols = n_pay + per_joint * n;
    let mut a = DMatrix::zeros(rows, cols);
    for r in 0..rows {
        for c in 0..n_pay {
            a[(r, c)] = pay_cols[(r, c)];
        }
        let j = r % n;
        if per_joint > 0 {
            let reg = fm.regressor(v[r]);
            for f in 0..per_joint {
                // τ − RNEA = … − τ_f, and τ_f = regressor · (b, c, s).
                a[(r, n_pay + per_joint * j + f)] = -reg[f];
            }
        }
    }
    let mut active = vec![true; cols];
    let mut dropped = Vec::new();
    loop {
        let x = solve_least_squares(&a, y, &active)?;
        let negative: Vec<usize> = (n_pay..cols).filter(|&c| active[c] && x[c] < 0.0).collect();
        if negative.is_empty() {
            let mut ss = 0.0;
            for r in 0..rows {
                let mut e = y[r];
                for c in 0..cols {
                    if active[c] {
                        e -= a[(r, c)] * x[c];
                    }
                }
                ss += e * e;
            }
            return Ok(FrictionFit { x, dropped, ss });
        }
        for c in negative {
            active[c] = false;
            dropped.push((c, x[c]));
        }
    }
}

/// Minimum-norm least squares over the active columns (scaled to unit norm, singular values
/// below 1e-6 of the largest dropped: directions the motion does not excite).
fn solve_least_squares(
    a: &DMatrix<f64>,
    y: &[f64],
    active: &[bool],
) -> Result<DVector<f64>, IdentifyError> {
    let idx: Vec<usize> = (0..a.ncols()).filter(|&c| active[c]).collect();
    let k = idx.len();
    let mut x = DVector::zeros(a.ncols());
    if k == 0 {
        return Ok(x);
    }
    let scale: Vec<f64> = idx
        .iter()
        .map(|&c| {
            let s = a.column(c).norm();
            if s > 0.0 {
                s
            } else {
                1.0
            }
        })
        .collect();
    // Normal equations of the scaled columns (k is small, rows many).
    let mut ata = DMatrix::zeros(k, k);
    let mut aty = DVector::zeros(k);
    for (p, &cp) in idx.iter().enumerate() {
        let colp = a.column(cp);
        aty[p] = colp.iter().zip(y).map(|(u, w)| u * w).sum::<f64>() / scale[p];
        for (q, &cq) in idx.iter().enumerate().skip(p) {
            let v = colp.dot(&a.column(cq)) / (scale[p] * scale[q]);
            ata[(p, q)] = v;
            ata[(q, p)] = v;
        }
    }
    let eig = SymmetricEigen::new(ata);
    let max = eig.eigenvalues.iter().fold(0.0f64, |m, &e| m.max(e));
    if max <= 0.0 {
        return Err(IdentifyError::NoExcitation);
    }
    // Singular values of A are the square roots of these eigenvalues: drop below 1e-6 of the
    // largest singular value.
    let mut z = DVector::zeros(k);
    for (i, &e) in eig.eigenvalues.iter().enumerate() {
        if e > 1e-12 * max {
            let u = eig.eigenvectors.column(i);
            z += u * (u.dot(&aty) / e);
        }
    }
    for (p, &c) in idx.iter().enumerate() {
        x[c] = z[p] / scale[p];
    }
    Ok(x)
}

/// The closest physical inertia (negative principal moments clamped to 0, then the two
/// smaller raised to satisfy the triangle inequality); whether anything changed.
fn physical(i: &Inertia) -> (Inertia, bool) {
    let eig = SymmetricEigen::new(i.inertia_com);
    let mut ev: Vec<(f64, usize)> = eig
        .eigenvalues
        .iter()
        .copied()
        .enumerate()
        .map(|(k, e)| (e, k))
        .collect();
    ev.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut vals = [ev[0].0.max(0.0), ev[1].0.max(0.0), ev[2].0.max(0.0)];
    let deficit = vals[2] - vals[0] - vals[1];
    if deficit > 0.0 {
        vals[0] += 0.5 * deficit;
        vals[1] += 0.5 * deficit;
    }
    let mut out = Matrix3::zeros();
    for (s, &(_, k)) in ev.iter().enumerate() {
        let u = eig.eigenvectors.column(k);
        out += vals[s] * u * u.transpose();
    }
    let changed = (out - i.inertia_com).norm() > 1e-12 * (1.0 + i.inertia_com.norm());
    (
        Inertia {
            mass: i.mass,
            com: i.com,
            inertia_com: if changed { out } else { i.inertia_com },
        },
        changed,
    )
}

impl Identified {
    /// A `control:` YAML section with the fit, and the report as comments.
    pub fn to_yaml(&self, source: &str) -> String {
        let list = |v: &PerJoint| -> String {
            v.values()
                .iter()
                .map(|x| format!("{x:.6}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut s = String::new();
        s.push_str(&format!(
            "# smcspo identify: {source}; {} samples.\n# Per joint (N m): RMS torque, RMS of tau - model, RMS residual after the fit\n",
            self.samples
        ));
        for (j, name) in self.joints.iter().enumerate() {
            s.push_str(&format!(
                "#   {name}: {:.5}  {:.5}  {:.5}\n",
                self.torque_rms[j], self.residual_before[j], self.residual_after[j]
            ));
        }
        for n in &self.notes {
            s.push_str(&format!("# note: {n}\n"));
        }
        s.push_str("# Joint order (the lists below): ");
        s.push_str(&self.joints.join(", "));
        s.push_str("\ncontrol:\n  friction:\n");
        s.push_str(&format!(
            "    viscous: [{}]\n",
            list(&self.friction.viscous)
        ));
        s.push_str(&format!(
            "    coulomb: [{}]\n",
            list(&self.friction.coulomb)
        ));
        s.push_str(&format!(
            "    stribeck: [{}]\n",
            list(&self.friction.stribeck)
        ));
        s.push_str(&format!(
            "    velocity_scale: {}\n    stribeck_velocity: {}\n",
            self.friction.velocity_scale, self.friction.stribeck_velocity
        ));
        if self.payload.is_empty() {
            s.push_str("  payload: []\n");
        } else {
            s.push_str("  payload:\n");
            for p in &self.payload {
                let f = |v: &[f64]| {
                    v.iter()
                        .map(|x| format!("{x:.6e}"))
                        .collect::<Vec<_>>()
                        .join(", ")
                };
                s.push_str(&format!(
                    "    - {{link: {}, mass: {:.6}, com: [{}], inertia: [{}]}}\n",
                    p.link,
                    p.mass,
                    f(&p.com),
                    f(&p.inertia)
                ));
            }
        }
        s
    }
}

/// Drive `world` with `ctl` (control mode) along `traj` from the first measurement for
/// `duration` s, one control cycle per `steps` physics steps, and record what a robot's
/// `joint_states` would give: the measured positions and the torque applied over each
/// interval (the simulator's `applied_effort`).
pub fn record(
    world: &mut crate::sim::World,
    ctl: &mut crate::control::Controller,
    traj: &Trajectory,
    duration: f64,
    steps: usize,
) -> Result<Recording, String> {
    let n = world.positions().len();
    let mut rec = Recording::new(n);
    let mut first = true;
    while world.time() < duration {
        let t = world.time();
        let q = world.measured_positions().to_vec();
        let v = world.velocities().to_vec();
        let out = ctl
            .update_measured(t, &q, Some(&v))
            .map_err(|e| format!("t = {t} s: {e}"))?;
        let effort = out.effort.clone();
        if first {
            first = false;
            ctl.set_trajectory(traj)
                .map_err(|e| format!("the excitation was refused: {e}"))?;
        }
        world.set_command(&effort).map_err(|e| e.to_string())?;
        for _ in 0..steps.max(1) {
            world.step().map_err(|e| e.to_string())?;
        }
        rec.push(t, &q, &world.truth().applied_effort);
    }
    Ok(rec)
}

/// How to get the data.
pub struct Excitation {
    pub duration_s: f64,
    pub amplitude_rad: f64,
    /// The sim YAML's noise, or not.
    pub noise: Option<bool>,
}

/// Run the excitation on the setup's simulated plant (contact, external forces and joint
/// disturbances off: identification wants free motion, `τ_ext = 0`) under the setup's own
/// controller, holding where it starts and following the multi-sine.
pub fn excite(
    setup: &crate::scenario::Setup,
    ex: &Excitation,
) -> Result<(Recording, Vec<String>), String> {
    let mut setup = setup.clone();
    let mut notes = Vec::new();
    if setup.sim.contact.enabled {
        notes.push("contact disabled for the excitation".to_string());
    }
    if !setup.sim.external.is_empty() || !setup.sim.joint_torques.is_empty() {
        notes.push("external forces and joint disturbances removed for the excitation".into());
    }
    setup.sim.contact.enabled = false;
    setup.sim.external.clear();
    setup.sim.joint_torques.clear();
    // The controller as the user configured it, minus what is to be found.
    setup.control.friction = Default::default();
    setup.control.payload.clear();
    setup.control.reference.clear();
    let opts = crate::closed_loop::LoopOptions {
        noise: ex.noise,
        ..Default::default()
    };
    let (mut world, mut ctl) = crate::closed_loop::build(&setup, &opts)?;
    let q0 = world.positions().to_vec();
    let traj = excitation(&setup.model, &q0, ex.duration_s, ex.amplitude_rad);
    let steps = ((1e-3 / world.dt()).round() as usize).max(1);
    let rec = record(&mut world, &mut ctl, &traj, ex.duration_s, steps)?;
    Ok((rec, notes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reports_at_a_steady_rate_shift_the_effort_by_one() {
        // 1 kHz, 2 joints; report k's effort acted over [t(k-1), t(k)).
        let t: Vec<f64> = (0..10).map(|k| k as f64 * 1e-3).collect();
        let q: Vec<f64> = (0..10).flat_map(|k| [k as f64, -(k as f64)]).collect();
        let e: Vec<f64> = (0..10).flat_map(|k| [10.0 * k as f64, 1.0]).collect();
        let r = recording_from_reports(&t, &q, &e, 2).unwrap();
        assert_eq!(r.len(), 9, "the last report closes the last interval");
        for (i, &ti) in t.iter().enumerate().take(9) {
            assert!((r.t[i] - ti).abs() < 1e-15);
            assert!((r.q[2 * i] - i as f64).abs() < 1e-9, "{:?}", r.q);
            assert_eq!(
                r.tau[2 * i],
                10.0 * (i + 1) as f64,
                "the next report's effort"
            );
        }
    }

    #[test]
    fn jittered_reports_are_resampled_at_the_median_interval() {
        // A ramp q = 2 t sampled with ±0.3 ms of jitter about 2 ms: interpolated exactly.
        let jitter = [
            0.0, 0.3, -0.2, 0.1, -0.3, 0.2, 0.0, -0.1, 0.3, -0.2, 0.1, 0.0,
        ];
        let t: Vec<f64> = jitter
            .iter()
            .enumerate()
            .map(|(k, j)| (2.0 * k as f64 + j) * 1e-3)
            .collect();
        let q: Vec<f64> = t.iter().map(|t| 2.0 * t).collect();
        let e: Vec<f64> = (0..t.len()).map(|k| k as f64).collect();
        let r = recording_from_reports(&t, &q, &e, 1).unwrap();
        let dt = r.t[1] - r.t[0];
        assert!((dt - 2e-3).abs() < 0.31e-3, "{dt}");
        for (i, (&g, &x)) in r.t.iter().zip(&r.q).enumerate() {
            assert!((x - 2.0 * g).abs() < 1e-12, "{i}: {x} at {g}");
            // The torque over [g, g + dt): the report covering its middle.
            let m = t.iter().position(|&tk| tk >= g + 0.5 * dt).unwrap();
            assert_eq!(r.tau[i], m as f64);
        }
    }

    #[test]
    fn gaps_disorder_and_too_few_are_refused() {
        let q = [0.0; 6];
        let e = [0.0; 6];
        let gap = recording_from_reports(&[0.0, 0.001, 0.002, 0.01, 0.011, 0.012], &q, &e, 1);
        assert!(
            matches!(gap, Err(ReportsError::Gap { t, .. }) if t == 0.002),
            "{gap:?}"
        );
        assert!(gap.unwrap_err().to_string().contains("after t = 0.002 s"));
        let back = recording_from_reports(&[0.0, 0.001, 0.001, 0.002], &q[..4], &e[..4], 1);
        assert!(
            matches!(back, Err(ReportsError::NotIncreasing { index: 2, .. })),
            "{back:?}"
        );
        assert!(matches!(
            recording_from_reports(&[0.0, 1.0], &q[..2], &e[..2], 1),
            Err(ReportsError::TooFew { got: 2 })
        ));
    }
}
