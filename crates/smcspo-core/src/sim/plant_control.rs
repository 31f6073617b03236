//! The simulated robot's own joint-space controller, so that the simulator can stand for a
//! robot that is already controlled (a vendor's or ros2_control's controller) and an estimator
//! can watch it without commanding anything (the controller's `observe` mode).
//!
//! It follows [`References`] (the configured ones, the paper's cases as presets, and
//! trajectories received while running) from the state the robot's own encoders give: the
//! measured positions `q` and the velocities `q̇`. With `e = q_d − q`, `ė = q̇_d − q̇` and
//! `ω = 2π · bandwidth_hz`:
//!
//! - computed torque: `τ = M(q) (q̈_d + K_d ė + K_p e) + h(q, q̇)`, `K_p = ω²`, `K_d = 2ζω`, so
//!   that with the exact model the error obeys `ë + 2ζω ė + ω² e = −M(q)⁻¹ τ_ext`: every joint
//!   is the same second-order system, and an external torque leaves an error of
//!   `M⁻¹ τ_ext / ω²` at rest;
//! - PD with gravity compensation: `τ_i = K_p,i e_i + K_d,i ė_i + g_i(q)` with
//!   `K_p,i = ω² M_ii(q₀)`, `K_d,i = 2ζω M_ii(q₀)` (`q₀` the state at start), so that the
//!   bandwidth means the same on any arm: joint i alone, at q₀, is again
//!   `ë + 2ζω ė + ω² e = 0`. No feed-forward of `q̈_d` nor of the coupling: the error it leaves
//!   during motion is what such a controller leaves.
//!
//! Either is clamped at the URDF effort limits, as a drive saturates. The model is the one the
//! simulator integrates (an exact model); nothing here knows of the estimator or of ROS.

use super::SimParams;
use crate::model::{self, ChainData, Model};
use crate::params::{check_range, ParamError, Validate};
use crate::reference::{Desired, JointReference, References, Trajectory, TrajectoryError};
use serde::Deserialize;
use std::collections::BTreeMap;

/// Which controller the simulated robot runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantControlKind {
    /// None: the efforts come from outside (`joint_effort`), today's simulator.
    #[default]
    None,
    /// PD with gravity compensation.
    PdGravity,
    /// Computed torque (inverse dynamics) with the exact model.
    ComputedTorque,
}

impl PlantControlKind {
    pub const ALL: [PlantControlKind; 3] = [
        PlantControlKind::None,
        PlantControlKind::PdGravity,
        PlantControlKind::ComputedTorque,
    ];

    /// The name in parameter files and ROS parameters.
    pub fn as_str(self) -> &'static str {
        match self {
            PlantControlKind::None => "none",
            PlantControlKind::PdGravity => "pd_gravity",
            PlantControlKind::ComputedTorque => "computed_torque",
        }
    }
}

impl std::fmt::Display for PlantControlKind {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for PlantControlKind {
    type Err = String;
    fn from_str(s: &str) -> Result<PlantControlKind, String> {
        PlantControlKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| format!("'{s}' is not none, pd_gravity or computed_torque"))
    }
}

/// Range of [`PlantControlParams::bandwidth_hz`] (Hz).
pub const BANDWIDTH_RANGE_HZ: (f64, f64) = (1e-3, 100.0);
/// Range of [`PlantControlParams::damping_ratio`].
pub const DAMPING_RANGE: (f64, f64) = (1e-3, 10.0);

/// The `sim.plant_controller` section.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantControlParams {
    pub kind: PlantControlKind,
    /// Closed-loop bandwidth `ω / 2π` (Hz). The command is held over a publish period `T`:
    /// keep `ω T` well below 1 (5 Hz at 1 kHz: 0.03).
    pub bandwidth_hz: f64,
    /// `ζ` (1: critically damped).
    pub damping_ratio: f64,
}

impl Default for PlantControlParams {
    fn default() -> Self {
        PlantControlParams {
            kind: PlantControlKind::None,
            bandwidth_hz: 5.0,
            damping_ratio: 1.0,
        }
    }
}

impl Validate for PlantControlParams {
    fn validate_at(&self, p: &str) -> Result<(), ParamError> {
        let (lo, hi) = BANDWIDTH_RANGE_HZ;
        check_range(&format!("{p}.bandwidth_hz"), self.bandwidth_hz, lo, hi)?;
        let (lo, hi) = DAMPING_RANGE;
        check_range(&format!("{p}.damping_ratio"), self.damping_ratio, lo, hi)?;
        Ok(())
    }
}

/// Where [`PlantController::new`]'s errors point: the parameters' section and the reference's.
const KEY: &str = "sim.plant_controller";
const REFERENCE_KEY: &str = "scenario.reference";

/// The simulated robot's controller. Everything is allocated in [`PlantController::new`];
/// [`PlantController::command`] allocates nothing.
#[derive(Clone, Debug)]
pub struct PlantController {
    kind: PlantControlKind,
    params: PlantControlParams,
    model: Model,
    data: Vec<ChainData>,
    /// Index of each arm's first joint; `off[arms]` = total.
    off: Vec<usize>,
    refs: References,
    /// Per joint (model order): ω² and 2ζω, times `M_ii(q₀)` for the PD.
    kp: Vec<f64>,
    kd: Vec<f64>,
    effort: Vec<f64>,
    /// Computed torque's commanded acceleration `q̈_d + K_d ė + K_p e`.
    accel: Vec<f64>,
    tau: Vec<f64>,
}

impl PlantController {
    /// The controller `p` describes for `model`'s arms, following `reference` (by joint name;
    /// the joints without one hold where they are at start). Refused for kind `none` (nothing
    /// to build: see [`PlantController::from_sim`]), bad ranges, or a reference naming no
    /// joint of the arms; errors name the key.
    pub fn new(
        model: &Model,
        p: &PlantControlParams,
        reference: &BTreeMap<String, JointReference>,
    ) -> Result<PlantController, ParamError> {
        p.validate_at(KEY)?;
        if p.kind == PlantControlKind::None {
            return Err(ParamError::new(
                format!("{KEY}.kind"),
                "none: there is no built-in controller to build (pd_gravity or computed_torque)",
            ));
        }
        for (name, r) in reference {
            r.validate(&format!("{REFERENCE_KEY}.{name}"))?;
        }
        let refs = References::new(model, reference, REFERENCE_KEY)?;
        let n = model.nv();
        let mut off = vec![0];
        for c in &model.chains {
            off.push(off.last().copied().unwrap_or(0) + c.nv());
        }
        let omega = 2.0 * std::f64::consts::PI * p.bandwidth_hz;
        Ok(PlantController {
            kind: p.kind,
            params: p.clone(),
            data: model.new_data(),
            model: model.clone(),
            off,
            refs,
            kp: vec![omega * omega; n],
            kd: vec![2.0 * p.damping_ratio * omega; n],
            effort: model
                .chains
                .iter()
                .flat_map(|c| c.joints.iter().map(|j| j.limits.effort))
                .collect(),
            accel: vec![0.0; n],
            tau: vec![0.0; n],
        })
    }

    /// The simulator's built-in controller as `sim.plant_controller` configures it, following
    /// `reference` (a scenario's: the motion our controller follows in that case); `None` for
    /// kind `none` (the efforts come from outside).
    pub fn from_sim(
        model: &Model,
        sim: &SimParams,
        reference: &BTreeMap<String, JointReference>,
    ) -> Result<Option<PlantController>, ParamError> {
        match sim.plant_controller.kind {
            PlantControlKind::None => Ok(None),
            _ => PlantController::new(model, &sim.plant_controller, reference).map(Some),
        }
    }

    pub fn kind(&self) -> PlantControlKind {
        self.kind
    }

    pub fn params(&self) -> &PlantControlParams {
        &self.params
    }

    /// The torque (model order, N·m or N) from the state the robot's own encoders give at `t`
    /// (s): measured positions `q` and velocities `qd`, one per joint of the arms in model
    /// order. The references start here at the first call (and the first after
    /// [`PlantController::reset`]): joints without a configured one hold `q`. Clamped at the
    /// URDF effort limits. No allocation; inputs of the wrong length change nothing (the last
    /// torque is returned).
    pub fn command(&mut self, t: f64, q: &[f64], qd: &[f64]) -> &[f64] {
        let n = self.tau.len();
        if q.len() != n || qd.len() != n {
            return &self.tau;
        }
        if !self.refs.is_started() {
            self.start(t, q);
        }
        for (i, chain) in self.model.chains.iter().enumerate() {
            let r = self.off[i]..self.off[i + 1];
            let data = &mut self.data[i];
            let (qa, qda) = (&q[r.clone()], &qd[r.clone()]);
            match self.kind {
                PlantControlKind::ComputedTorque => {
                    for j in r.clone() {
                        let d = self.refs.eval(j, t);
                        self.accel[j] =
                            d.qdd + self.kd[j] * (d.qd - qd[j]) + self.kp[j] * (d.q - q[j]);
                    }
                    model::forward_kinematics(chain, data, qa);
                    model::mass_bias_jacobian_after_fk(chain, data, qda);
                    let a = &self.accel[r.clone()];
                    for (row, tau) in self.tau[r.clone()].iter_mut().enumerate() {
                        let m_a: f64 = a
                            .iter()
                            .enumerate()
                            .map(|(c, x)| data.mass[(row, c)] * x)
                            .sum();
                        *tau = m_a + data.tau[row];
                    }
                }
                PlantControlKind::PdGravity => {
                    let g = model::gravity(chain, data, qa);
                    for (row, j) in r.clone().enumerate() {
                        let d = self.refs.eval(j, t);
                        self.tau[j] =
                            self.kp[j] * (d.q - q[j]) + self.kd[j] * (d.qd - qd[j]) + g[row];
                    }
                }
                // `new` builds no controller of kind none.
                PlantControlKind::None => self.tau[r].fill(0.0),
            }
        }
        for (tau, lim) in self.tau.iter_mut().zip(&self.effort) {
            *tau = tau.clamp(-lim, *lim);
        }
        &self.tau
    }

    /// Start the references at `t` from `q`; the PD's gains from `M_ii(q)`.
    fn start(&mut self, t: f64, q: &[f64]) {
        self.refs.start(t, q);
        if self.kind != PlantControlKind::PdGravity {
            return;
        }
        let omega = 2.0 * std::f64::consts::PI * self.params.bandwidth_hz;
        let zeta = self.params.damping_ratio;
        for (i, chain) in self.model.chains.iter().enumerate() {
            let r = self.off[i]..self.off[i + 1];
            let m = model::crba(chain, &mut self.data[i], &q[r.clone()]);
            for (row, j) in r.enumerate() {
                let mii = m[(row, row)];
                self.kp[j] = omega * omega * mii;
                self.kd[j] = 2.0 * zeta * omega * mii;
            }
        }
    }

    /// Take a trajectory received at `now` (s, the clock of `command`'s `t`): refused whole
    /// with the reason (the motion in progress goes on), or the time it takes over. Refused
    /// before the first [`PlantController::command`] (where the joints are is not known).
    pub fn set_trajectory(&mut self, now: f64, tr: &Trajectory) -> Result<f64, TrajectoryError> {
        self.refs.accept(now, tr)
    }

    pub fn references(&self) -> &References {
        &self.refs
    }

    /// The desired state of every joint at `t` into `out` (model order; as many as both
    /// have), for records. Before the first command the holds are not known yet (0).
    pub fn desired(&self, t: f64, out: &mut [Desired]) {
        for (j, d) in out.iter_mut().enumerate().take(self.tau.len()) {
            *d = self.refs.eval(j, t);
        }
    }

    /// Start again: the references (and the PD's gains) start at the next
    /// [`PlantController::command`], received trajectories are forgotten.
    pub fn reset(&mut self) {
        self.refs.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::build;
    use crate::params::section_from_str;
    use crate::reference::{Move, Shape, TrajectoryPoint};
    use nalgebra::Vector3;

    /// One arm of two revolute joints about y (gravity acts), limits ±2 rad, 10 N·m.
    fn model() -> Model {
        let link = |n: &str| {
            format!(
                r#"<link name="{n}"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
                <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
            )
        };
        let joint = |n: &str, p: &str, c: &str| {
            format!(
                r#"<joint name="{n}" type="revolute"><parent link="{p}"/><child link="{c}"/>
                <origin xyz="0.2 0 0"/><axis xyz="0 1 0"/>
                <limit lower="-2" upper="2" effort="10" velocity="3"/></joint>"#
            )
        };
        let urdf = format!(
            r#"<robot name="t"><link name="base"/>{}{}{}{}</robot>"#,
            link("l1"),
            link("l2"),
            joint("j1", "base", "l1"),
            joint("j2", "l1", "l2"),
        );
        build(
            "test",
            &urdf,
            &[("arm", "l2")],
            Vector3::new(0.0, 0.0, -9.81),
        )
        .unwrap()
    }

    fn params(kind: PlantControlKind) -> PlantControlParams {
        PlantControlParams {
            kind,
            ..Default::default()
        }
    }

    fn step_reference() -> BTreeMap<String, JointReference> {
        let mut r = BTreeMap::new();
        r.insert(
            "j1".to_string(),
            JointReference {
                initial_rad: 0.2,
                moves: vec![Move {
                    shape: Shape::Quintic,
                    start_s: 0.0,
                    amplitude_rad: 0.5,
                    time_constant_s: 1.0,
                }],
            },
        );
        r
    }

    /// Computed torque is `M (q̈_d + K_d ė + K_p e) + h`, term by term, against the model's
    /// own algorithms.
    #[test]
    fn computed_torque_is_the_inverse_dynamics_of_the_commanded_acceleration() {
        let m = model();
        let mut pc = PlantController::new(
            &m,
            &params(PlantControlKind::ComputedTorque),
            &step_reference(),
        )
        .unwrap();
        // Started at t = 1 (the configured reference's clock starts there), j2 found at -0.1.
        pc.command(1.0, &[0.2, -0.1], &[0.0, 0.0]);
        let (q, qd) = ([0.35, -0.1], [0.3, 0.2]);
        let t = 0.4;
        let tau = pc.command(1.0 + t, &q, &qd).to_vec();
        let w = 2.0 * std::f64::consts::PI * 5.0;
        let d0 = step_reference()["j1"].eval(t);
        // j2 holds where it was found at the first command.
        let a = [
            d0.qdd + 2.0 * w * (d0.qd - qd[0]) + w * w * (d0.q - q[0]),
            2.0 * w * (0.0 - qd[1]) + w * w * (-0.1 - q[1]),
        ];
        let mut data = ChainData::new(&m.chains[0]);
        let want = model::rnea(&m.chains[0], &mut data, &q, &qd, &a, None);
        for j in 0..2 {
            assert!(
                want[j].abs() < 10.0,
                "{j}: saturated, the test would not see the law"
            );
            assert!((tau[j] - want[j]).abs() < 1e-9, "{j}: {tau:?} {want}");
        }
    }

    /// The PD's gains are ω² M_ii and 2ζω M_ii at the state found at start, kept until a
    /// reset; gravity is compensated exactly (at the reference, at rest: τ = g).
    #[test]
    fn pd_gains_follow_the_mass_matrix_at_start_and_gravity_is_compensated() {
        let m = model();
        let mut pc =
            PlantController::new(&m, &params(PlantControlKind::PdGravity), &BTreeMap::new())
                .unwrap();
        let q0 = [0.3, -0.4];
        let tau = pc.command(0.0, &q0, &[0.0, 0.0]).to_vec();
        let mut data = ChainData::new(&m.chains[0]);
        let g = model::gravity(&m.chains[0], &mut data, &q0).clone();
        assert!((tau[0] - g[0]).abs() < 1e-12 && (tau[1] - g[1]).abs() < 1e-12);
        let mass = model::crba(&m.chains[0], &mut data, &q0).clone();
        let w = 2.0 * std::f64::consts::PI * 5.0;
        // A small error elsewhere: the gains are those of q0, not of q.
        let (q, qd) = ([0.31, -0.38], [0.05, -0.02]);
        let tau = pc.command(0.1, &q, &qd).to_vec();
        let g = model::gravity(&m.chains[0], &mut data, &q).clone();
        for j in 0..2 {
            let want = w * w * mass[(j, j)] * (q0[j] - q[j])
                + 2.0 * w * mass[(j, j)] * (0.0 - qd[j])
                + g[j];
            assert!((tau[j] - want).abs() < 1e-9, "{j}: {} vs {want}", tau[j]);
        }
        // Reset: held where found at the next command.
        pc.reset();
        let tau = pc.command(0.2, &q, &[0.0, 0.0]).to_vec();
        assert!((tau[0] - g[0]).abs() < 1e-12 && (tau[1] - g[1]).abs() < 1e-12);
        let mut d = [Desired::default(); 2];
        pc.desired(5.0, &mut d);
        assert_eq!((d[0].q, d[1].q), (q[0], q[1]));
    }

    #[test]
    fn commands_are_clamped_and_wrong_lengths_change_nothing() {
        let m = model();
        let mut pc = PlantController::new(
            &m,
            &params(PlantControlKind::ComputedTorque),
            &BTreeMap::new(),
        )
        .unwrap();
        pc.command(0.0, &[0.0, 0.0], &[0.0, 0.0]);
        // Far from the hold: saturated at the URDF's 10 N·m.
        let tau = pc.command(0.001, &[1.5, 1.5], &[0.0, 0.0]).to_vec();
        assert!(tau.iter().all(|x| x.abs() == 10.0), "{tau:?}");
        assert_eq!(pc.command(0.002, &[0.0], &[0.0, 0.0]), &tau[..]);
    }

    #[test]
    fn trajectories_are_followed_and_refused_before_the_first_command() {
        let m = model();
        let mut pc = PlantController::new(
            &m,
            &params(PlantControlKind::ComputedTorque),
            &BTreeMap::new(),
        )
        .unwrap();
        let tr = Trajectory {
            start: None,
            joint_names: vec!["j2".into()],
            points: vec![TrajectoryPoint {
                time_from_start: 1.0,
                positions: vec![0.5],
                ..Default::default()
            }],
        };
        assert_eq!(
            pc.set_trajectory(0.0, &tr),
            Err(TrajectoryError::NotStarted)
        );
        pc.command(0.0, &[0.1, 0.2], &[0.0, 0.0]);
        assert_eq!(pc.set_trajectory(0.5, &tr), Ok(0.5));
        let mut d = [Desired::default(); 2];
        pc.desired(2.0, &mut d);
        assert_eq!((d[0].q, d[1].q), (0.1, 0.5));
        assert!(pc.references().follows_trajectory(1, 1.0));
    }

    #[test]
    fn parameters_are_checked_with_their_keys() {
        let m = model();
        let bad = |p: PlantControlParams| {
            PlantController::new(&m, &p, &BTreeMap::new())
                .unwrap_err()
                .to_string()
        };
        let e = bad(params(PlantControlKind::None));
        assert!(e.starts_with("sim.plant_controller.kind: none"), "{e}");
        let mut p = params(PlantControlKind::PdGravity);
        p.bandwidth_hz = 0.0;
        assert!(
            bad(p.clone()).starts_with("sim.plant_controller.bandwidth_hz: must be in"),
            "{}",
            bad(p)
        );
        let mut p = params(PlantControlKind::PdGravity);
        p.damping_ratio = f64::NAN;
        assert!(bad(p).starts_with("sim.plant_controller.damping_ratio: must be finite"));
        let mut r = BTreeMap::new();
        r.insert("j9".to_string(), JointReference::default());
        let e = PlantController::new(&m, &params(PlantControlKind::PdGravity), &r)
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("scenario.reference.j9: is not a joint"),
            "{e}"
        );
        // From YAML: names, unknown keys, defaults.
        let p: PlantControlParams = section_from_str(
            "t.yaml",
            "plant_controller: {kind: computed_torque, bandwidth_hz: 3}\n",
            "plant_controller",
        )
        .unwrap();
        assert_eq!(p.kind, PlantControlKind::ComputedTorque);
        assert_eq!((p.bandwidth_hz, p.damping_ratio), (3.0, 1.0));
        let e = section_from_str::<PlantControlParams>(
            "t.yaml",
            "plant_controller: {kind: pid}\n",
            "plant_controller",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("unknown variant `pid`"), "{e}");
        assert_eq!(
            "pd_gravity".parse::<PlantControlKind>(),
            Ok(PlantControlKind::PdGravity)
        );
        assert!("PD".parse::<PlantControlKind>().is_err());
        let mut sim = SimParams::default();
        assert!(PlantController::from_sim(&m, &sim, &BTreeMap::new())
            .unwrap()
            .is_none());
        sim.plant_controller.kind = PlantControlKind::PdGravity;
        assert!(PlantController::from_sim(&m, &sim, &BTreeMap::new())
            .unwrap()
            .is_some());
    }
}
