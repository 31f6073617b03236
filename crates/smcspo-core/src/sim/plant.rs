//! The plant's own model ([`plant_model`]): a URDF that differs from the controller's model
//! in masses, centres of mass, inertias or payloads, with the same joints.

use super::params::SimParams;
use super::world::SimError;
use crate::model::{self, Model};
use crate::params::ParamError;
use std::path::PathBuf;

/// The model the world integrates: `model` itself (a clone) when `sim.plant_urdf` is unset;
/// otherwise that URDF (absolute, or found as [`crate::data::file`] finds the package's files)
/// loaded with `model`'s arms (names and tip links) and gravity. Its arms must have the same
/// joints, of the same kind, in the same order, as `model`'s: the controller's commands and
/// the world's states are vectors in that order. Errors name `sim.plant_urdf` and, for a
/// mismatch, the first joint that differs.
pub fn plant_model(model: &Model, sim: &SimParams) -> Result<Model, SimError> {
    let Some(urdf) = &sim.plant_urdf else {
        return Ok(model.clone());
    };
    let key = "sim.plant_urdf";
    let path: PathBuf = if urdf.is_absolute() {
        urdf.clone()
    } else {
        crate::data::file(&urdf.to_string_lossy())
    };
    if let Some(nf) = crate::data::missing(&path) {
        return Err(ParamError::new(key, nf.to_string()).into());
    }
    let arms: Vec<(&str, &str)> = model
        .chains
        .iter()
        .map(|c| (c.name.as_str(), c.tip_link.as_str()))
        .collect();
    let plant = model::load_file(&path, &arms, model.gravity)
        .map_err(|e| ParamError::new(key, e.to_string()))?;
    let file = path.display();
    for (m, p) in model.chains.iter().zip(&plant.chains) {
        for k in 0..m.joints.len().max(p.joints.len()) {
            let (mj, pj) = (m.joints.get(k), p.joints.get(k));
            let same =
                matches!((mj, pj), (Some(a), Some(b)) if a.name == b.name && a.kind == b.kind);
            if same {
                continue;
            }
            let show = |j: Option<&model::Joint>| {
                j.map_or_else(
                    || "no joint".to_string(),
                    |j| format!("'{}' ({:?})", j.name, j.kind),
                )
            };
            return Err(ParamError::new(
                key,
                format!(
                    "{file}: arm '{}' joint {} (from the root) is {} in the plant but {} in the \
                     model ({}): the plant must have the model's joints, in the same order",
                    m.name,
                    k + 1,
                    show(pj),
                    show(mj),
                    model.source
                ),
            )
            .into());
        }
    }
    Ok(plant)
}
