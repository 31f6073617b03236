//! A scenario puts the layers together: the model from the URDF, the simulator's and the
//! controller's parameters, and the reference. Used by the offline tool and by both nodes, so
//! that they all run the same configuration. No ROS.
//!
//! Layers, each overriding the keys it gives (mappings merge, anything else replaces):
//! `params/sim.yaml` and `params/control.yaml` (robot-independent defaults) ← the preset file
//! (`params/scenarios/<name>.yaml`: the robot, its initial positions, contacts, forces and
//! reference) ← a user's `--params` file. The paper's four cases are the presets `I`–`IV`
//! (with `II_force`, a force on the end effector instead of case II's torque at its joint).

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
    /// Profiles of `sim:` started when a joint's reference passes a threshold, resolved into
    /// their `start.time_s` ([`ReferenceStart`]).
    pub reference_starts: Vec<ReferenceStart>,
}

impl Validate for ScenarioParams {
    fn validate_at(&self, prefix: &str) -> Result<(), ParamError> {
        check_range(&format!("{prefix}.duration_s"), self.duration_s, 1e-3, 1e6)?;
        for (name, r) in &self.reference {
            r.validate(&format!("{prefix}.reference.{name}"))?;
        }
        for (i, r) in self.reference_starts.iter().enumerate() {
            let k = format!("{prefix}.reference_starts[{i}]");
            if r.joint.is_empty() {
                return Err(ParamError::new(format!("{k}.joint"), "must name a joint"));
            }
            check_range(&format!("{k}.above_rad"), r.above_rad, -1e3, 1e3)?;
        }
        Ok(())
    }
}

/// Which list of `sim:` a [`ReferenceStart`] sets a start of.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ProfileList {
    /// `sim.joint_torques`.
    JointTorques,
    /// `sim.external`.
    External,
}

/// A profile of the simulator that starts when the REFERENCE of `joint` (the input trajectory)
/// has moved more than `above_rad` from its initial value: the paper's case II, "when the input
/// trajectory is greater than 36.5 degrees". The simulator's own joint trigger
/// (`start: {joint, above_rad}`) watches the true position instead. The configured reference is
/// a known function of time, so the crossing is solved for here, when the parameters are
/// layered, and the profile gets a plain `start: {time_s}`: the world needs no reference and
/// its code no change. A trajectory received while running does not move the start.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReferenceStart {
    pub profile: ProfileList,
    /// Index in that list.
    pub index: usize,
    /// The joint whose reference is watched (`scenario.reference`).
    pub joint: String,
    /// Threshold on `q_ref(t) − q_ref(0)` (rad), exceeded upwards.
    pub above_rad: f64,
}

/// Time step of the search for a reference's crossing (s); bisection refines it.
const CROSSING_SCAN_S: f64 = 1e-3;

/// The first time `t ≥ 0` at which `r(t).q − r(0).q > above` (to 1e-12 s), searched up to where
/// the last move has settled (20 time constants after its start); `None` if it never is.
pub fn reference_crossing(r: &JointReference, above: f64) -> Option<f64> {
    let q0 = r.eval(0.0).q;
    let past = |t: f64| r.eval(t).q - q0 > above;
    if past(0.0) {
        return Some(0.0);
    }
    let horizon = r
        .moves
        .iter()
        .map(|m| m.start_s + 20.0 * m.time_constant_s)
        .fold(0.0, f64::max)
        + 1.0;
    let steps = (horizon / CROSSING_SCAN_S).ceil() as usize;
    let k = (1..=steps).find(|&k| past(k as f64 * CROSSING_SCAN_S))?;
    let (mut lo, mut hi) = ((k - 1) as f64 * CROSSING_SCAN_S, k as f64 * CROSSING_SCAN_S);
    while hi - lo > 1e-12 {
        let mid = 0.5 * (lo + hi);
        if past(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// Sets the start of every profile of `starts` in `sim` to its reference's crossing time.
fn resolve_reference_starts(
    sim: &mut SimParams,
    starts: &[ReferenceStart],
    reference: &BTreeMap<String, JointReference>,
    from: &str,
) -> Result<(), String> {
    for (i, rs) in starts.iter().enumerate() {
        let key = format!("{from}: scenario.reference_starts[{i}]");
        let r = reference.get(&rs.joint).ok_or_else(|| {
            format!(
                "{key}.joint: '{}' has no reference in scenario.reference",
                rs.joint
            )
        })?;
        let t = reference_crossing(r, rs.above_rad).ok_or_else(|| {
            format!(
                "{key}: the reference of '{}' never moves {} rad from its start",
                rs.joint, rs.above_rad
            )
        })?;
        let (list, len) = match rs.profile {
            ProfileList::JointTorques => ("joint_torques", sim.joint_torques.len()),
            ProfileList::External => ("external", sim.external.len()),
        };
        let start = sim::Start::Time { time_s: t };
        match rs.profile {
            ProfileList::JointTorques if rs.index < len => {
                sim.joint_torques[rs.index].start = start
            }
            ProfileList::External if rs.index < len => sim.external[rs.index].start = start,
            _ => {
                return Err(format!(
                    "{key}.index: sim.{list} has {len} entries, no [{}]",
                    rs.index
                ))
            }
        }
    }
    Ok(())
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

/// The simulator's parameters: `sim_file`'s `sim:` with the preset's overlay (and a user's),
/// the starts of `scenario.reference_starts` resolved against the scenario's reference (the
/// user's when the user's file gives either, as for the controller).
pub fn sim_params(
    preset: &Preset,
    sim_file: &Path,
    user: Option<&Preset>,
) -> Result<SimParams, String> {
    let mut sim: SimParams = layered(
        section_value(sim_file, "sim")?,
        &[
            (preset.file.as_str(), preset.sim.as_ref()),
            (
                user.map_or("", |u| u.file.as_str()),
                user.and_then(|u| u.sim.as_ref()),
            ),
        ],
        "sim",
    )?;
    let (starts, from) = match user {
        Some(u) if !u.scenario.reference_starts.is_empty() => {
            (&u.scenario.reference_starts, u.file.as_str())
        }
        _ => (&preset.scenario.reference_starts, preset.file.as_str()),
    };
    let reference = match user {
        Some(u) if !u.scenario.reference.is_empty() => &u.scenario.reference,
        _ => &preset.scenario.reference,
    };
    resolve_reference_starts(&mut sim, starts, reference, from)?;
    Ok(sim)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::{Move, Shape};

    fn rise(shape: Shape, start_s: f64) -> JointReference {
        JointReference {
            initial_rad: -1.0,
            moves: vec![Move {
                shape,
                start_s,
                amplitude_rad: 0.8,
                time_constant_s: 1.12,
            }],
        }
    }

    #[test]
    fn reference_crossing_solves_the_rise() {
        let r = rise(Shape::Exponential, 0.5);
        let t = reference_crossing(&r, 0.6).unwrap();
        assert!((r.eval(t).q + 1.0 - 0.6).abs() < 1e-9, "{t}");
        assert!(r.eval(t - 1e-6).q + 1.0 <= 0.6);
        // A step crosses at its start; a threshold the move never reaches is never crossed; a
        // negative one is exceeded from the start.
        let step = rise(Shape::Step, 2.0);
        assert!((reference_crossing(&step, 0.3).unwrap() - 2.0).abs() < 1e-9);
        assert_eq!(reference_crossing(&r, 0.8), None);
        assert_eq!(reference_crossing(&r, -0.1), Some(0.0));
    }
}
