//! URDF → [`Model`]: each arm is the serial chain from the URDF's root link to a named tip link.
//!
//! The whole tree is walked once from the root. Fixed joints are folded away: a fixed child's
//! inertia is merged into the body that carries it, and fixed placements are composed into the
//! next joint's placement (or into the tip frame). Links before an arm's first moving joint are
//! the part fixed to the world. A moving joint on no arm's path (a finger, a gripper below the
//! tip, a head) is *locked* ([`LockedJoint`]): held at a position, its subtree carried by the body
//! it hangs off, so that M, h, g and J are those of the arm with that joint locked (Pinocchio's
//! `buildReducedModel`); a `<mimic>` joint follows its leader.

use super::spatial::{Inertia, Pose};
use super::{
    Attach, Branch, Chain, Joint, JointKind, Limits, LinkInfo, LockedJoint, Mimic, Model,
    ModelError,
};
use nalgebra::{Cholesky, Matrix3, SymmetricEigen, Unit, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// Which chains are the arms: `(arm name, tip link name)`.
pub type ArmSpec<'a> = (&'a str, &'a str);

/// Read and build a model from a URDF file.
pub fn load_file(
    path: &Path,
    arms: &[ArmSpec],
    gravity: Vector3<f64>,
) -> Result<Model, ModelError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    build(&file, &text, arms, gravity)
}

/// Where a link's frame is carried while walking the tree.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Carrier {
    World,
    Body {
        arm: usize,
        body: usize,
    },
    /// The child frame of a locked joint: `arm` `None` for the world part.
    Branch {
        arm: Option<usize>,
        branch: usize,
    },
}

/// Build a model from URDF text; `file` names the source in errors.
pub fn build(
    file: &str,
    text: &str,
    arms: &[ArmSpec],
    gravity: Vector3<f64>,
) -> Result<Model, ModelError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Xml {
        file: file.to_string(),
        reason: e.to_string(),
    })?;
    let err = |element: String, reason: String| ModelError::Invalid {
        file: file.to_string(),
        element,
        reason,
    };
    if !gravity.iter().all(|g| g.is_finite()) {
        return Err(err("gravity".into(), "must be finite".into()));
    }
    if arms.is_empty() {
        return Err(err("arms".into(), "no arm (tip link) was given".into()));
    }
    let links: HashMap<&str, &urdf_rs::Link> =
        robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
    // The joint whose child is a given link: the tree's parent pointers.
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for j in &robot.joints {
        for end in [&j.parent.link, &j.child.link] {
            if !links.contains_key(end.as_str()) {
                return Err(err(
                    format!("joint '{}'", j.name),
                    format!("refers to link '{end}', which is not defined"),
                ));
            }
        }
        if parent_joint.insert(j.child.link.as_str(), j).is_some() {
            return Err(err(
                format!("link '{}'", j.child.link),
                "is the child of more than one joint (not a tree)".into(),
            ));
        }
    }
    let mut children: HashMap<&str, Vec<&urdf_rs::Joint>> = HashMap::new();
    for j in &robot.joints {
        children.entry(j.parent.link.as_str()).or_default().push(j);
    }
    // Each arm's path from its root, and which arm each path joint belongs to.
    let mut on_path: HashMap<&str, usize> = HashMap::new();
    let mut roots: Vec<String> = Vec::new();
    for (k, (arm, tip)) in arms.iter().enumerate() {
        if let Some((other, _)) = arms[..k].iter().find(|(a, _)| a == arm) {
            return Err(err(
                format!("arm '{arm}'"),
                format!("is given twice (also as '{other}')"),
            ));
        }
        if !links.contains_key(tip) {
            return Err(err(
                format!("arm '{arm}'"),
                format!("tip link '{tip}' is not a link of robot '{}'", robot.name),
            ));
        }
        let mut link = *tip;
        let mut steps = 0;
        while let Some(j) = parent_joint.get(link) {
            steps += 1;
            if steps > robot.joints.len() {
                return Err(err(
                    format!("link '{link}'"),
                    "lies on a kinematic loop".into(),
                ));
            }
            let moving = j.joint_type != urdf_rs::JointType::Fixed;
            if let Some(&other) = on_path.get(j.name.as_str()) {
                if moving && other != k {
                    return Err(err(
                        format!("joint '{}'", j.name),
                        format!("belongs to both arms '{}' and '{arm}'", arms[other].0),
                    ));
                }
            } else {
                on_path.insert(j.name.as_str(), k);
            }
            link = j.parent.link.as_str();
        }
        if !roots.iter().any(|r| r == link) {
            roots.push(link.to_string());
        }
    }
    let mut walk = Walk {
        file,
        links: &links,
        children: &children,
        on_path: &on_path,
        chains: arms
            .iter()
            .map(|(arm, tip)| Chain {
                name: arm.to_string(),
                root_link: String::new(),
                tip_link: tip.to_string(),
                joints: Vec::new(),
                bodies: Vec::new(),
                rigid: Vec::new(),
                branches: Vec::new(),
                tip: Pose::IDENTITY,
                gravity,
            })
            .collect(),
        world_branches: Vec::new(),
        locked: Vec::new(),
        link_info: Vec::new(),
    };
    for root in &roots {
        let root_link = links[root.as_str()];
        link_inertia(file, root_link)?;
        walk.link_info.push(LinkInfo {
            name: root.clone(),
            attach: Attach::World,
            branch: None,
            offset: Pose::IDENTITY,
        });
        walk.visit(root, Carrier::World, Pose::IDENTITY, 0)?;
    }
    let Walk {
        mut chains,
        world_branches,
        mut locked,
        link_info,
        ..
    } = walk;
    for (k, (arm, tip)) in arms.iter().enumerate() {
        let chain = &mut chains[k];
        // Walk the path back to the root for the chain's root link name.
        let mut link = *tip;
        while let Some(j) = parent_joint.get(link) {
            link = j.parent.link.as_str();
        }
        chain.root_link = link.to_string();
        if chain.joints.is_empty() {
            return Err(err(
                format!("arm '{arm}'"),
                format!(
                    "the chain from '{}' to tip '{tip}' has no moving joint",
                    chain.root_link
                ),
            ));
        }
        let info = link_info
            .iter()
            .find(|l| l.name == *tip)
            .expect("every link of the tree is visited");
        chain.tip = info.offset;
    }
    resolve_mimics(file, &robot, &on_path, arms, &mut locked)?;
    let mut model = Model {
        robot_name: robot.name,
        source: file.to_string(),
        chains,
        gravity,
        locked,
        world_branches,
        links: link_info,
        payloads: Vec::new(),
    };
    model.update_locked();
    for chain in &model.chains {
        check_mass_matrix(file, chain)?;
    }
    Ok(model)
}

/// Mimic joints: a locked joint with `<mimic joint="L" multiplier="m" offset="o">` is held at
/// `m q_L + o`. Its leader must be locked too: a mimic on an arm's path would couple two actuated
/// joints, which a per-joint controller cannot do.
fn resolve_mimics(
    file: &str,
    robot: &urdf_rs::Robot,
    on_path: &HashMap<&str, usize>,
    arms: &[ArmSpec],
    locked: &mut [LockedJoint],
) -> Result<(), ModelError> {
    let err = |element: String, reason: String| ModelError::Invalid {
        file: file.to_string(),
        element,
        reason,
    };
    for j in &robot.joints {
        let Some(m) = &j.mimic else { continue };
        if j.joint_type == urdf_rs::JointType::Fixed {
            continue;
        }
        let where_ = format!("joint '{}' <mimic>", j.name);
        if let Some(&k) = on_path.get(j.name.as_str()) {
            return Err(err(
                where_,
                format!(
                    "is on arm '{}''s path: a joint that follows another cannot be controlled on its own (give a tip before it)",
                    arms[k].0
                ),
            ));
        }
        let Some(me) = locked.iter().position(|l| l.name == j.name) else {
            continue;
        };
        let leader = match locked.iter().position(|l| l.name == m.joint) {
            Some(i) => i,
            None if on_path.contains_key(m.joint.as_str()) => {
                return Err(err(
                    where_,
                    format!(
                    "follows '{}', a joint of arm '{}': a locked joint cannot follow a moving one",
                    m.joint,
                    arms[on_path[m.joint.as_str()]].0
                ),
                ))
            }
            None => {
                return Err(err(
                    where_,
                    format!(
                        "follows '{}', which is not a moving joint of the robot",
                        m.joint
                    ),
                ))
            }
        };
        let (multiplier, offset) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
        if !(multiplier.is_finite() && offset.is_finite()) {
            return Err(err(where_, "multiplier and offset must be finite".into()));
        }
        locked[me].mimic = Some(Mimic {
            leader,
            multiplier,
            offset,
        });
    }
    // Leaders of leaders: resolve to the first joint that follows no one, refusing loops.
    for i in 0..locked.len() {
        let mut seen = 0;
        let mut at = i;
        while let Some(m) = locked[at].mimic {
            seen += 1;
            if seen > locked.len() {
                return Err(err(
                    format!("joint '{}' <mimic>", locked[i].name),
                    "its leaders form a loop".into(),
                ));
            }
            at = m.leader;
        }
    }
    Ok(())
}

/// The state of one walk over the tree.
struct Walk<'a> {
    file: &'a str,
    links: &'a HashMap<&'a str, &'a urdf_rs::Link>,
    children: &'a HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
    on_path: &'a HashMap<&'a str, usize>,
    chains: Vec<Chain>,
    world_branches: Vec<Branch>,
    locked: Vec<LockedJoint>,
    link_info: Vec<LinkInfo>,
}

impl Walk<'_> {
    fn err(&self, element: String, reason: String) -> ModelError {
        ModelError::Invalid {
            file: self.file.to_string(),
            element,
            reason,
        }
    }

    /// Add `inertia` (in the frame at `at` of `carrier`) to what carries it.
    fn merge(&mut self, carrier: Carrier, at: &Pose, inertia: &Inertia) {
        match carrier {
            Carrier::World => {}
            Carrier::Body { arm, body } => {
                let r = &mut self.chains[arm].rigid[body];
                *r = r.add(&inertia.transformed(at));
            }
            Carrier::Branch { arm, branch } => {
                let b = match arm {
                    Some(a) => &mut self.chains[a].branches[branch],
                    None => &mut self.world_branches[branch],
                };
                b.inertia = b.inertia.add(&inertia.transformed(at));
            }
        }
    }

    /// Visit the joints below `link`, whose frame is at `placement` in `carrier`'s frame.
    fn visit(
        &mut self,
        link: &str,
        carrier: Carrier,
        placement: Pose,
        depth: usize,
    ) -> Result<(), ModelError> {
        if depth > self.links.len() {
            return Err(self.err(format!("link '{link}'"), "lies on a kinematic loop".into()));
        }
        let Some(joints) = self.children.get(link) else {
            return Ok(());
        };
        for &j in joints {
            let where_ = format!("joint '{}'", j.name);
            let origin = checked_origin(&j.origin).map_err(|r| self.err(where_.clone(), r))?;
            let at = placement.compose(&origin);
            let child = self.links[j.child.link.as_str()];
            let inertia = link_inertia(self.file, child)?;
            let path_arm = self.on_path.get(j.name.as_str()).copied();
            let kind = match j.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    Some(JointKind::Revolute)
                }
                urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
                urdf_rs::JointType::Fixed => None,
                ref other => {
                    let place = if path_arm.is_some() {
                        "in an arm chain"
                    } else {
                        "below a link (not even locked)"
                    };
                    return Err(self.err(
                        where_,
                        format!(
                            "type '{other:?}' is not supported {place} (revolute, continuous, prismatic or fixed)"
                        )
                        .to_lowercase(),
                    ));
                }
            };
            let (next, next_placement) = match kind {
                None => {
                    self.merge(carrier, &at, &inertia);
                    (carrier, at)
                }
                Some(kind) => {
                    let joint = self.joint(j, kind, at)?;
                    match path_arm {
                        Some(arm) => {
                            let c = &mut self.chains[arm];
                            c.joints.push(joint);
                            c.rigid.push(inertia);
                            c.bodies.push(inertia);
                            let body = c.joints.len() - 1;
                            (Carrier::Body { arm, body }, Pose::IDENTITY)
                        }
                        None => {
                            let (arm, body, parent) = match carrier {
                                Carrier::World => (None, 0, None),
                                Carrier::Body { arm, body } => (Some(arm), body, None),
                                Carrier::Branch { arm, branch } => {
                                    let body = match arm {
                                        Some(a) => self.chains[a].branches[branch].body,
                                        None => 0,
                                    };
                                    (arm, body, Some(branch))
                                }
                            };
                            let limits = joint.limits;
                            let position = 0.0f64.clamp(limits.lower, limits.upper);
                            self.locked.push(LockedJoint {
                                name: j.name.clone(),
                                limits,
                                position,
                                mimic: None,
                                arm,
                            });
                            let branch = Branch {
                                body,
                                parent,
                                locked: self.locked.len() - 1,
                                joint,
                                inertia,
                                pose: Pose::IDENTITY,
                            };
                            let list = match arm {
                                Some(a) => &mut self.chains[a].branches,
                                None => &mut self.world_branches,
                            };
                            list.push(branch);
                            let branch = list.len() - 1;
                            (Carrier::Branch { arm, branch }, Pose::IDENTITY)
                        }
                    }
                }
            };
            let (attach, branch) = match next {
                Carrier::World => (Attach::World, None),
                Carrier::Body { arm, body } => (Attach::Body { arm, body }, None),
                Carrier::Branch { arm: None, branch } => (Attach::World, Some(branch)),
                Carrier::Branch {
                    arm: Some(arm),
                    branch,
                } => {
                    let body = self.chains[arm].branches[branch].body;
                    (Attach::Body { arm, body }, Some(branch))
                }
            };
            self.link_info.push(LinkInfo {
                name: j.child.link.clone(),
                attach,
                branch,
                offset: next_placement,
            });
            self.visit(&j.child.link, next, next_placement, depth + 1)?;
        }
        Ok(())
    }

    /// A moving joint placed at `placement` (its frame at q = 0 in the carrier's frame).
    fn joint(
        &self,
        j: &urdf_rs::Joint,
        kind: JointKind,
        placement: Pose,
    ) -> Result<Joint, ModelError> {
        let where_ = format!("joint '{}'", j.name);
        let a = Vector3::from(j.axis.xyz.0);
        let n = a.norm();
        if !n.is_finite() || n < 1e-9 {
            return Err(self.err(where_, "<axis xyz> must be a non-zero finite vector".into()));
        }
        let continuous = j.joint_type == urdf_rs::JointType::Continuous;
        let lim = &j.limit;
        if !(lim.lower.is_finite() && lim.upper.is_finite()) {
            return Err(self.err(where_, "<limit> lower and upper must be finite".into()));
        }
        let (lower, upper) = if continuous || lim.lower >= lim.upper {
            (f64::NEG_INFINITY, f64::INFINITY)
        } else {
            (lim.lower, lim.upper)
        };
        let positive_or_inf = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
        Ok(Joint::new(
            j.name.clone(),
            kind,
            Unit::new_normalize(a),
            placement,
            Limits {
                lower,
                upper,
                effort: positive_or_inf(lim.effort),
                velocity: positive_or_inf(lim.velocity),
            },
        ))
    }
}

/// Every arm's mass matrix must be positive-definite (at q = 0 clamped into the limits): a
/// joint that moves nothing (no mass, or no inertia about its axis, beyond it) leaves the
/// dynamics singular. Names the first such joint.
fn check_mass_matrix(file: &str, chain: &Chain) -> Result<(), ModelError> {
    let q: Vec<f64> = chain
        .joints
        .iter()
        .map(|j| 0.0f64.clamp(j.limits.lower, j.limits.upper))
        .collect();
    let mut data = super::ChainData::new(chain);
    let m = super::crba(chain, &mut data, &q).clone();
    let scale = m.diagonal().iter().fold(0.0f64, |a, x| a.max(x.abs()));
    // The leading minors in order: the first that is not positive names the joint.
    for k in 1..=chain.nv() {
        let minor = m.view((0, 0), (k, k)).clone_owned();
        let ok = scale > 0.0
            && Cholesky::new(minor).is_some_and(|c| {
                let l = c.l();
                let d = l[(k - 1, k - 1)];
                d * d > 1e-12 * scale
            });
        if !ok {
            let j = &chain.joints[k - 1];
            return Err(ModelError::Invalid {
                file: file.to_string(),
                element: format!("joint '{}'", j.name),
                reason: "moves a body of zero mass or no inertia about its axis (its link and what it carries have no <inertial>): the mass matrix is singular".into(),
            });
        }
    }
    Ok(())
}

/// Largest offset accepted in an `<origin xyz>` (m). Far beyond any arm, and small enough that
/// the dynamics of a chain of such offsets stay finite in f64 (1e70 m overflowed ABA).
pub const MAX_OFFSET_M: f64 = 1e3;
/// Largest link mass accepted (kg).
pub const MAX_MASS_KG: f64 = 1e6;
/// Largest principal moment of inertia accepted (kg·m²): `MAX_MASS_KG` at 30 m.
pub const MAX_INERTIA_KG_M2: f64 = 1e9;
/// Relative tolerance of the physical checks on principal moments: URDFs print inertias to a
/// few digits, so a thin rod's `I₁ + I₂ = I₃` may be off in the last one.
pub const INERTIA_RTOL: f64 = 1e-6;

/// The pose of an `<origin>`: finite, each offset within ±`MAX_OFFSET_M`.
fn checked_origin(o: &urdf_rs::Pose) -> Result<Pose, String> {
    if !o.xyz.0.iter().chain(&o.rpy.0).all(|x| x.is_finite()) {
        return Err("<origin> is not finite".into());
    }
    if let Some(x) = o.xyz.0.iter().find(|x| x.abs() > MAX_OFFSET_M) {
        return Err(format!(
            "<origin xyz> offset {x:e} m is beyond ±{MAX_OFFSET_M:e} m"
        ));
    }
    Ok(Pose::from_xyz_rpy(o.xyz.0, o.rpy.0))
}

/// A rigid body's mass and rotational inertia about its centre of mass must be physical: mass
/// positive and below [`MAX_MASS_KG`], the tensor positive semi-definite (within
/// [`INERTIA_RTOL`]; a point mass has zero moments), its principal moments satisfying the
/// triangle inequality `I₁ + I₂ ≥ I₃` and below [`MAX_INERTIA_KG_M2`]. `mass_name` and
/// `inertia_name` name the quantities in the message (`<mass>`, `<inertia>`; `mass`...).
pub fn check_inertia(
    m: f64,
    tensor: &Matrix3<f64>,
    mass_name: &str,
    inertia_name: &str,
) -> Result<(), String> {
    if !m.is_finite() || !tensor.iter().all(|x| x.is_finite()) {
        return Err(format!("{mass_name} and {inertia_name} must be finite"));
    }
    if m <= 0.0 {
        return Err(format!("{mass_name} {m} must be positive"));
    }
    if m > MAX_MASS_KG {
        return Err(format!("{mass_name} {m:e} is beyond {MAX_MASS_KG:e} kg"));
    }
    if (tensor - tensor.transpose()).norm() > INERTIA_RTOL * tensor.norm() {
        return Err(format!("{inertia_name} is not symmetric"));
    }
    let mut eig = SymmetricEigen::new(*tensor).eigenvalues;
    eig.as_mut_slice().sort_by(f64::total_cmp);
    let (min, max) = (eig[0], eig[2]);
    let tol = INERTIA_RTOL * max.abs();
    if min < -tol {
        return Err(format!(
            "{inertia_name} is not positive semi-definite (principal moment {min:e} kg m^2)"
        ));
    }
    if eig[0] + eig[1] < max - tol {
        return Err(format!(
            "{inertia_name} principal moments {:e}, {:e}, {:e} kg m^2 violate the triangle \
             inequality (the two smaller must add up to at least the largest)",
            eig[0], eig[1], eig[2]
        ));
    }
    if max > MAX_INERTIA_KG_M2 {
        return Err(format!(
            "{inertia_name} principal moment {max:e} kg m^2 is beyond {MAX_INERTIA_KG_M2:e}"
        ));
    }
    Ok(())
}

/// A link's inertia in its own frame. A link with zero mass and zero inertia is a frame (no
/// body); otherwise the mass must be positive and the rotational inertia about the centre of
/// mass physical: positive semi-definite (a point mass has zero moments) and its principal
/// moments must satisfy the triangle inequality `I₁ + I₂ ≥ I₃`.
fn link_inertia(file: &str, link: &urdf_rs::Link) -> Result<Inertia, ModelError> {
    let err = |reason: String| ModelError::Invalid {
        file: file.to_string(),
        element: format!("link '{}' <inertial>", link.name),
        reason,
    };
    let i = &link.inertial;
    let m = i.mass.value;
    let t = &i.inertia;
    let tensor = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    if !m.is_finite()
        || !tensor
            .iter()
            .chain(&i.origin.xyz.0)
            .chain(&i.origin.rpy.0)
            .all(|x| x.is_finite())
    {
        return Err(err("mass, inertia and origin must be finite".into()));
    }
    if m == 0.0 {
        if tensor.norm() != 0.0 {
            return Err(err("zero <mass> with a non-zero <inertia>".into()));
        }
        return Ok(Inertia::ZERO);
    }
    check_inertia(m, &tensor, "<mass>", "<inertia>").map_err(err)?;
    let origin = checked_origin(&i.origin).map_err(&err)?;
    let body = Inertia {
        mass: m,
        com: Vector3::zeros(),
        inertia_com: tensor,
    };
    Ok(body.transformed(&origin))
}
