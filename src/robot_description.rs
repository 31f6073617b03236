//! The robot model of a node: from a URDF file or the `/robot_description` topic, with the
//! arms named NAME:TIP_LINK.

use futures::StreamExt;
use ros2_infra::msgs::StringMsg;
use smcspo_core::model::{self, Model};
use smcspo_core::scenario::Preset;

/// Where a node's robot comes from: parameters `robot_description_file`, `arms`, `joints`.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotSource {
    /// A URDF file; empty: the `/robot_description` topic.
    pub file: String,
    /// Arms as `NAME:TIP_LINK`.
    pub arms: Vec<String>,
    /// Order of the effort command (empty: the model's joint order).
    pub joints: Vec<String>,
}

impl RobotSource {
    /// The preset's robot (both empty until [`RobotSource::resolve`]).
    pub fn package_default() -> RobotSource {
        RobotSource {
            file: String::new(),
            arms: Vec::new(),
            joints: Vec::new(),
        }
    }

    /// Fill what is not given from the preset's `robot:`: with no `arms`, the preset's arms and
    /// (if no file is given either) its URDF. With arms and no file, the model comes from
    /// `/robot_description`.
    pub fn resolve(&self, preset: &Preset) -> Result<RobotSource, String> {
        if !self.arms.is_empty() {
            return Ok(self.clone());
        }
        let robot = preset.robot.as_ref().ok_or_else(|| {
            format!(
                "parameter 'arms' is empty and scenario {} names no robot: give arms (NAME:TIP_LINK)",
                preset.file
            )
        })?;
        Ok(RobotSource {
            file: if self.file.is_empty() {
                robot.urdf_path().display().to_string()
            } else {
                self.file.clone()
            },
            arms: robot
                .arms
                .iter()
                .map(|a| format!("{}:{}", a.name, a.tip))
                .collect(),
            joints: self.joints.clone(),
        })
    }

    /// `arms` as `(name, tip)` pairs; an entry that is not NAME:TIP_LINK is an error naming it.
    pub fn arm_pairs(&self) -> Result<Vec<(String, String)>, String> {
        self.arms
            .iter()
            .map(|a| {
                a.split_once(':')
                    .filter(|(n, t)| !n.is_empty() && !t.is_empty())
                    .map(|(n, t)| (n.to_string(), t.to_string()))
                    .ok_or_else(|| format!("'{a}' is not NAME:TIP_LINK"))
            })
            .collect()
    }
}

/// The model from the file, or from `/robot_description` (transient local, as
/// robot_state_publisher gives it) when the file is empty.
pub async fn load_model(
    src: &RobotSource,
    desc: &ros2_client::Subscription<StringMsg>,
) -> Result<Model, String> {
    let arms = src
        .arm_pairs()
        .map_err(|e| format!("parameter 'arms': {e}"))?;
    let spec: Vec<(&str, &str)> = arms.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    if !src.file.is_empty() {
        // A package file missing from every place it is looked for names them all.
        return smcspo_core::scenario::load_model(std::path::Path::new(&src.file), &spec)
            .map_err(|e| format!("parameter 'robot_description_file': {e}"));
    }
    log::info!("robot_description_file is empty: waiting for /robot_description");
    let stream = desc.async_stream();
    let mut stream = std::pin::pin!(stream);
    loop {
        match stream.next().await {
            Some(Ok((m, _))) => {
                return model::build("/robot_description", &m.data, &spec, model::GRAVITY)
                    .map_err(|e| e.to_string())
            }
            Some(Err(e)) => log::warn!("/robot_description: cannot read a message: {e:?}"),
            None => return Err("/robot_description: subscription ended".into()),
        }
    }
}
