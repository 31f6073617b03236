//! Joint trajectories received while running, as the ros2_controllers joint trajectory
//! controller (JTC) takes them: joint names in any order, points with `time_from_start`,
//! positions required, velocities and accelerations optional.
//!
//! Between two points the interpolation is the JTC's `splines`: quintic where both ends give
//! velocities and accelerations, cubic where both give velocities, linear otherwise; after the
//! last point the joint holds its position. Where we differ from the JTC, on purpose:
//! - the motion in progress is never cut: a new trajectory starts from the desired state of
//!   the one it replaces at the time it takes over (its start, or now), and points already in
//!   the past are dropped instead of jumping into the middle of a segment;
//! - it may name only some joints (the JTC's `allow_partial_joints_goal`): the others go on
//!   with what they were following;
//! - a start stamp in the future keeps the motion in progress until then.
//!
//! A trajectory with no points stops the joints it names (all of them when it names none)
//! where their desired position is now, as the JTC's empty trajectory does. A single point is
//! a setpoint: reached at its `time_from_start` (at once with 0).

use super::{Desired, JointReference};
use crate::model::{Limits, Model};
use crate::params::ParamError;
use std::collections::BTreeMap;

/// One point of a [`Trajectory`] (values in the order of its `joint_names`; SI units).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TrajectoryPoint {
    /// Time after the trajectory's start (s).
    pub time_from_start: f64,
    pub positions: Vec<f64>,
    /// Empty, or one per joint.
    pub velocities: Vec<f64>,
    /// Empty, or one per joint (only with velocities).
    pub accelerations: Vec<f64>,
}

/// A trajectory as `trajectory_msgs/msg/JointTrajectory` carries it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trajectory {
    /// Start (s, the clock of the measurements); `None` (a zero stamp): on reception.
    pub start: Option<f64>,
    pub joint_names: Vec<String>,
    pub points: Vec<TrajectoryPoint>,
}

/// Why a trajectory was refused; the motion in progress goes on unchanged.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TrajectoryError {
    #[error("no measurement yet: where the joints are is not known")]
    NotStarted,
    #[error("observe mode: nothing is commanded")]
    Observing,
    #[error("joint_names is empty but there are {0} points")]
    NoJoints(usize),
    #[error("joint '{0}' is not a joint of the arms (known: {1})")]
    UnknownJoint(String, String),
    #[error("joint '{0}' is locked (not on an arm's path): it is not commanded")]
    LockedJoint(String),
    #[error("joint '{0}' is named twice")]
    DuplicateJoint(String),
    #[error("header.stamp {0} s is not a time")]
    Start(f64),
    #[error("points[{point}].{field}: {got} values for {expected} joints")]
    Length {
        point: usize,
        field: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("points[{point}].accelerations given without velocities")]
    AccelerationsWithoutVelocities { point: usize },
    #[error("points[{point}].{field} of joint '{joint}' is not finite ({value})")]
    NonFinite {
        point: usize,
        field: &'static str,
        joint: String,
        value: f64,
    },
    #[error("points[{point}].time_from_start {t} s is negative or not finite")]
    Time { point: usize, t: f64 },
    #[error("points[{point}].time_from_start {t} s does not come after points[{}]'s {previous} s", point - 1)]
    NotIncreasing { point: usize, t: f64, previous: f64 },
    #[error("points[{point}].positions of joint '{joint}': {value} rad is beyond its limits [{lower}, {upper}]")]
    BeyondLimits {
        point: usize,
        joint: String,
        value: f64,
        lower: f64,
        upper: f64,
    },
    #[error("points[{point}].velocities of joint '{joint}': |{value}| exceeds its limit {limit}")]
    BeyondVelocity {
        point: usize,
        joint: String,
        value: f64,
        limit: f64,
    },
}

impl TrajectoryError {
    /// The class of the refusal, as a rate-limiter key: each kind of mistake is reported.
    pub fn kind(&self) -> &'static str {
        use TrajectoryError as E;
        match self {
            E::NotStarted => "not started",
            E::Observing => "observing",
            E::NoJoints(_) => "no joints",
            E::UnknownJoint(..) => "unknown joint",
            E::LockedJoint(_) => "locked joint",
            E::DuplicateJoint(_) => "duplicate joint",
            E::Start(_) => "start",
            E::Length { .. } => "length",
            E::AccelerationsWithoutVelocities { .. } => "accelerations",
            E::NonFinite { .. } => "non-finite",
            E::Time { .. } => "time",
            E::NotIncreasing { .. } => "not increasing",
            E::BeyondLimits { .. } => "limits",
            E::BeyondVelocity { .. } => "velocity",
        }
    }
}

/// A knot of one joint's received trajectory, at absolute time `t`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Knot {
    t: f64,
    q: f64,
    qd: Option<f64>,
    qdd: Option<f64>,
}

/// `q(t) = Σ c_k (t − t0)^k` on `[t0, t1)`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Segment {
    t0: f64,
    t1: f64,
    c: [f64; 6],
}

/// One joint's received trajectory: segments, then a hold at `end_q`. Before `base_until`
/// the joint still follows its configured reference (a trajectory whose start is in the
/// future, taking over from it).
#[derive(Clone, Debug, PartialEq)]
struct JointSpline {
    base_until: f64,
    segs: Vec<Segment>,
    end_q: f64,
}

impl JointSpline {
    /// The desired state at `t ≥ base_until`.
    fn eval(&self, t: f64) -> Desired {
        let i = self.segs.partition_point(|s| s.t1 <= t);
        match self.segs.get(i) {
            Some(s) if t >= s.t0 => poly(&s.c, t - s.t0),
            _ => Desired {
                q: self.end_q,
                qd: 0.0,
                qdd: 0.0,
            },
        }
    }
}

/// The segment between two knots: quintic where both ends give q̇ and q̈, cubic Hermite where
/// both give q̇, linear otherwise (the JTC's `splines`).
fn segment(a: &Knot, b: &Knot) -> Segment {
    let h = b.t - a.t;
    let dq = b.q - a.q;
    let c = match (a.qd, b.qd, a.qdd, b.qdd) {
        (Some(va), Some(vb), Some(aa), Some(ab)) => {
            let (h2, h3) = (h * h, h * h * h);
            [
                a.q,
                va,
                0.5 * aa,
                (20.0 * dq - (8.0 * vb + 12.0 * va) * h - (3.0 * aa - ab) * h2) / (2.0 * h3),
                (-30.0 * dq + (14.0 * vb + 16.0 * va) * h + (3.0 * aa - 2.0 * ab) * h2)
                    / (2.0 * h3 * h),
                (12.0 * dq - 6.0 * (vb + va) * h - (aa - ab) * h2) / (2.0 * h3 * h2),
            ]
        }
        (Some(va), Some(vb), _, _) => [
            a.q,
            va,
            (3.0 * dq - (2.0 * va + vb) * h) / (h * h),
            (-2.0 * dq + (va + vb) * h) / (h * h * h),
            0.0,
            0.0,
        ],
        _ => [a.q, dq / h, 0.0, 0.0, 0.0, 0.0],
    };
    Segment {
        t0: a.t,
        t1: b.t,
        c,
    }
}

/// `Σ c_k s^k` and its first two derivatives (Horner).
fn poly(c: &[f64; 6], s: f64) -> Desired {
    let (mut q, mut qd, mut qdd) = (0.0, 0.0, 0.0);
    for k in (0..6).rev() {
        q = q * s + c[k];
    }
    for k in (1..6).rev() {
        qd = qd * s + k as f64 * c[k];
    }
    for k in (2..6).rev() {
        qdd = qdd * s + (k * (k - 1)) as f64 * c[k];
    }
    Desired { q, qd, qdd }
}

/// What a joint follows: its configured reference (or a hold where it was found at start),
/// with the trajectories received on top. Time is absolute (the measurements' clock); the
/// configured references run on `t − t₀`, `t₀` the time of [`References::start`].
#[derive(Clone, Debug)]
pub struct References {
    names: Vec<String>,
    limits: Vec<Limits>,
    locked: Vec<String>,
    base: Vec<Option<JointReference>>,
    hold: Vec<f64>,
    traj: Vec<Option<JointSpline>>,
    /// The last start's time; `started` false before the first and after a reset.
    origin: f64,
    started: bool,
}

impl References {
    /// The arms' joints of `model`, each with its reference from `configured` (by joint name)
    /// if it has one; the others will hold the position found at start.
    pub fn new(
        model: &Model,
        configured: &BTreeMap<String, JointReference>,
        key: &str,
    ) -> Result<References, ParamError> {
        let names = model.joint_names();
        if let Some(bad) = configured.keys().find(|k| !names.contains(k)) {
            return Err(ParamError::new(
                format!("{key}.{bad}"),
                "is not a joint of the model",
            ));
        }
        let n = names.len();
        Ok(References {
            base: names.iter().map(|j| configured.get(j).cloned()).collect(),
            limits: model
                .chains
                .iter()
                .flat_map(|c| c.joints.iter().map(|j| j.limits))
                .collect(),
            locked: model.locked.iter().map(|l| l.name.clone()).collect(),
            names,
            hold: vec![0.0; n],
            traj: vec![None; n],
            origin: 0.0,
            started: false,
        })
    }

    /// Start (again) at `t` with the joints at `q` (model order): the configured references'
    /// clock starts, joints without one hold `q`, received trajectories are forgotten.
    pub fn start(&mut self, t: f64, q: &[f64]) {
        self.origin = t;
        self.started = true;
        self.hold.copy_from_slice(q);
        self.traj.iter_mut().for_each(|x| *x = None);
    }

    /// Forget everything: the next [`References::start`] begins again.
    pub fn reset(&mut self) {
        self.started = false;
        self.traj.iter_mut().for_each(|x| *x = None);
    }

    pub fn is_started(&self) -> bool {
        self.started
    }

    /// The last start's time (s; 0 before the first).
    pub fn origin(&self) -> f64 {
        self.origin
    }

    /// Joint `j` has a configured reference (else it holds where it was found).
    pub fn is_configured(&self, j: usize) -> bool {
        self.base[j].is_some()
    }

    /// A received trajectory governs joint `j` at `t`.
    pub fn follows_trajectory(&self, j: usize, t: f64) -> bool {
        matches!(&self.traj[j], Some(s) if t >= s.base_until)
    }

    fn base_eval(&self, j: usize, t: f64) -> Desired {
        match &self.base[j] {
            Some(r) => r.eval(t - self.origin),
            None => Desired {
                q: self.hold[j],
                qd: 0.0,
                qdd: 0.0,
            },
        }
    }

    /// The desired state of joint `j` (model order) at `t`. No allocation.
    pub fn eval(&self, j: usize, t: f64) -> Desired {
        match &self.traj[j] {
            Some(s) if t >= s.base_until => s.eval(t),
            _ => self.base_eval(j, t),
        }
    }

    /// Take a trajectory received at `now`: checked whole first (refused, nothing changes),
    /// then it replaces what each joint it names was following, from its start (or `now`).
    /// Returns the time it takes over.
    pub fn accept(&mut self, now: f64, tr: &Trajectory) -> Result<f64, TrajectoryError> {
        if !self.started {
            return Err(TrajectoryError::NotStarted);
        }
        let cols = self.check(tr)?;
        let start = tr.start.unwrap_or(now);
        let takeover = start.max(now);
        let targets: Vec<usize> = if tr.joint_names.is_empty() {
            (0..self.names.len()).collect()
        } else {
            cols
        };
        for (c, &j) in targets.iter().enumerate() {
            let d = self.eval(j, takeover);
            // What came before the takeover: a received trajectory's segments, cut there (the
            // same curves up to it), or the configured reference (`base_until`).
            let (base_until, mut segs) = match self.traj[j].take() {
                Some(old) if old.base_until < takeover => {
                    let mut segs: Vec<Segment> = old
                        .segs
                        .iter()
                        .filter(|s| s.t0 < takeover)
                        .map(|s| Segment {
                            t1: s.t1.min(takeover),
                            ..*s
                        })
                        .collect();
                    let end = segs.last().map_or(old.base_until, |s| s.t1);
                    if end < takeover {
                        // The old trajectory's final hold, up to the takeover.
                        let mut c = [0.0; 6];
                        c[0] = old.end_q;
                        segs.push(Segment {
                            t0: end,
                            t1: takeover,
                            c,
                        });
                    }
                    (old.base_until, segs)
                }
                _ => (takeover, Vec::new()),
            };
            let mut from = Knot {
                t: takeover,
                q: d.q,
                qd: Some(d.qd),
                qdd: Some(d.qdd),
            };
            let mut end_q = d.q; // an empty trajectory: stop here
            for p in &tr.points {
                let t = start + p.time_from_start;
                end_q = p.positions[c]; // every point in the past: go to the last one now
                if t <= takeover {
                    continue;
                }
                let to = Knot {
                    t,
                    q: p.positions[c],
                    qd: p.velocities.get(c).copied(),
                    qdd: p.accelerations.get(c).copied(),
                };
                segs.push(segment(&from, &to));
                from = to;
            }
            self.traj[j] = Some(JointSpline {
                base_until,
                segs,
                end_q,
            });
        }
        Ok(takeover)
    }

    /// The whole message's checks; the model columns of its joints.
    fn check(&self, tr: &Trajectory) -> Result<Vec<usize>, TrajectoryError> {
        use TrajectoryError as E;
        if tr.joint_names.is_empty() && !tr.points.is_empty() {
            return Err(E::NoJoints(tr.points.len()));
        }
        if let Some(s) = tr.start {
            if !s.is_finite() || s < 0.0 {
                return Err(E::Start(s));
            }
        }
        let mut cols = Vec::with_capacity(tr.joint_names.len());
        for (i, name) in tr.joint_names.iter().enumerate() {
            if tr.joint_names[..i].contains(name) {
                return Err(E::DuplicateJoint(name.clone()));
            }
            match self.names.iter().position(|n| n == name) {
                Some(j) => cols.push(j),
                None if self.locked.contains(name) => return Err(E::LockedJoint(name.clone())),
                None => return Err(E::UnknownJoint(name.clone(), self.names.join(", "))),
            }
        }
        let n = cols.len();
        let mut previous: Option<f64> = None;
        for (p, pt) in tr.points.iter().enumerate() {
            let t = pt.time_from_start;
            if !t.is_finite() || t < 0.0 {
                return Err(E::Time { point: p, t });
            }
            if let Some(prev) = previous {
                if t <= prev {
                    return Err(E::NotIncreasing {
                        point: p,
                        t,
                        previous: prev,
                    });
                }
            }
            previous = Some(t);
            for (field, v, optional) in [
                ("positions", &pt.positions, false),
                ("velocities", &pt.velocities, true),
                ("accelerations", &pt.accelerations, true),
            ] {
                if v.len() != n && !(optional && v.is_empty()) {
                    return Err(E::Length {
                        point: p,
                        field,
                        expected: n,
                        got: v.len(),
                    });
                }
                if let Some(c) = v.iter().position(|x| !x.is_finite()) {
                    return Err(E::NonFinite {
                        point: p,
                        field,
                        joint: tr.joint_names[c].clone(),
                        value: v[c],
                    });
                }
            }
            if !pt.accelerations.is_empty() && pt.velocities.is_empty() {
                return Err(E::AccelerationsWithoutVelocities { point: p });
            }
            for (c, &j) in cols.iter().enumerate() {
                let l = self.limits[j];
                let q = pt.positions[c];
                if q < l.lower || q > l.upper {
                    return Err(E::BeyondLimits {
                        point: p,
                        joint: self.names[j].clone(),
                        value: q,
                        lower: l.lower,
                        upper: l.upper,
                    });
                }
                if let Some(&v) = pt.velocities.get(c) {
                    if v.abs() > l.velocity {
                        return Err(E::BeyondVelocity {
                            point: p,
                            joint: self.names[j].clone(),
                            value: v,
                            limit: l.velocity,
                        });
                    }
                }
            }
        }
        Ok(cols)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::build;
    use crate::reference::Move;
    use crate::reference::Shape;
    use nalgebra::Vector3;

    /// Two revolute joints (limits ±2 rad, 3 rad/s) and a gripper finger that is locked.
    fn model() -> Model {
        let link = |n: &str| {
            format!(
                r#"<link name="{n}"><inertial><mass value="1"/><origin xyz="0.1 0 0"/>
                <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>"#
            )
        };
        let joint = |n: &str, p: &str, c: &str, kind: &str| {
            format!(
                r#"<joint name="{n}" type="{kind}"><parent link="{p}"/><child link="{c}"/>
                <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>
                <limit lower="-2" upper="2" effort="10" velocity="3"/></joint>"#
            )
        };
        let urdf = format!(
            r#"<robot name="t"><link name="base"/>{}{}{}{}{}{}</robot>"#,
            link("l1"),
            link("l2"),
            link("finger"),
            joint("j1", "base", "l1", "revolute"),
            joint("j2", "l1", "l2", "revolute"),
            joint("finger_joint", "l1", "finger", "revolute"),
        );
        build(
            "test",
            &urdf,
            &[("arm", "l2")],
            Vector3::new(0.0, 0.0, -9.81),
        )
        .unwrap()
    }

    fn point(t: f64, q: &[f64]) -> TrajectoryPoint {
        TrajectoryPoint {
            time_from_start: t,
            positions: q.to_vec(),
            ..Default::default()
        }
    }

    fn traj(names: &[&str], points: Vec<TrajectoryPoint>) -> Trajectory {
        Trajectory {
            start: None,
            joint_names: names.iter().map(|s| s.to_string()).collect(),
            points,
        }
    }

    fn started() -> References {
        let mut r = References::new(&model(), &BTreeMap::new(), "ref").unwrap();
        r.start(10.0, &[0.1, -0.2]);
        r
    }

    #[test]
    fn holds_where_found_until_a_trajectory_comes() {
        let r = started();
        assert_eq!(r.eval(0, 12.0).q, 0.1);
        assert_eq!(
            r.eval(1, 99.0),
            Desired {
                q: -0.2,
                qd: 0.0,
                qdd: 0.0
            }
        );
    }

    #[test]
    fn a_configured_reference_runs_on_its_own_clock() {
        let mut conf = BTreeMap::new();
        conf.insert(
            "j1".to_string(),
            JointReference {
                initial_rad: 0.5,
                moves: vec![Move {
                    shape: Shape::Step,
                    start_s: 1.0,
                    amplitude_rad: 0.25,
                    time_constant_s: 1.0,
                }],
            },
        );
        let mut r = References::new(&model(), &conf, "ref").unwrap();
        r.start(10.0, &[0.0, 0.3]);
        assert_eq!(r.eval(0, 10.5).q, 0.5);
        assert_eq!(r.eval(0, 11.5).q, 0.75);
        assert_eq!(r.eval(1, 11.5).q, 0.3);
        let mut bad = BTreeMap::new();
        bad.insert("nope".to_string(), JointReference::default());
        let e = References::new(&model(), &bad, "control.reference").unwrap_err();
        assert!(e.to_string().contains("control.reference.nope"), "{e}");
    }

    #[test]
    fn positions_only_interpolate_linearly_from_the_current_state() {
        let mut r = started();
        // Names in another order than the model's.
        let t = traj(
            &["j2", "j1"],
            vec![point(1.0, &[0.8, 1.1]), point(3.0, &[0.0, 1.1])],
        );
        assert_eq!(r.accept(10.0, &t), Ok(10.0));
        let d = r.eval(0, 10.5);
        assert!(
            (d.q - 0.6).abs() < 1e-12 && (d.qd - 1.0).abs() < 1e-12,
            "{d:?}"
        );
        let d = r.eval(1, 12.0);
        assert!(
            (d.q - 0.4).abs() < 1e-12 && (d.qd + 0.4).abs() < 1e-12,
            "{d:?}"
        );
        // After the last point: hold it.
        assert_eq!(
            r.eval(1, 20.0),
            Desired {
                q: 0.0,
                qd: 0.0,
                qdd: 0.0
            }
        );
        assert_eq!(r.eval(0, 20.0).q, 1.1);
        assert!(r.follows_trajectory(0, 10.0));
    }

    /// Cubic and quintic segments meet their end conditions, and their derivatives are those
    /// of their positions (numerically).
    #[test]
    fn splines_meet_their_ends_and_are_consistent() {
        for with_acc in [false, true] {
            let mut r = started();
            let mut p = point(2.0, &[1.0, 0.5]);
            p.velocities = vec![0.4, -0.3];
            if with_acc {
                p.accelerations = vec![0.2, 0.1];
            }
            let mut q = point(4.0, &[1.5, 0.0]);
            q.velocities = vec![0.0, 0.0];
            if with_acc {
                q.accelerations = vec![0.0, 0.0];
            }
            r.accept(10.0, &traj(&["j1", "j2"], vec![p.clone(), q]))
                .unwrap();
            let d = r.eval(0, 12.0);
            assert!(
                (d.q - 1.0).abs() < 1e-12 && (d.qd - 0.4).abs() < 1e-9,
                "{d:?}"
            );
            if with_acc {
                assert!((d.qdd - 0.2).abs() < 1e-9, "{d:?}");
            }
            // From the current state (at rest, no acceleration) to the first point.
            let d0 = r.eval(1, 10.0);
            assert!((d0.q + 0.2).abs() < 1e-12 && d0.qd.abs() < 1e-12, "{d0:?}");
            let h = 1e-6;
            for k in 1..80 {
                let t = 10.0 + 0.049 * k as f64;
                for j in 0..2 {
                    let (a, b, c) = (r.eval(j, t - h), r.eval(j, t), r.eval(j, t + h));
                    assert!(((c.q - a.q) / (2.0 * h) - b.qd).abs() < 1e-5, "q̇ {j} {t}");
                    assert!(
                        ((c.qd - a.qd) / (2.0 * h) - b.qdd).abs() < 1e-4,
                        "q̈ {j} {t}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_single_point_is_a_setpoint() {
        let mut r = started();
        r.accept(11.0, &traj(&["j1"], vec![point(0.0, &[1.5])]))
            .unwrap();
        assert_eq!(r.eval(0, 11.0).q, 1.5);
        // The other joint is not named: it goes on holding.
        assert_eq!(r.eval(1, 11.0).q, -0.2);
        r.accept(12.0, &traj(&["j2"], vec![point(2.0, &[0.2])]))
            .unwrap();
        let d = r.eval(1, 13.0);
        assert!((d.q - 0.0).abs() < 1e-12, "{d:?}");
    }

    /// A new trajectory starts from where the one in progress is, without a jump.
    #[test]
    fn a_new_trajectory_replaces_the_one_in_progress_without_a_jump() {
        let mut r = started();
        r.accept(10.0, &traj(&["j1"], vec![point(2.0, &[1.1])]))
            .unwrap();
        let before = r.eval(0, 11.0);
        r.accept(11.0, &traj(&["j1"], vec![point(1.0, &[-1.0])]))
            .unwrap();
        let after = r.eval(0, 11.0);
        assert!((before.q - after.q).abs() < 1e-12, "{before:?} {after:?}");
        assert!((r.eval(0, 12.0).q + 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_future_start_keeps_the_motion_in_progress_until_then() {
        let mut r = started();
        r.accept(10.0, &traj(&["j1"], vec![point(2.0, &[1.1])]))
            .unwrap();
        let mut t = traj(&["j1"], vec![point(1.0, &[-1.0])]);
        t.start = Some(11.0);
        assert_eq!(r.accept(10.5, &t), Ok(11.0));
        let d = r.eval(0, 10.75);
        assert!((d.q - (0.1 + 0.75 * 0.5)).abs() < 1e-12, "{d:?}");
        assert!((r.eval(0, 11.0).q - 0.6).abs() < 1e-12);
        assert!((r.eval(0, 12.0).q + 1.0).abs() < 1e-12);
        // Past points are dropped: a start 5 s ago with points at 1 s and 6 s goes from the
        // current state to the 6 s point only.
        let mut t = traj(&["j2"], vec![point(1.0, &[1.9]), point(6.0, &[0.8])]);
        t.start = Some(5.0);
        r.accept(10.0, &t).unwrap();
        assert!((r.eval(1, 10.5).q - 0.3).abs() < 1e-12);
    }

    #[test]
    fn an_empty_trajectory_stops_where_the_joints_are() {
        let mut r = started();
        r.accept(10.0, &traj(&["j1", "j2"], vec![point(2.0, &[1.1, 1.8])]))
            .unwrap();
        r.accept(11.0, &traj(&[], vec![])).unwrap();
        let d = r.eval(0, 15.0);
        assert!((d.q - 0.6).abs() < 1e-12 && d.qd == 0.0, "{d:?}");
        assert!((r.eval(1, 15.0).q - 0.8).abs() < 1e-12);
    }

    #[test]
    fn bad_trajectories_are_refused_with_the_reason_and_change_nothing() {
        let mut r = started();
        r.accept(10.0, &traj(&["j1"], vec![point(2.0, &[1.1])]))
            .unwrap();
        let snapshot = r.clone();
        let mut vel = point(1.0, &[0.5]);
        vel.velocities = vec![4.0];
        let mut acc = point(1.0, &[0.5]);
        acc.accelerations = vec![1.0];
        let mut nan_v = point(1.0, &[0.5]);
        nan_v.velocities = vec![f64::NAN];
        let mut late = traj(&["j1"], vec![point(1.0, &[0.5])]);
        late.start = Some(f64::INFINITY);
        let cases = [
            (
                traj(&["j9"], vec![point(1.0, &[0.5])]),
                "joint 'j9' is not a joint of the arms (known: j1, j2)",
            ),
            (
                traj(&["finger_joint"], vec![point(1.0, &[0.5])]),
                "joint 'finger_joint' is locked",
            ),
            (
                traj(&["j1", "j1"], vec![point(1.0, &[0.5, 0.5])]),
                "joint 'j1' is named twice",
            ),
            (
                traj(&[], vec![point(1.0, &[])]),
                "joint_names is empty but there are 1 points",
            ),
            (
                traj(&["j1"], vec![point(1.0, &[0.5, 0.1])]),
                "points[0].positions: 2 values for 1 joints",
            ),
            (
                traj(&["j1"], vec![point(1.0, &[f64::NAN])]),
                "points[0].positions of joint 'j1' is not finite (NaN)",
            ),
            (
                traj(&["j1"], vec![nan_v]),
                "points[0].velocities of joint 'j1' is not finite",
            ),
            (
                traj(&["j1"], vec![point(1.0, &[0.5]), point(1.0, &[0.6])]),
                "points[1].time_from_start 1 s does not come after points[0]'s 1 s",
            ),
            (
                traj(&["j1"], vec![point(-1.0, &[0.5])]),
                "points[0].time_from_start -1 s is negative",
            ),
            (
                traj(&["j1"], vec![point(1.0, &[0.5]), point(2.0, &[2.5])]),
                "points[1].positions of joint 'j1': 2.5 rad is beyond its limits [-2, 2]",
            ),
            (
                traj(&["j1"], vec![vel]),
                "points[0].velocities of joint 'j1': |4| exceeds its limit 3",
            ),
            (
                traj(&["j1"], vec![acc]),
                "points[0].accelerations given without velocities",
            ),
            (late, "header.stamp inf s is not a time"),
        ];
        for (t, needle) in cases {
            let e = r.accept(10.5, &t).unwrap_err().to_string();
            assert!(e.contains(needle), "{needle}: {e}");
            for j in 0..2 {
                for k in 0..40 {
                    let tt = 10.0 + 0.1 * k as f64;
                    assert_eq!(r.eval(j, tt), snapshot.eval(j, tt), "{needle}");
                }
            }
        }
        let mut fresh = References::new(&model(), &BTreeMap::new(), "r").unwrap();
        assert_eq!(
            fresh.accept(0.0, &traj(&["j1"], vec![point(1.0, &[0.5])])),
            Err(TrajectoryError::NotStarted)
        );
    }

    #[test]
    fn a_restart_forgets_received_trajectories() {
        let mut r = started();
        r.accept(10.0, &traj(&["j1"], vec![point(1.0, &[1.1])]))
            .unwrap();
        r.reset();
        assert!(!r.is_started());
        r.start(0.0, &[0.3, 0.4]);
        assert_eq!(r.eval(0, 5.0).q, 0.3);
    }
}
