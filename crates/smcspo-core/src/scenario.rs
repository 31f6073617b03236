//! A scenario puts the layers together: the model from the URDF, the simulator's and the
//! controller's parameters, and the reference. Used by the offline tool and by both nodes, so
//! that they all run the same configuration. No ROS.
//!
//! Layers, each overriding the keys it gives (mappings merge, anything else replaces):
//! `params/sim.yaml` and `params/control.yaml` (robot-independent defaults) ← the preset file
//! (`params/scenarios/<name>.yaml`: the robot, its initial positions, contacts, forces and
//! reference) ← a user's `--params` file. The paper's four cases are the presets `I`–`IV`.

use crate::control::{reference::JointReference, ControlParams};
use crate::model::{self, Model};
use crate::params::{self, check_range, ParamError, Validate};
use crate::sim::{self, SimParams};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use serde_yaml_ng::{Mapping, Value};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The `scenario:` section of a preset.
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ScenarioParams {
    /// Length of an offline run (s).
    pub duration_s: f64,
    /// Reference per joint, replacing `control.reference`; a joint without one holds its
    /// initial position.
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

/// One arm: `(arm name, tip link)`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ArmParam {
    pub name: String,
    pub tip: String,
}

/// The robot a preset is for: a URDF (relative to the package's data directory, or absolute)
/// and its arms.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotParams {
    pub urdf: PathBuf,
    pub arms: Vec<ArmParam>,
}

impl RobotParams {
    /// The URDF's path: absolute, or as [`crate::data::file`] finds it (a file that no place has
    /// fails in [`load_model`] naming them all).
    pub fn urdf_path(&self) -> PathBuf {
        if self.urdf.is_absolute() {
            self.urdf.clone()
        } else {
            crate::data::file(&self.urdf.to_string_lossy())
        }
    }

    /// `(name, tip)` pairs for [`model::load_file`].
    pub fn arm_specs(&self) -> Vec<(&str, &str)> {
        self.arms
            .iter()
            .map(|a| (a.name.as_str(), a.tip.as_str()))
            .collect()
    }
}

/// A preset file: every section optional; `sim:` and `control:` are overlays.
#[derive(Clone, Debug, Default)]
pub struct Preset {
    /// The file it came from.
    pub file: String,
    pub robot: Option<RobotParams>,
    pub scenario: ScenarioParams,
    pub sim: Option<Value>,
    pub control: Option<Value>,
}

/// A `--params` file: overlays of any of `sim:`, `control:`, `scenario:`, `robot:`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PresetRaw {
    robot: Option<RobotParams>,
    scenario: Option<Value>,
    sim: Option<Value>,
    control: Option<Value>,
}

/// Everything a closed-loop run needs.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The preset's name (its file's stem), for outputs.
    pub name: String,
    pub model: Model,
    pub sim: SimParams,
    pub control: ControlParams,
    pub scenario: ScenarioParams,
}

/// Default files of the package, as [`crate::data::file`] finds them (the installed share
/// directory, or the source tree; a file that no place has fails to load naming them all).
pub fn default_urdf() -> PathBuf {
    crate::data::file("urdf/dual_arm.urdf")
}
pub fn default_sim_params() -> PathBuf {
    crate::data::file("params/sim.yaml")
}
pub fn default_control_params() -> PathBuf {
    crate::data::file("params/control.yaml")
}

/// A preset by name (`params/scenarios/<name>.yaml`) or by path (anything with a `/` or ending
/// in `.yaml`).
pub fn preset_file(name: &str) -> PathBuf {
    if name.contains('/') || name.ends_with(".yaml") || name.ends_with(".yml") {
        PathBuf::from(name)
    } else {
        crate::data::file(&format!("params/scenarios/{name}.yaml"))
    }
}

/// The name of a preset file: its stem.
pub fn preset_name(file: &Path) -> String {
    file.file_stem().map_or_else(
        || file.display().to_string(),
        |s| s.to_string_lossy().into_owned(),
    )
}

/// Load the model with the given arms (`(name, tip link)`).
pub fn load_model(urdf: &Path, arms: &[(&str, &str)]) -> Result<Model, String> {
    if let Some(nf) = crate::data::missing(urdf) {
        return Err(nf.to_string());
    }
    model::load_file(urdf, arms, model::GRAVITY).map_err(|e| e.to_string())
}

/// The top-level keys of a preset file.
const SECTIONS: [&str; 4] = ["robot", "scenario", "sim", "control"];

/// Read a preset file. Each section is checked on its own first (typed, so that errors name the
/// file, the key and the line); the overlays are merged later.
pub fn load_preset(path: &Path) -> Result<Preset, String> {
    let name = path.display().to_string();
    let text = std::fs::read_to_string(path)
        .map_err(|e| params::cannot_read(path, &name, &e).to_string())?;
    let raw: PresetRaw = params::from_yaml_str(&name, &text).map_err(|e| e.to_string())?;
    if raw.sim.is_some() {
        params::section_among::<SimParams>(&name, &text, "sim", &SECTIONS)
            .map_err(|e| e.to_string())?;
    }
    if raw.control.is_some() {
        params::section_among::<ControlParams>(&name, &text, "control", &SECTIONS)
            .map_err(|e| e.to_string())?;
    }
    let scenario = match &raw.scenario {
        Some(_) => params::section_among::<ScenarioParams>(&name, &text, "scenario", &SECTIONS)
            .map_err(|e| e.to_string())?,
        None => ScenarioParams::default(),
    };
    Ok(Preset {
        file: name,
        robot: raw.robot,
        scenario,
        sim: raw.sim,
        control: raw.control,
    })
}

/// Merge `over` into `base`: mappings key by key, anything else replaced.
pub fn merge(base: &mut Value, over: &Value) {
    match (base, over) {
        (Value::Mapping(b), Value::Mapping(o)) => {
            for (k, v) in o {
                match b.get_mut(k) {
                    Some(bv) => merge(bv, v),
                    None => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, o) => *b = o.clone(),
    }
}

/// Section `section` of a YAML file as a value (an empty mapping if absent).
fn section_value(path: &Path, section: &str) -> Result<Value, String> {
    let v: Value = params::load_yaml(path).map_err(|e| e.to_string())?;
    Ok(v.get(section)
        .cloned()
        .unwrap_or(Value::Mapping(Mapping::new())))
}

/// The layered section as `T`, validated; errors name the files it came from.
fn layered<T: DeserializeOwned + Validate>(
    base: Value,
    overlays: &[(&str, Option<&Value>)],
    section: &str,
) -> Result<T, String> {
    let mut v = base;
    let mut files = Vec::new();
    for (file, o) in overlays {
        if let Some(o) = o {
            merge(&mut v, o);
            files.push(*file);
        }
    }
    let from = if files.is_empty() {
        String::new()
    } else {
        format!(" (with {})", files.join(", "))
    };
    let t: T = serde_yaml_ng::from_value(v).map_err(|e| format!("{section}{from}: {e}"))?;
    t.validate_at(section).map_err(|e| format!("{}{from}", e))?;
    Ok(t)
}

/// The simulator's parameters: `sim_file`'s `sim:` with the preset's overlay (and a user's).
pub fn sim_params(
    preset: &Preset,
    sim_file: &Path,
    user: Option<&Preset>,
) -> Result<SimParams, String> {
    layered(
        section_value(sim_file, "sim")?,
        &[
            (preset.file.as_str(), preset.sim.as_ref()),
            (
                user.map_or("", |u| u.file.as_str()),
                user.and_then(|u| u.sim.as_ref()),
            ),
        ],
        "sim",
    )
}

/// The controller's parameters: `control_file`'s `control:` with the preset's overlay (and a
/// user's) and the preset's reference (a joint without one holds where the controller finds
/// it), validated against `model`.
pub fn control_params(
    model: &Model,
    control_file: &Path,
    preset: &Preset,
    user: Option<&Preset>,
) -> Result<ControlParams, String> {
    let mut control: ControlParams = layered(
        section_value(control_file, "control")?,
        &[
            (preset.file.as_str(), preset.control.as_ref()),
            (
                user.map_or("", |u| u.file.as_str()),
                user.and_then(|u| u.control.as_ref()),
            ),
        ],
        "control",
    )?;
    let scenario = match user {
        Some(u) if !u.scenario.reference.is_empty() => &u.scenario,
        _ => &preset.scenario,
    };
    if !scenario.reference.is_empty() {
        control.reference = scenario.reference.clone();
    }
    control.validate(model).map_err(|e| e.to_string())?;
    Ok(control)
}

/// The robot to run: an explicit one, the user's file's, or the preset's.
pub fn robot_of<'a>(
    preset: &'a Preset,
    user: Option<&'a Preset>,
    robot: Option<&'a RobotParams>,
) -> Result<&'a RobotParams, String> {
    robot
        .or(user.and_then(|u| u.robot.as_ref()))
        .or(preset.robot.as_ref())
        .ok_or_else(|| {
            format!(
                "{}: names no robot: give one (robot: {{urdf, arms}}, or --urdf and --arms)",
                preset.file
            )
        })
}

/// The simulator's parameters of preset `name` with the package's defaults (tests, tools).
pub fn preset_sim(name: impl AsRef<str>) -> Result<SimParams, String> {
    let preset = load_preset(&preset_file(name.as_ref()))?;
    sim_params(&preset, &default_sim_params(), None)
}

/// Everything for a run of preset `scenario` (a name or a path): its robot, or `robot` if
/// given; with `overrides` (a user's file of the same form) on top.
pub fn setup(
    scenario: &str,
    robot: Option<&RobotParams>,
    overrides: Option<&Path>,
) -> Result<Setup, String> {
    let file = preset_file(scenario);
    let preset = load_preset(&file)?;
    let user = overrides.map(load_preset).transpose()?;
    // Another robot than the preset's: its names may not fit, say why if they do not.
    let hint = match (&preset.robot, robot) {
        (Some(own), Some(other)) if own != other => format!(
            " ({} is a preset for {}: for another robot take one that names none, such as `hold`, \
             with its forces in --params)",
            preset.file,
            own.urdf.display()
        ),
        _ => String::new(),
    };
    setup_with(&file, &preset, user.as_ref(), robot).map_err(|e| format!("{e}{hint}"))
}

fn setup_with(
    file: &Path,
    preset: &Preset,
    user: Option<&Preset>,
    robot: Option<&RobotParams>,
) -> Result<Setup, String> {
    let robot = robot_of(preset, user, robot)?;
    let mut model = load_model(&robot.urdf_path(), &robot.arm_specs())?;
    let sim = sim_params(preset, &default_sim_params(), user)?;
    for (name, q) in &sim.locked_joints {
        model
            .set_locked(name, *q)
            .map_err(|e| format!("sim.locked_joints.{name}: {e}"))?;
    }
    // Checked here, so that a name that does not fit the robot fails at setup.
    sim::initial_positions(&model, &sim.initial_positions).map_err(|e| e.to_string())?;
    let control = control_params(&model, &default_control_params(), preset, user)?;
    let scenario = match user {
        Some(u) if u.scenario != ScenarioParams::default() => u.scenario.clone(),
        _ => preset.scenario.clone(),
    };
    Ok(Setup {
        name: preset_name(file),
        model,
        sim,
        control,
        scenario,
    })
}
