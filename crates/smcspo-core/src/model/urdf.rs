//! URDF → [`Model`]: each arm is the serial chain from the URDF's root link to a named tip link.
//!
//! Fixed joints are folded away: a fixed child's inertia is merged into the moving body that
//! carries it, and fixed placements are composed into the next joint's placement (or into the
//! tip frame). Links before the first moving joint are attached to the world and do not move.

use super::spatial::{Inertia, Pose};
use super::{Chain, Joint, JointKind, Limits, Model, ModelError};
use nalgebra::{Matrix3, SymmetricEigen, Unit, Vector3};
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
    let mut chains = Vec::with_capacity(arms.len());
    for (arm, tip) in arms {
        if !links.contains_key(tip) {
            return Err(err(
                format!("arm '{arm}'"),
                format!("tip link '{tip}' is not a link of robot '{}'", robot.name),
            ));
        }
        // Walk from the tip to the root, then reverse.
        let mut path = Vec::new();
        let mut link = *tip;
        while let Some(j) = parent_joint.get(link) {
            if path.len() > robot.joints.len() {
                return Err(err(
                    format!("link '{link}'"),
                    "lies on a kinematic loop".into(),
                ));
            }
            path.push(*j);
            link = j.parent.link.as_str();
        }
        path.reverse();
        let root = link.to_string();
        let tree = Tree {
            file,
            links: &links,
            children: &children,
            gravity,
        };
        chains.push(build_chain(&tree, arm, tip, &root, &path)?);
    }
    // Chains may share fixed links but never a moving joint: each arm is actuated on its own.
    for (i, a) in chains.iter().enumerate() {
        for b in &chains[i + 1..] {
            if let Some(j) = a
                .joints
                .iter()
                .find(|j| b.joints.iter().any(|k| k.name == j.name))
            {
                return Err(err(
                    format!("joint '{}'", j.name),
                    format!("belongs to both arms '{}' and '{}'", a.name, b.name),
                ));
            }
        }
    }
    Ok(Model {
        robot_name: robot.name,
        source: file.to_string(),
        chains,
        gravity,
    })
}

/// What every arm of one URDF is built from.
struct Tree<'a> {
    file: &'a str,
    links: &'a HashMap<&'a str, &'a urdf_rs::Link>,
    children: &'a HashMap<&'a str, Vec<&'a urdf_rs::Joint>>,
    gravity: Vector3<f64>,
}

fn build_chain(
    tree: &Tree,
    arm: &str,
    tip: &str,
    root: &str,
    path: &[&urdf_rs::Joint],
) -> Result<Chain, ModelError> {
    let Tree {
        file,
        links,
        children,
        gravity,
    } = *tree;
    let err = |element: String, reason: String| ModelError::Invalid {
        file: file.to_string(),
        element,
        reason,
    };
    let mut joints: Vec<Joint> = Vec::new();
    let mut bodies: Vec<Inertia> = Vec::new();
    // Placement of the current link frame in the last moving body's frame (or in the world).
    let mut pending = Pose::IDENTITY;
    for j in path {
        let where_ = format!("joint '{}'", j.name);
        let origin = checked_origin(&j.origin).map_err(|r| err(where_.clone(), r))?;
        let child = links[j.child.link.as_str()];
        let kind = match j.joint_type {
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => Some(JointKind::Revolute),
            urdf_rs::JointType::Prismatic => Some(JointKind::Prismatic),
            urdf_rs::JointType::Fixed => None,
            ref other => {
                return Err(err(
                    where_,
                    format!(
                        "type '{other:?}' is not supported in an arm chain (revolute, continuous, prismatic or fixed)"
                    )
                    .to_lowercase(),
                ))
            }
        };
        let link_inertia = link_inertia(file, child)?;
        match kind {
            None => {
                pending = pending.compose(&origin);
                if let Some(last) = bodies.last_mut() {
                    *last = last.add(&link_inertia.transformed(&pending));
                }
            }
            Some(kind) => {
                let a = Vector3::from(j.axis.xyz.0);
                let n = a.norm();
                if !n.is_finite() || n < 1e-9 {
                    return Err(err(
                        where_,
                        "<axis xyz> must be a non-zero finite vector".into(),
                    ));
                }
                let continuous = j.joint_type == urdf_rs::JointType::Continuous;
                let lim = &j.limit;
                let (lower, upper) = if continuous || lim.lower >= lim.upper {
                    (f64::NEG_INFINITY, f64::INFINITY)
                } else {
                    (lim.lower, lim.upper)
                };
                let positive_or_inf = |x: f64| if x > 0.0 { x } else { f64::INFINITY };
                joints.push(Joint::new(
                    j.name.clone(),
                    kind,
                    Unit::new_normalize(a),
                    pending.compose(&origin),
                    Limits {
                        lower,
                        upper,
                        effort: positive_or_inf(lim.effort),
                        velocity: positive_or_inf(lim.velocity),
                    },
                ));
                bodies.push(link_inertia);
                pending = Pose::IDENTITY;
            }
        }
        // Links fixed to this one off the path (brackets, sensors, what hangs past the tip)
        // move with the current body: merge them too.
        if let Some(body) = bodies.last_mut() {
            merge_fixed_branches(
                file,
                arm,
                &j.child.link,
                &pending,
                path,
                children,
                links,
                body,
            )?;
        }
    }
    if joints.is_empty() {
        return Err(err(
            format!("arm '{arm}'"),
            format!("the chain from '{root}' to tip '{tip}' has no moving joint"),
        ));
    }
    for (j, b) in joints.iter().zip(&bodies) {
        if b.mass <= 0.0 {
            return Err(err(
                format!("joint '{}'", j.name),
                "moves a body of zero mass (its link and fixed children have no <inertial>)".into(),
            ));
        }
    }
    Ok(Chain {
        name: arm.to_string(),
        root_link: root.to_string(),
        tip_link: tip.to_string(),
        joints,
        bodies,
        tip: pending,
        gravity,
    })
}

/// Merge into `body` every link attached to `link` (at `placement` in the body's frame) by
/// fixed joints off `path`, recursively. A moving joint there would make the arm a tree, not a
/// serial chain: an error.
#[allow(clippy::too_many_arguments)]
fn merge_fixed_branches(
    file: &str,
    arm: &str,
    link: &str,
    placement: &Pose,
    path: &[&urdf_rs::Joint],
    children: &HashMap<&str, Vec<&urdf_rs::Joint>>,
    links: &HashMap<&str, &urdf_rs::Link>,
    body: &mut Inertia,
) -> Result<(), ModelError> {
    for c in children.get(link).into_iter().flatten() {
        if path.iter().any(|p| p.name == c.name) {
            continue;
        }
        if c.joint_type != urdf_rs::JointType::Fixed {
            return Err(ModelError::Invalid {
                file: file.to_string(),
                element: format!("joint '{}'", c.name),
                reason: format!(
                    "moves link '{}', which hangs off arm '{arm}' but is not on its path: an arm must be a serial chain",
                    c.child.link
                ),
            });
        }
        let origin = checked_origin(&c.origin).map_err(|reason| ModelError::Invalid {
            file: file.to_string(),
            element: format!("joint '{}'", c.name),
            reason,
        })?;
        let at = placement.compose(&origin);
        let child = links[c.child.link.as_str()];
        *body = body.add(&link_inertia(file, child)?.transformed(&at));
        merge_fixed_branches(file, arm, &c.child.link, &at, path, children, links, body)?;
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

/// A link's inertia in its own frame; checks mass and positive-definiteness.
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
    if m < 0.0 {
        return Err(err(format!("<mass value=\"{m}\"> must be positive")));
    }
    if m > MAX_MASS_KG {
        return Err(err(format!(
            "<mass value=\"{m:e}\"> is beyond {MAX_MASS_KG:e} kg"
        )));
    }
    if m == 0.0 {
        if tensor.norm() != 0.0 {
            return Err(err("zero <mass> with a non-zero <inertia>".into()));
        }
        return Ok(Inertia::ZERO);
    }
    let eig = SymmetricEigen::new(tensor).eigenvalues;
    let min = eig.min();
    if min <= 0.0 {
        return Err(err(format!(
            "<inertia> is not positive-definite (smallest eigenvalue {min:e})"
        )));
    }
    let max = eig.max();
    if max > MAX_INERTIA_KG_M2 {
        return Err(err(format!(
            "<inertia> principal moment {max:e} kg m^2 is beyond {MAX_INERTIA_KG_M2:e}"
        )));
    }
    let origin = checked_origin(&i.origin).map_err(&err)?;
    let body = Inertia {
        mass: m,
        com: Vector3::zeros(),
        inertia_com: tensor,
    };
    Ok(body.transformed(&origin))
}
