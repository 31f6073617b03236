//! The recorded time series of one closed-loop run: one [`Sample`] per control cycle.
//!
//! All quantities are SI: seconds, radians, rad/s, N, N·m. Joint vectors are in model order over
//! all arms (arm-major: every joint of the first arm, then the second arm, ...); wrench vectors
//! have one entry per arm, in the order of [`Run::arm_names`].

use crate::metrics::MetricsError;
use crate::model::{LinkFrame, Wrench};

/// Default settling time excluded from the metrics (s).
pub const DEFAULT_SETTLE_S: f64 = 1.0;

/// Which components of an arm's wrench the estimate resolves, `[fx, fy, fz, τx, τy, τz]` in the
/// end-effector frame: those the arm's joints can feel (non-zero rows of its Jacobian in that
/// frame, [`crate::control::wrench::observable_axes`]). A planar arm resolves the in-plane
/// force and the moment about the plane's normal only; a 6-joint arm everything.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Axes(pub [bool; 6]);

impl Axes {
    pub const ALL: Axes = Axes([true; 6]);

    /// Whether force component `k` (0: x, 1: y, 2: z) is resolved.
    pub fn force(&self, k: usize) -> bool {
        self.0[k]
    }

    /// Whether torque component `k` is resolved.
    pub fn torque(&self, k: usize) -> bool {
        self.0[3 + k]
    }

    /// Number of resolved force components.
    pub fn n_force(&self) -> usize {
        self.0[..3].iter().filter(|b| **b).count()
    }

    /// Norm of the resolved force components of `w`.
    pub fn force_norm(&self, w: &Wrench<LinkFrame>) -> f64 {
        (0..3)
            .filter(|&k| self.force(k))
            .map(|k| w.force[k] * w.force[k])
            .sum::<f64>()
            .sqrt()
    }
}

/// One control cycle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sample {
    /// Time since the start of the run (s).
    pub t: f64,
    /// Reference position per joint (rad).
    pub q_ref: Vec<f64>,
    /// Reference velocity per joint (rad/s).
    pub qd_ref: Vec<f64>,
    /// Measured (possibly noisy) position per joint (rad), as seen by the controller.
    pub q_meas: Vec<f64>,
    /// Simulator ground-truth position per joint (rad).
    pub q_true: Vec<f64>,
    /// Simulator ground-truth velocity per joint (rad/s).
    pub qd_true: Vec<f64>,
    /// Observer position estimate per joint (rad).
    pub q_est: Vec<f64>,
    /// Observer velocity estimate per joint (rad/s).
    pub qd_est: Vec<f64>,
    /// True external joint torque per joint (N·m), from the simulator's external forces.
    pub tau_ext_true: Vec<f64>,
    /// Estimated external joint torque per joint (N·m).
    pub tau_ext_est: Vec<f64>,
    /// Commanded effort per joint (N·m).
    pub effort: Vec<f64>,
    /// True end-effector wrench per arm (end-effector frame).
    pub wrench_true: Vec<Wrench<LinkFrame>>,
    /// Estimated end-effector wrench per arm (end-effector frame).
    pub wrench_est: Vec<Wrench<LinkFrame>>,
    /// Whether any true external force or contact acts at this cycle: a non-zero true wrench on
    /// an end effector or a non-zero true external joint torque (which also catches wrenches on
    /// inner links and joint-torque disturbances, for which the simulator sets no flag).
    pub external_active: bool,
    /// Perturbation estimate ψ̂ per joint (rad/s², eq 22); empty when not recorded (the DDS
    /// monitor has no topic for it).
    pub psi_est: Vec<f64>,
    /// True perturbation ψ per joint (rad/s²): what the observer would estimate with perfect
    /// knowledge, `θ̈ − α3 ū` (eq 30), as the mean over the control interval ending at `t`
    /// ([`crate::perturbation`]); empty when unknown (the first sample, the DDS monitor).
    pub psi_true: Vec<f64>,
    /// Whether the estimate was valid (`ControlOutput::estimate_valid`): not during the
    /// warm-up after a start or an observer restart, when the controller node withholds the
    /// estimated torques and wrenches. Recorded over DDS: whether they arrived.
    pub estimate_valid: bool,
}

/// Description of a run, carried into the metrics, tables and plot titles.
#[derive(Debug, Clone, PartialEq)]
pub struct RunMeta {
    /// Scenario name, e.g. `"case2_external_force"`.
    pub scenario: String,
    /// Estimator name, e.g. `"smcspo"`.
    pub estimator: String,
    /// Decoupling mode, e.g. `"diagonal"`.
    pub decoupling: String,
    /// Whether measurement noise was applied to the measured position.
    pub noise: bool,
    /// Start-up time excluded from the metrics (s); metrics use samples with `t >= settle_s`.
    pub settle_s: f64,
    /// `control` (our controller drives), or `observe/<plant controller>` (the robot's own
    /// controller drives, ours estimates).
    pub mode: String,
    /// Whether the controller's jump rejection was on (`control.jump_rejection`).
    pub jump_rejection: bool,
}

impl RunMeta {
    /// Metadata with the default settling time [`DEFAULT_SETTLE_S`].
    pub fn new(
        scenario: impl Into<String>,
        estimator: impl Into<String>,
        decoupling: impl Into<String>,
        noise: bool,
    ) -> Self {
        Self {
            scenario: scenario.into(),
            estimator: estimator.into(),
            decoupling: decoupling.into(),
            noise,
            settle_s: DEFAULT_SETTLE_S,
            mode: "control".into(),
            jump_rejection: false,
        }
    }

    /// One-line description for titles: `scenario | estimator | decoupling | noise on/off`.
    pub fn label(&self) -> String {
        format!(
            "{} | {} | estimator: {} | decoupling: {} | noise: {}",
            self.scenario,
            self.mode,
            self.estimator,
            self.decoupling,
            if self.noise { "on" } else { "off" }
        )
    }
}

/// A recorded run.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Joint names in model order (all arms).
    pub joint_names: Vec<String>,
    /// Arm names, in the order of the per-arm wrench vectors.
    pub arm_names: Vec<String>,
    /// The wrench components each arm's estimate resolves (one per arm).
    pub arm_axes: Vec<Axes>,
    /// Samples in increasing time, one per control cycle (uniform period expected).
    pub samples: Vec<Sample>,
    /// Run description.
    pub meta: RunMeta,
}

impl Run {
    /// Empty run with the given names; push samples into [`Run::samples`].
    pub fn new(joint_names: Vec<String>, arm_names: Vec<String>, meta: RunMeta) -> Self {
        Self {
            arm_axes: vec![Axes::ALL; arm_names.len()],
            joint_names,
            arm_names,
            samples: Vec::new(),
            meta,
        }
    }

    /// Number of joints (all arms).
    pub fn n_joints(&self) -> usize {
        self.joint_names.len()
    }

    /// Number of arms.
    pub fn n_arms(&self) -> usize {
        self.arm_names.len()
    }

    /// Checks that every sample has one entry per joint / per arm and that time is finite and
    /// non-decreasing.
    pub fn validate(&self) -> Result<(), MetricsError> {
        let nj = self.n_joints();
        let na = self.n_arms();
        if self.arm_axes.len() != na {
            return Err(MetricsError::Shape(format!(
                "{} arm axes for {na} arms",
                self.arm_axes.len()
            )));
        }
        let mut prev_t = f64::NEG_INFINITY;
        for (i, s) in self.samples.iter().enumerate() {
            let joint_fields: [(&str, usize); 10] = [
                ("q_ref", s.q_ref.len()),
                ("qd_ref", s.qd_ref.len()),
                ("q_meas", s.q_meas.len()),
                ("q_true", s.q_true.len()),
                ("qd_true", s.qd_true.len()),
                ("q_est", s.q_est.len()),
                ("qd_est", s.qd_est.len()),
                ("tau_ext_true", s.tau_ext_true.len()),
                ("tau_ext_est", s.tau_ext_est.len()),
                ("effort", s.effort.len()),
            ];
            for (field, len) in joint_fields {
                if len != nj {
                    return Err(MetricsError::Shape(format!(
                        "sample {i}: {field} has {len} entries, expected {nj} (joints)"
                    )));
                }
            }
            for (field, len) in [("psi_est", s.psi_est.len()), ("psi_true", s.psi_true.len())] {
                if len != 0 && len != nj {
                    return Err(MetricsError::Shape(format!(
                        "sample {i}: {field} has {len} entries, expected {nj} (joints) or none"
                    )));
                }
            }
            for (field, len) in [
                ("wrench_true", s.wrench_true.len()),
                ("wrench_est", s.wrench_est.len()),
            ] {
                if len != na {
                    return Err(MetricsError::Shape(format!(
                        "sample {i}: {field} has {len} entries, expected {na} (arms)"
                    )));
                }
            }
            if !s.t.is_finite() || s.t < prev_t {
                return Err(MetricsError::Shape(format!(
                    "sample {i}: time {} is not finite or decreases (previous {prev_t})",
                    s.t
                )));
            }
            prev_t = s.t;
        }
        Ok(())
    }

    /// Index of the first sample with `t >= settle_s` (the start of the metrics window), or
    /// `samples.len()` if there is none.
    pub fn window_start(&self) -> usize {
        self.samples.partition_point(|s| s.t < self.meta.settle_s)
    }
}

/// Synthetic runs for the tests of code that consumes runs (metrics, CSV, plots).
#[doc(hidden)]
pub mod testing {
    use super::*;

    /// A run of `n` samples at period `dt` (t = i·dt), `nj` joints and `na` arms, all signals
    /// zero (the perturbation not recorded), then edited by `fill(t, sample)`.
    pub fn synthetic_run(
        n: usize,
        dt: f64,
        nj: usize,
        na: usize,
        mut fill: impl FnMut(f64, &mut Sample),
    ) -> Run {
        let joint_names = (0..nj)
            .map(|j| format!("arm{}_joint{}", j * na.max(1) / nj.max(1), j))
            .collect();
        let arm_names = (0..na).map(|a| format!("arm{a}")).collect();
        let mut run = Run::new(
            joint_names,
            arm_names,
            RunMeta::new("synthetic", "smcspo", "diagonal", false),
        );
        for i in 0..n {
            let t = i as f64 * dt;
            let z = vec![0.0; nj];
            let mut s = Sample {
                t,
                q_ref: z.clone(),
                qd_ref: z.clone(),
                q_meas: z.clone(),
                q_true: z.clone(),
                qd_true: z.clone(),
                q_est: z.clone(),
                qd_est: z.clone(),
                tau_ext_true: z.clone(),
                tau_ext_est: z.clone(),
                effort: z,
                wrench_true: vec![Wrench::ZERO; na],
                wrench_est: vec![Wrench::ZERO; na],
                external_active: false,
                psi_est: Vec::new(),
                psi_true: Vec::new(),
                estimate_valid: true,
            };
            fill(t, &mut s);
            run.samples.push(s);
        }
        run
    }
}
