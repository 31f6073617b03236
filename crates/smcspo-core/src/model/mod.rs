//! The robot model: URDF → immutable [`Model`] of serial chains (the arms), a reusable
//! [`ChainData`] workspace per chain, and rigid-body algorithms as free functions over both
//! (Pinocchio's split). Nothing here knows about control, simulation or ROS, and nothing in the
//! algorithms allocates.
//!
//! Conventions: joint vectors are ordered from the chain's root to its tip; spatial vectors are
//! `[angular; linear]`; the world frame is the URDF's root link; SI units.

mod algorithms;
pub mod pair;
mod payload;
pub mod spatial;
pub mod urdf;
mod wrench;

pub use algorithms::*;
pub use payload::Payload;
pub use urdf::{build, load_file, ArmSpec, INERTIA_RTOL};
pub use wrench::{LinkFrame, WorldFrame, Wrench};

use nalgebra::{DMatrix, DVector, Matrix3, Matrix6, Unit, Vector3, Vector6};
use spatial::{Inertia, OriginInertia, Pose};

/// Standard gravity, pointing along −z of the world frame (REP 103: z up).
pub const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -9.81);

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Revolute,
    Prismatic,
}

/// Joint limits from the URDF `<limit>`; a missing or non-positive bound is infinite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub lower: f64,
    pub upper: f64,
    pub effort: f64,
    pub velocity: f64,
}

/// A moving joint of a chain.
#[derive(Clone, Debug)]
pub struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Pose of the joint frame at q = 0 in the previous moving body's frame (the world for
    /// the first joint), with every fixed joint in between composed in.
    pub placement: Pose,
    pub limits: Limits,
    /// Rodrigues terms of a revolute joint folded into its placement `P` (axis `a`):
    /// `P R(q) = P a aᵀ + cos q · (P − P a aᵀ) + sin q · P[a]×`, stored as
    /// `[P − P a aᵀ, P[a]×, P a aᵀ]`, so that forward kinematics costs one combination instead
    /// of building R and multiplying (see [`Joint::body_pose`]).
    rodrigues: [Matrix3<f64>; 3],
}

impl Joint {
    pub fn new(
        name: String,
        kind: JointKind,
        axis: Unit<Vector3<f64>>,
        placement: Pose,
        limits: Limits,
    ) -> Joint {
        let a = axis.into_inner();
        let p = placement.rot;
        Joint {
            name,
            kind,
            axis,
            placement,
            limits,
            rodrigues: {
                let paa = p * a * a.transpose();
                [p - paa, p * spatial::skew(&a), paa]
            },
        }
    }

    /// Motion subspace `S` in the body frame.
    #[inline]
    pub fn subspace(&self) -> Vector6<f64> {
        let a = self.axis.into_inner();
        match self.kind {
            JointKind::Revolute => spatial::stack(&a, &Vector3::zeros()),
            JointKind::Prismatic => spatial::stack(&Vector3::zeros(), &a),
        }
    }

    /// Pose of the body in its parent's frame at position `q`.
    #[inline]
    pub fn body_pose(&self, q: f64) -> Pose {
        match self.kind {
            JointKind::Revolute => {
                let (s, c) = q.sin_cos();
                let [p_perp, pk, paa] = &self.rodrigues;
                let (p_perp, pk, paa) = (p_perp.as_slice(), pk.as_slice(), paa.as_slice());
                let mut rot = [0.0; 9];
                for (k, r) in rot.iter_mut().enumerate() {
                    *r = paa[k] + c * p_perp[k] + s * pk[k];
                }
                Pose {
                    rot: Matrix3::from_column_slice(&rot),
                    trans: self.placement.trans,
                }
            }
            JointKind::Prismatic => self
                .placement
                .compose(&Pose::translation(self.axis.into_inner() * q)),
        }
    }
}

/// One arm: the serial chain from the URDF root to a tip link.
#[derive(Clone, Debug)]
pub struct Chain {
    pub name: String,
    pub root_link: String,
    pub tip_link: String,
    pub joints: Vec<Joint>,
    /// Inertia of each moving body (with its fixed children and its locked branches at their
    /// current positions merged) in the body frame.
    pub bodies: Vec<Inertia>,
    /// The same without the locked branches.
    pub(crate) rigid: Vec<Inertia>,
    /// Locked joints carried by this arm's bodies, parents before children.
    pub(crate) branches: Vec<Branch>,
    /// Pose of the tip link (the end-effector frame) in the last moving body's frame.
    pub tip: Pose,
    /// Gravity in the world frame (the model's, copied so that algorithms need only the chain).
    pub gravity: Vector3<f64>,
}

impl Chain {
    pub fn nv(&self) -> usize {
        self.joints.len()
    }

    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    /// Place the locked branches at `locked`'s positions and merge them into `bodies`.
    fn update_branches(&mut self, locked: &[LockedJoint]) {
        place_branches(&mut self.branches, locked);
        self.bodies.copy_from_slice(&self.rigid);
        for b in &self.branches {
            self.bodies[b.body] = self.bodies[b.body].add(&b.inertia.transformed(&b.pose));
        }
    }
}

/// Each branch's child frame in its carrier's frame at the locked positions (parents first).
fn place_branches(branches: &mut [Branch], locked: &[LockedJoint]) {
    for i in 0..branches.len() {
        let b = &branches[i];
        let parent = b.parent.map_or(Pose::IDENTITY, |p| branches[p].pose);
        branches[i].pose = parent.compose(&b.joint.body_pose(locked[b.locked].position));
    }
}

/// A moving joint on no arm's path (a finger, a gripper below the tip, a head), held at
/// `position`: what it carries moves with the body it hangs off.
#[derive(Clone, Debug)]
pub struct LockedJoint {
    pub name: String,
    pub limits: Limits,
    /// rad or m. 0 clamped into the limits until set ([`Model::set_locked`]).
    pub position: f64,
    /// A `<mimic>` joint follows its leader: `q = multiplier · q_leader + offset`.
    pub mimic: Option<Mimic>,
    /// The arm whose body carries it; `None`: it hangs off the part fixed to the world and
    /// changes no arm's dynamics.
    pub arm: Option<usize>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mimic {
    /// Index of the leader in [`Model::locked`].
    pub leader: usize,
    pub multiplier: f64,
    pub offset: f64,
}

/// The subtree below a locked joint, as a rigid body in the frame of the body carrying it.
#[derive(Clone, Debug)]
pub(crate) struct Branch {
    /// Index of the carrying body in its chain (0 for the world part).
    pub(crate) body: usize,
    /// The branch this one hangs off (`None`: the body itself).
    pub(crate) parent: Option<usize>,
    /// Index in [`Model::locked`].
    pub(crate) locked: usize,
    /// The locked joint, placed in the parent's frame.
    pub(crate) joint: Joint,
    /// The child link and its fixed descendants, in the child frame.
    pub(crate) inertia: Inertia,
    /// Current pose of the child frame in the carrying body's frame (the world's for the world
    /// part).
    pub(crate) pose: Pose,
}

/// What carries a link's frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attach {
    /// The part fixed to the world (the root and what hangs off it before any arm's joint).
    World,
    /// Moving body `body` of arm `arm`.
    Body { arm: usize, body: usize },
}

/// Where a link of the URDF is.
#[derive(Clone, Debug)]
pub struct LinkInfo {
    pub name: String,
    pub attach: Attach,
    /// Below a locked joint: that branch (of the arm, or of the world part).
    pub(crate) branch: Option<usize>,
    /// Pose of the link frame in the carrier's frame (the branch's child frame if `branch`).
    pub(crate) offset: Pose,
}

/// The whole robot: the arms and gravity. Immutable once built.
#[derive(Clone, Debug)]
pub struct Model {
    pub robot_name: String,
    /// Where the model came from (a file path), for messages.
    pub source: String,
    pub chains: Vec<Chain>,
    /// Gravity in the world frame.
    pub gravity: Vector3<f64>,
    /// Every moving joint on no arm's path, in tree order (depth first from the root).
    pub locked: Vec<LockedJoint>,
    /// Locked branches of the part fixed to the world.
    pub(crate) world_branches: Vec<Branch>,
    /// Every link of the URDF.
    pub(crate) links: Vec<LinkInfo>,
    /// Payloads merged into the bodies ([`Model::set_payloads`]).
    pub(crate) payloads: Vec<payload::PlacedPayload>,
}

impl Model {
    /// Total number of moving joints over all arms.
    pub fn nv(&self) -> usize {
        self.chains.iter().map(Chain::nv).sum()
    }

    /// Joint names of all arms, arm after arm.
    pub fn joint_names(&self) -> Vec<String> {
        self.chains
            .iter()
            .flat_map(|c| c.joint_names().map(str::to_string))
            .collect()
    }

    /// Index of the chain named `name`.
    pub fn chain_index(&self, name: &str) -> Option<usize> {
        self.chains.iter().position(|c| c.name == name)
    }

    /// Index of the locked joint named `name`.
    pub fn locked_index(&self, name: &str) -> Option<usize> {
        self.locked.iter().position(|l| l.name == name)
    }

    /// Hold locked joint `name` at `q` (clamped into its limits; its mimic followers follow) and
    /// merge the branches again. Returns the position used. A follower cannot be set: its
    /// leader is.
    pub fn set_locked(&mut self, name: &str, q: f64) -> Result<f64, LockError> {
        let i = self
            .locked_index(name)
            .ok_or_else(|| LockError::Unknown(name.to_string()))?;
        self.set_locked_at(i, q)
    }

    /// [`Model::set_locked`] by index in [`Model::locked`].
    pub fn set_locked_at(&mut self, i: usize, q: f64) -> Result<f64, LockError> {
        let l = &self.locked[i];
        if let Some(m) = l.mimic {
            return Err(LockError::Follower {
                joint: l.name.clone(),
                leader: self.locked[m.leader].name.clone(),
            });
        }
        if !q.is_finite() {
            return Err(LockError::NonFinite {
                joint: l.name.clone(),
                value: q,
            });
        }
        let q = q.clamp(l.limits.lower, l.limits.upper);
        self.locked[i].position = q;
        self.update_locked();
        Ok(q)
    }

    /// Followers to their leaders' positions, then every branch re-merged.
    pub(crate) fn update_locked(&mut self) {
        for i in 0..self.locked.len() {
            // Resolve to the root leader (loops are refused at load).
            let (mut k, mut scale, mut add) = (i, 1.0, 0.0);
            while let Some(m) = self.locked[k].mimic {
                add += scale * m.offset;
                scale *= m.multiplier;
                k = m.leader;
            }
            if k != i {
                self.locked[i].position = scale * self.locked[k].position + add;
            }
        }
        for c in &mut self.chains {
            c.update_branches(&self.locked);
        }
        place_branches(&mut self.world_branches, &self.locked);
        self.merge_payloads();
    }

    /// The link named `name`: what carries it and its pose in the carrier's frame (the body's,
    /// or the world's), with the locked joints at their current positions.
    pub fn link_placement(&self, name: &str) -> Option<(Attach, Pose)> {
        let l = self.links.iter().find(|l| l.name == name)?;
        let base = match (l.branch, l.attach) {
            (None, _) => Pose::IDENTITY,
            (Some(b), Attach::World) => self.world_branches[b].pose,
            (Some(b), Attach::Body { arm, .. }) => self.chains[arm].branches[b].pose,
        };
        Some((l.attach, base.compose(&l.offset)))
    }

    /// Names of every link of the URDF, in tree order from the root.
    pub fn link_names(&self) -> impl Iterator<Item = &str> {
        self.links.iter().map(|l| l.name.as_str())
    }

    /// A fresh workspace per chain.
    pub fn new_data(&self) -> Vec<ChainData> {
        self.chains.iter().map(ChainData::new).collect()
    }
}

/// Errors in building a model; each names the file, the element and what is wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    #[error("{file}: cannot read: {reason}")]
    Io { file: String, reason: String },
    #[error("{file}: not a valid URDF: {reason}")]
    Xml { file: String, reason: String },
    #[error("{file}: {element}: {reason}")]
    Invalid {
        file: String,
        element: String,
        reason: String,
    },
}

/// Errors in setting a locked joint's position.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LockError {
    #[error("'{0}' is not a locked joint of the model (a moving joint on no arm's path)")]
    Unknown(String),
    #[error("'{joint}' follows '{leader}' (<mimic>): set '{leader}' instead")]
    Follower { joint: String, leader: String },
    #[error("position {value} for locked joint '{joint}' is not finite")]
    NonFinite { joint: String, value: f64 },
}

/// Reusable workspace of one chain: every buffer the algorithms need, allocated once.
#[derive(Clone, Debug)]
pub struct ChainData {
    /// Pose of body i in its parent (the world for body 0).
    pub li_m_i: Vec<Pose>,
    /// Pose of body i in the world.
    pub o_m_i: Vec<Pose>,
    /// Pose of the end-effector frame in the world, after [`forward_kinematics`].
    pub o_m_tip: Pose,
    pub(crate) v: Vec<Vector6<f64>>,
    pub(crate) a: Vec<Vector6<f64>>,
    pub(crate) f: Vec<Vector6<f64>>,
    pub(crate) s: Vec<Vector6<f64>>,
    pub(crate) c: Vec<Vector6<f64>>,
    pub(crate) ia: Vec<Matrix6<f64>>,
    /// Motion subspaces in the world frame (ABA).
    pub(crate) s_world: Vec<Vector6<f64>>,
    pub(crate) pa: Vec<Vector6<f64>>,
    pub(crate) u_vec: Vec<Vector6<f64>>,
    pub(crate) d: Vec<f64>,
    pub(crate) u: Vec<f64>,
    pub(crate) yc: Vec<Inertia>,
    /// Body inertias at the world origin ([`mass_bias_jacobian_after_fk`]).
    pub(crate) iw: Vec<OriginInertia>,
    /// Joint torques from [`rnea`], [`bias`], [`gravity`].
    pub tau: DVector<f64>,
    /// Joint accelerations from [`aba`].
    pub ddq: DVector<f64>,
    /// Joint-space mass matrix from [`crba`] (both triangles filled).
    pub mass: DMatrix<f64>,
    /// 6×n Jacobian of the end-effector frame's origin in the world frame, linear rows first,
    /// from [`jacobian`].
    pub jac: DMatrix<f64>,
}

impl ChainData {
    pub fn new(chain: &Chain) -> Self {
        let n = chain.nv();
        ChainData {
            li_m_i: vec![Pose::IDENTITY; n],
            o_m_i: vec![Pose::IDENTITY; n],
            o_m_tip: Pose::IDENTITY,
            v: vec![Vector6::zeros(); n],
            a: vec![Vector6::zeros(); n],
            f: vec![Vector6::zeros(); n],
            s: chain.joints.iter().map(Joint::subspace).collect(),
            c: vec![Vector6::zeros(); n],
            ia: vec![Matrix6::zeros(); n],
            s_world: vec![Vector6::zeros(); n],
            pa: vec![Vector6::zeros(); n],
            u_vec: vec![Vector6::zeros(); n],
            d: vec![0.0; n],
            u: vec![0.0; n],
            yc: vec![Inertia::ZERO; n],
            iw: vec![OriginInertia::ZERO; n],
            tau: DVector::zeros(n),
            ddq: DVector::zeros(n),
            mass: DMatrix::zeros(n, n),
            jac: DMatrix::zeros(6, n),
        }
    }
}
