//! The robot model of a node: from the `robot_description_file` parameter or the
//! `/robot_description` topic, with the arms named by the `arms` parameter (NAME:TIP_LINK).

use super::msgs::StringMsg;
use super::params::ParamValues;
use crate::model::{self, Model};
use futures::StreamExt;

fn arms_of(p: &ParamValues) -> Result<Vec<(String, String)>, String> {
    p.string_array("arms")
        .map_err(|e| e.to_string())?
        .iter()
        .map(|a| {
            a.split_once(':')
                .map(|(n, t)| (n.to_string(), t.to_string()))
                .ok_or_else(|| format!("parameter 'arms': '{a}' is not NAME:TIP_LINK"))
        })
        .collect()
}

/// The model from `robot_description_file`, or from `/robot_description` (transient local,
/// as robot_state_publisher gives it) when that parameter is empty; the arms from `arms`.
pub async fn load_model(
    p: &ParamValues,
    desc: &ros2_client::Subscription<StringMsg>,
) -> Result<Model, String> {
    let arms = arms_of(p)?;
    let spec: Vec<(&str, &str)> = arms.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
    let file = p.str("robot_description_file").map_err(|e| e.to_string())?;
    if !file.is_empty() {
        return model::load_file(std::path::Path::new(file), &spec, model::GRAVITY)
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
