//! Named joint samples (what a `sensor_msgs/JointState` carries) and effort commands mapped
//! onto the model's joint order, with validation: a sample is taken whole or refused whole,
//! with a reason that names what was wrong; nothing here allocates per sample on the
//! accepting path once the name order has been seen.

/// One sample of named joints: `names[i]` has `position[i]` and, when the arrays are not
/// empty, `velocity[i]` and `effort[i]` (a `sensor_msgs/JointState`'s fields, borrowed).
#[derive(Clone, Copy, Debug)]
pub struct NamedSample<'a> {
    pub names: &'a [String],
    pub position: &'a [f64],
    pub velocity: &'a [f64],
    pub effort: &'a [f64],
}

/// A joint sample that owns its arrays (a message's fields): for tools and tests that build
/// samples; [`OwnedSample::view`] gives the [`NamedSample`] the mapping takes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OwnedSample {
    pub names: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

impl OwnedSample {
    /// Names and positions, no velocity or effort.
    pub fn new(names: &[String], position: &[f64]) -> OwnedSample {
        OwnedSample {
            names: names.to_vec(),
            position: position.to_vec(),
            ..Default::default()
        }
    }

    pub fn view(&self) -> NamedSample<'_> {
        NamedSample {
            names: &self.names,
            position: &self.position,
            velocity: &self.velocity,
            effort: &self.effort,
        }
    }
}

/// Why a joint sample (a `joint_states` message) was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JointStateError {
    #[error("empty message (no joint names)")]
    Empty,
    #[error("{field} has {got} values for {names} names")]
    Length {
        field: &'static str,
        got: usize,
        names: usize,
    },
    #[error("joint '{0}' appears more than once")]
    Duplicate(String),
    #[error("joint '{0}' of the model is missing")]
    Missing(String),
    #[error("{field} of joint '{joint}' is not finite ({value})")]
    NonFinite {
        field: &'static str,
        joint: String,
        value: f64,
    },
}

impl JointStateError {
    /// The class of the fault, as a rate-limiter key: each class gets its own warnings, so
    /// that a stream of one kind of fault cannot hide another kind.
    pub fn kind(&self) -> &'static str {
        match self {
            JointStateError::Empty => "empty",
            JointStateError::Length { field, .. } => match *field {
                "position" => "length position",
                "velocity" => "length velocity",
                _ => "length effort",
            },
            JointStateError::Duplicate(_) => "duplicate",
            JointStateError::Missing(_) => "missing",
            JointStateError::NonFinite { field, .. } => match *field {
                "position" => "non-finite position",
                "velocity" => "non-finite velocity",
                _ => "non-finite effort",
            },
        }
    }
}

/// Maps `joint_states` (any order, any extra joints of other robots) onto the model's joints.
#[derive(Clone, Debug)]
pub struct JointInput {
    names: Vec<String>,
    /// For the last seen message layout: index in the message of each model joint.
    index: Vec<usize>,
    layout: Vec<String>,
}

impl JointInput {
    pub fn new(model_joints: Vec<String>) -> Self {
        let n = model_joints.len();
        JointInput {
            names: model_joints,
            index: vec![0; n],
            layout: Vec::new(),
        }
    }

    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    /// Positions of the model's joints (model order) into `out`. The message is refused if any
    /// field has the wrong length, a name repeats, a model joint is missing, or a value the
    /// model needs is not finite. Velocity and effort are optional (empty), checked if present.
    pub fn positions(&mut self, msg: &NamedSample, out: &mut [f64]) -> Result<(), JointStateError> {
        let n = msg.names.len();
        if n == 0 {
            return Err(JointStateError::Empty);
        }
        if msg.position.len() != n {
            return Err(JointStateError::Length {
                field: "position",
                got: msg.position.len(),
                names: n,
            });
        }
        for (field, v) in [("velocity", msg.velocity), ("effort", msg.effort)] {
            if !v.is_empty() && v.len() != n {
                return Err(JointStateError::Length {
                    field,
                    got: v.len(),
                    names: n,
                });
            }
        }
        if self.layout != msg.names {
            self.relayout(msg.names)?;
        }
        for (k, &i) in self.index.iter().enumerate() {
            let p = msg.position[i];
            if !p.is_finite() {
                return Err(JointStateError::NonFinite {
                    field: "position",
                    joint: self.names[k].clone(),
                    value: p,
                });
            }
            for (field, v) in [("velocity", msg.velocity), ("effort", msg.effort)] {
                if let Some(x) = v.get(i).filter(|x| !x.is_finite()) {
                    return Err(JointStateError::NonFinite {
                        field,
                        joint: self.names[k].clone(),
                        value: *x,
                    });
                }
            }
        }
        // Only a message found good as a whole changes the output.
        for (o, &i) in out.iter_mut().zip(&self.index) {
            *o = msg.position[i];
        }
        Ok(())
    }

    /// Velocities of the model's joints (model order) into `out`, for a message that
    /// [`JointInput::positions`] just accepted; false (and `out` untouched) when it has none.
    pub fn velocities(&self, msg: &NamedSample, out: &mut [f64]) -> bool {
        self.field(msg, msg.velocity, out)
    }

    /// Efforts of the model's joints (model order) into `out`, for a message that
    /// [`JointInput::positions`] just accepted; false (and `out` untouched) when it has none.
    pub fn efforts(&self, msg: &NamedSample, out: &mut [f64]) -> bool {
        self.field(msg, msg.effort, out)
    }

    fn field(&self, msg: &NamedSample, values: &[f64], out: &mut [f64]) -> bool {
        if values.len() != msg.names.len() || self.layout != msg.names {
            return false;
        }
        for (o, &i) in out.iter_mut().zip(&self.index) {
            *o = values[i];
        }
        true
    }

    fn relayout(&mut self, names: &[String]) -> Result<(), JointStateError> {
        for (i, a) in names.iter().enumerate() {
            if names[..i].contains(a) {
                self.layout.clear();
                return Err(JointStateError::Duplicate(a.clone()));
            }
        }
        for (k, want) in self.names.iter().enumerate() {
            match names.iter().position(|n| n == want) {
                Some(i) => self.index[k] = i,
                None => {
                    self.layout.clear();
                    return Err(JointStateError::Missing(want.clone()));
                }
            }
        }
        self.layout = names.to_vec();
        Ok(())
    }
}

/// The positions of a model's locked joints (fingers, a head: [`crate::model::LockedJoint`])
/// that a `joint_states` message reports, when it does. Followers of a `<mimic>` are not read:
/// they follow their leader.
#[derive(Clone, Debug)]
pub struct LockedInput {
    /// Index in the model's locked joints and name of each leader.
    joints: Vec<(usize, String)>,
    /// For the last seen message layout: index in the message of each, if present.
    index: Vec<Option<usize>>,
    layout: Vec<String>,
}

impl LockedInput {
    pub fn new(model: &crate::model::Model) -> Self {
        let joints: Vec<(usize, String)> = model
            .locked
            .iter()
            .enumerate()
            .filter(|(_, l)| l.mimic.is_none())
            .map(|(i, l)| (i, l.name.clone()))
            .collect();
        let n = joints.len();
        LockedInput {
            joints,
            index: vec![None; n],
            layout: Vec::new(),
        }
    }

    /// Whether the model has locked joints to read at all.
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Calls `set(locked index, position)` for every locked leader the message reports with a
    /// finite position (a message [`JointInput::positions`] accepted: lengths are checked).
    /// Allocates only when the message's layout changes.
    pub fn read(&mut self, msg: &NamedSample, mut set: impl FnMut(usize, f64)) {
        if self.joints.is_empty() || msg.position.len() != msg.names.len() {
            return;
        }
        if self.layout != msg.names {
            for ((_, name), idx) in self.joints.iter().zip(&mut self.index) {
                *idx = msg.names.iter().position(|n| n == name);
            }
            self.layout = msg.names.to_vec();
        }
        for ((k, _), idx) in self.joints.iter().zip(&self.index) {
            if let Some(q) = idx.map(|i| msg.position[i]).filter(|q| q.is_finite()) {
                set(*k, q);
            }
        }
    }
}

/// Why an effort command was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandError {
    #[error("effort command has {got} values, expected {expected} (the `joints` order)")]
    Length { got: usize, expected: usize },
    #[error("effort for joint '{joint}' is not finite ({value})")]
    NonFinite { joint: String, value: f64 },
}

impl CommandError {
    /// The class of the fault, as a rate-limiter key (see [`JointStateError::kind`]).
    pub fn kind(&self) -> &'static str {
        match self {
            CommandError::Length { .. } => "command length",
            CommandError::NonFinite { .. } => "command non-finite",
        }
    }
}

/// Reorder an effort command given in `order` (indices into model order) into model order.
pub fn command_to_model(
    data: &[f64],
    order: &[usize],
    names: &[String],
    out: &mut [f64],
) -> Result<(), CommandError> {
    if data.len() != order.len() {
        return Err(CommandError::Length {
            got: data.len(),
            expected: order.len(),
        });
    }
    if let Some(i) = data.iter().position(|x| !x.is_finite()) {
        return Err(CommandError::NonFinite {
            joint: names[order[i]].clone(),
            value: data[i],
        });
    }
    for (v, &k) in data.iter().zip(order) {
        out[k] = *v;
    }
    Ok(())
}

/// Indices into `model` of each name of `joints`; every model joint exactly once.
pub fn joint_order(joints: &[String], model: &[String]) -> Result<Vec<usize>, String> {
    let mut order = Vec::with_capacity(joints.len());
    for j in joints {
        let i = model
            .iter()
            .position(|m| m == j)
            .ok_or_else(|| format!("'{j}' is not a joint of the model ({})", model.join(", ")))?;
        if order.contains(&i) {
            return Err(format!("'{j}' is listed twice"));
        }
        order.push(i);
    }
    if let Some(m) = model.iter().enumerate().find(|(i, _)| !order.contains(i)) {
        return Err(format!("model joint '{}' is missing", m.1));
    }
    Ok(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        ["a", "b", "c"].iter().map(|s| s.to_string()).collect()
    }

    type Msg = OwnedSample;

    fn msg(n: &[&str], p: &[f64]) -> Msg {
        let names: Vec<String> = n.iter().map(|s| s.to_string()).collect();
        OwnedSample::new(&names, p)
    }

    #[test]
    fn reorders_and_ignores_other_robots() {
        let mut ji = JointInput::new(names());
        let mut out = [0.0; 3];
        ji.positions(
            &msg(&["x", "c", "a", "b"], &[9.0, 3.0, 1.0, 2.0]).view(),
            &mut out,
        )
        .unwrap();
        assert_eq!(out, [1.0, 2.0, 3.0]);
        // the same layout again uses the cached order
        ji.positions(
            &msg(&["x", "c", "a", "b"], &[9.0, 6.0, 4.0, 5.0]).view(),
            &mut out,
        )
        .unwrap();
        assert_eq!(out, [4.0, 5.0, 6.0]);
    }

    #[test]
    fn refuses_bad_messages_whole() {
        let mut ji = JointInput::new(names());
        let mut out = [7.0; 3];
        let cases = [
            (msg(&[], &[]), "empty"),
            (msg(&["a", "b", "c"], &[1.0, 2.0]), "position has 2"),
            (msg(&["a", "b", "b"], &[1.0, 2.0, 3.0]), "'b' appears"),
            (msg(&["a", "b"], &[1.0, 2.0]), "'c' of the model is missing"),
            (
                msg(&["a", "b", "c"], &[1.0, f64::NAN, 3.0]),
                "position of joint 'b'",
            ),
        ];
        for (m, want) in cases {
            let e = ji.positions(&m.view(), &mut out).unwrap_err().to_string();
            assert!(e.contains(want), "{e} vs {want}");
            assert_eq!(out, [7.0; 3], "state untouched");
        }
        let mut m = msg(&["a", "b", "c"], &[1.0, 2.0, 3.0]);
        m.velocity = vec![0.0, f64::INFINITY, 0.0];
        assert!(ji
            .positions(&m.view(), &mut out)
            .unwrap_err()
            .to_string()
            .contains("velocity"));
        m.velocity = vec![0.0];
        assert!(ji.positions(&m.view(), &mut out).is_err());
        m.velocity.clear();
        ji.positions(&m.view(), &mut out).unwrap();
        // Velocities and efforts of an accepted message, in model order.
        let mut m = msg(&["c", "a", "b"], &[3.0, 1.0, 2.0]);
        m.velocity = vec![30.0, 10.0, 20.0];
        ji.positions(&m.view(), &mut out).unwrap();
        let mut v = [0.0; 3];
        assert!(ji.velocities(&m.view(), &mut v));
        assert_eq!(v, [10.0, 20.0, 30.0]);
        assert!(!ji.efforts(&m.view(), &mut v), "no efforts in the message");
        assert_eq!(v, [10.0, 20.0, 30.0]);
    }

    #[test]
    fn each_class_of_fault_has_its_own_key() {
        let mut ji = JointInput::new(names());
        let mut out = [0.0; 3];
        let mut bad = vec![
            msg(&[], &[]),
            msg(&["a", "b", "c"], &[1.0, 2.0]),
            msg(&["a", "b", "b"], &[1.0, 2.0, 3.0]),
            msg(&["a", "b"], &[1.0, 2.0]),
            msg(&["a", "b", "c"], &[1.0, f64::NAN, 3.0]),
        ];
        for field in ["velocity", "effort"] {
            let mut m = msg(&["a", "b", "c"], &[1.0, 2.0, 3.0]);
            let v = if field == "velocity" {
                &mut m.velocity
            } else {
                &mut m.effort
            };
            *v = vec![0.0];
            bad.push(m.clone());
            let v = if field == "velocity" {
                &mut m.velocity
            } else {
                &mut m.effort
            };
            *v = vec![0.0, f64::INFINITY, 0.0];
            bad.push(m);
        }
        let mut keys: Vec<&str> = bad
            .iter()
            .map(|m| ji.positions(&m.view(), &mut out).unwrap_err().kind())
            .collect();
        let n = keys.len();
        keys.sort_unstable();
        keys.dedup();
        assert_eq!(keys.len(), n, "{keys:?}");
        let order = [0, 1, 2];
        let n3 = names();
        let a = command_to_model(&[1.0], &order, &n3, &mut out).unwrap_err();
        let b = command_to_model(&[1.0, f64::NAN, 0.0], &order, &n3, &mut out).unwrap_err();
        assert_ne!(a.kind(), b.kind());
    }

    #[test]
    fn commands_and_order() {
        let n = names();
        let order = joint_order(&["c".into(), "a".into(), "b".into()], &n).unwrap();
        let mut out = [0.0; 3];
        command_to_model(&[3.0, 1.0, 2.0], &order, &n, &mut out).unwrap();
        assert_eq!(out, [1.0, 2.0, 3.0]);
        assert!(command_to_model(&[1.0], &order, &n, &mut out).is_err());
        let e = command_to_model(&[1.0, f64::NAN, 2.0], &order, &n, &mut out).unwrap_err();
        assert!(e.to_string().contains("'a'"));
        assert!(joint_order(&["a".into(), "a".into(), "b".into()], &n).is_err());
        assert!(joint_order(&["a".into(), "b".into()], &n)
            .unwrap_err()
            .contains("'c'"));
        assert!(joint_order(&["a".into(), "b".into(), "z".into()], &n).is_err());
    }
}
