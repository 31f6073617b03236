//! A scenario puts the layers together: the model from the URDF, the simulator's parameters
//! with the paper's case applied, the controller's parameters and the case's reference. Used by
//! the offline tool and by both nodes, so that they all run the same configuration. No ROS.

use crate::control::{reference::JointReference, ControlParams};
use crate::model::{self, Model};
use crate::params::{self, check_range, Case, ParamError, Validate};
use crate::sim::SimParams;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The `scenario:` section of `params/scenarios/<case>.yaml`.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioParams {
    /// Length of an offline run (s).
    pub duration_s: f64,
    /// Reference per joint, replacing `control.reference`.
    pub reference: BTreeMap<String, JointReference>,
}

impl Validate for ScenarioParams {
    fn validate_at(&self, prefix: &str) -> Result<(), ParamError> {
        check_range(&format!("{prefix}.duration_s"), self.duration_s, 1e-3, 1e6)?;
        for (name, r) in &self.reference {
            r.validate(&format!("{prefix}.reference.{name}"))?;
        }
        Ok(())
    }
}

/// Which arms the model has: `(arm name, tip link)`. The package's dual arm by default.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ArmParam {
    pub name: String,
    pub tip: String,
}

/// One file overriding any of the defaults: `--params FILE` of the offline tool. Each section
/// present replaces the package's file of that name.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsFile {
    pub sim: Option<SimParams>,
    pub control: Option<ControlParams>,
    pub scenario: Option<ScenarioParams>,
}

/// Everything a closed-loop run needs.
#[derive(Clone, Debug)]
pub struct Setup {
    pub case: Case,
    pub model: Model,
    pub sim: SimParams,
    pub control: ControlParams,
    pub scenario: ScenarioParams,
}

/// Default file locations in the package's data directory ([`crate::data::package_dir`]).
pub fn default_urdf() -> PathBuf {
    crate::data::file("urdf/dual_arm.urdf")
}
pub fn default_sim_params() -> PathBuf {
    crate::data::file("params/sim.yaml")
}
pub fn default_control_params() -> PathBuf {
    crate::data::file("params/control.yaml")
}
pub fn scenario_file(case: Case) -> PathBuf {
    crate::data::file(&format!("params/scenarios/{case}.yaml"))
}

/// The dual arm's arms.
pub const DUAL_ARM: [(&str, &str); 2] = [("left", "left_ee"), ("right", "right_ee")];

/// Load the model with the given arms (`(name, tip link)`).
pub fn load_model(urdf: &Path, arms: &[(&str, &str)]) -> Result<Model, String> {
    model::load_file(urdf, arms, model::GRAVITY).map_err(|e| e.to_string())
}

/// Read a scenario file's `scenario:` section.
pub fn load_scenario(path: &Path) -> Result<ScenarioParams, ParamError> {
    params::load_section(path, "scenario")
}

/// The controller's parameters for `case`: the `control:` section of `control_file` with the
/// reference of the case's scenario file, validated against `model`.
pub fn control_params(
    model: &Model,
    control_file: &Path,
    scenario: &ScenarioParams,
) -> Result<ControlParams, String> {
    let mut control: ControlParams =
        params::load_section(control_file, "control").map_err(|e| e.to_string())?;
    if !scenario.reference.is_empty() {
        control.reference = scenario.reference.clone();
    }
    control.validate(model).map_err(|e| e.to_string())?;
    Ok(control)
}

/// The simulator's parameters for `case`: the `sim:` section of `sim_file` with the case applied.
pub fn sim_params(case: Case, sim_file: &Path) -> Result<SimParams, String> {
    Ok(SimParams::load(sim_file)
        .map_err(|e| e.to_string())?
        .with_case(case))
}

/// The package's defaults for `case`, with `overrides` (a [`ParamsFile`]) applied on top.
pub fn setup(case: Case, urdf: &Path, overrides: Option<&Path>) -> Result<Setup, String> {
    let model = load_model(urdf, &DUAL_ARM)?;
    let file: ParamsFile = match overrides {
        Some(p) => {
            let f: ParamsFile = params::load_yaml(p).map_err(|e| e.to_string())?;
            let name = p.display().to_string();
            if let Some(s) = &f.sim {
                s.validate_at("sim")
                    .map_err(|e| e.in_file(&name).to_string())?;
            }
            if let Some(c) = &f.control {
                c.validate_at("control")
                    .map_err(|e| e.in_file(&name).to_string())?;
            }
            if let Some(s) = &f.scenario {
                s.validate_at("scenario")
                    .map_err(|e| e.in_file(&name).to_string())?;
            }
            f
        }
        None => ParamsFile::default(),
    };
    let sim = match file.sim {
        Some(s) => s.with_case(case),
        None => sim_params(case, &default_sim_params())?,
    };
    let scenario = match file.scenario {
        Some(s) => s,
        None => load_scenario(&scenario_file(case)).map_err(|e| e.to_string())?,
    };
    let control = match file.control {
        Some(mut c) => {
            if !scenario.reference.is_empty() {
                c.reference = scenario.reference.clone();
            }
            c.validate(&model).map_err(|e| e.to_string())?;
            c
        }
        None => control_params(&model, &default_control_params(), &scenario)?,
    };
    Ok(Setup {
        case,
        model,
        sim,
        control,
        scenario,
    })
}
