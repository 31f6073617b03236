//! Payloads: a rigid body (a tool, a grasped object, an unmodelled mass) fixed to a named link,
//! merged into the moving body that carries the link, so that M, h, g and J of the arm include
//! it (as Franka's `setLoad` does for its load). Used by the controller's compensation
//! (`control.payload`) and written by identification.

use super::spatial::Inertia;
use super::urdf::check_inertia;
use super::{Attach, Model};
use crate::params::ParamError;
use nalgebra::{Matrix3, Vector3};
use serde::Deserialize;

/// A payload as given in a parameter file: mass, centre of mass and rotational inertia about
/// the centre of mass, in the frame of `link`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Payload {
    /// A link of the model carried by an arm's joint.
    pub link: String,
    /// kg, > 0.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    #[serde(default)]
    pub com: [f64; 3],
    /// `[ixx, ixy, ixz, iyy, iyz, izz]` about the centre of mass, in the link's axes, kg·m²
    /// (the URDF's `<inertia>` order); zero: a point mass.
    #[serde(default)]
    pub inertia: [f64; 6],
}

impl Payload {
    /// The payload of a body's mass, centre of mass and inertia about it (in `link`'s frame):
    /// the inverse of [`Payload::inertia_in_link`].
    pub fn from_inertia(link: impl Into<String>, body: &Inertia) -> Payload {
        let (c, i) = (body.com, body.inertia_com);
        Payload {
            link: link.into(),
            mass: body.mass,
            com: [c.x, c.y, c.z],
            inertia: [
                i[(0, 0)],
                i[(0, 1)],
                i[(0, 2)],
                i[(1, 1)],
                i[(1, 2)],
                i[(2, 2)],
            ],
        }
    }

    /// The payload's inertia in its link's frame, if physical ([`check_inertia`]); `key`
    /// prefixes the message.
    pub fn inertia_in_link(&self, key: &str) -> Result<Inertia, ParamError> {
        let [ixx, ixy, ixz, iyy, iyz, izz] = self.inertia;
        let tensor = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
        if !self.com.iter().all(|x| x.is_finite()) {
            return Err(ParamError::new(
                format!("{key}.com"),
                format!("must be finite, got {:?}", self.com),
            ));
        }
        if self.com.iter().any(|x| x.abs() > 10.0) {
            return Err(ParamError::new(
                format!("{key}.com"),
                format!("{:?} m is more than 10 m from the link", self.com),
            ));
        }
        check_inertia(self.mass, &tensor, "mass", "inertia")
            .map_err(|e| ParamError::new(key, e))?;
        Ok(Inertia {
            mass: self.mass,
            com: Vector3::from(self.com),
            inertia_com: tensor,
        })
    }
}

/// A payload placed on the model: its link and its inertia in the link's frame.
#[derive(Clone, Debug)]
pub(crate) struct PlacedPayload {
    pub(crate) link: String,
    pub(crate) inertia: Inertia,
}

impl Model {
    /// Replace the model's payloads (none: the URDF's bodies alone). Each is checked whole
    /// first: on an error (named by `key[i]`) the model is unchanged. A link fixed to the
    /// world, or unknown, is refused: a payload there moves no joint.
    pub fn set_payloads(&mut self, payloads: &[Payload], key: &str) -> Result<(), ParamError> {
        let mut placed = Vec::with_capacity(payloads.len());
        for (i, p) in payloads.iter().enumerate() {
            let k = format!("{key}[{i}]");
            match self.link_placement(&p.link) {
                None => {
                    return Err(ParamError::new(
                        format!("{k}.link"),
                        format!("no link '{}' in the model", p.link),
                    ));
                }
                Some((Attach::World, _)) => {
                    return Err(ParamError::new(
                        format!("{k}.link"),
                        format!(
                            "'{}' is fixed to the world: a payload there moves no joint",
                            p.link
                        ),
                    ));
                }
                Some(_) => {}
            }
            placed.push(PlacedPayload {
                link: p.link.clone(),
                inertia: p.inertia_in_link(&k)?,
            });
        }
        self.payloads = placed;
        self.update_locked();
        Ok(())
    }

    /// The payloads merged into the model, as given.
    pub fn payload_links(&self) -> impl Iterator<Item = &str> {
        self.payloads.iter().map(|p| p.link.as_str())
    }

    /// Merge the payloads into the bodies carrying their links (after the locked branches).
    pub(crate) fn merge_payloads(&mut self) {
        for i in 0..self.payloads.len() {
            let p = &self.payloads[i];
            if let Some((Attach::Body { arm, body }, pose)) = self.link_placement(&p.link) {
                let add = p.inertia.transformed(&pose);
                let b = &mut self.chains[arm].bodies[body];
                *b = b.add(&add);
            }
        }
    }
}
