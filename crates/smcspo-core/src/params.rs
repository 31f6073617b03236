//! Parameters shared by the layers: one error type that names the offending key, a YAML loader
//! whose errors name the file, the key and the line, and the paper's scenario [`Case`].
//!
//! Parameter files hold one top-level section per layer (`sim:`, `control:`, …), so that a file
//! can be read by [`load_section`] with the section's name and every error path starts with it
//! (`sim.contact.stiffness`). Structs are deserialised with `deny_unknown_fields` (a misspelt
//! key is an error, not a silent default) and then checked by [`Validate`].

use serde::de::{self, DeserializeOwned, DeserializeSeed, MapAccess, Visitor};
use std::fmt;
use std::marker::PhantomData;
use std::path::Path;
use std::str::FromStr;

/// A rejected parameter: the full key path (`sim.contact.stiffness`, or a file for parse errors)
/// and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct ParamError {
    pub key: String,
    pub reason: String,
}

impl ParamError {
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        ParamError {
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// The same error with `prefix` (a file name) in front of the key.
    pub fn in_file(self, file: &str) -> Self {
        ParamError {
            key: format!("{file}: {}", self.key),
            reason: self.reason,
        }
    }
}

/// Range checks after deserialisation. `prefix` is the key path of `self` (e.g. `sim`), so that
/// errors name the full path.
pub trait Validate {
    fn validate_at(&self, prefix: &str) -> Result<(), ParamError>;
}

/// `x` is finite.
pub fn check_finite(key: &str, x: f64) -> Result<(), ParamError> {
    if x.is_finite() {
        Ok(())
    } else {
        Err(ParamError::new(key, format!("must be finite, got {x}")))
    }
}

/// `x` is finite and `> 0`.
pub fn check_positive(key: &str, x: f64) -> Result<(), ParamError> {
    check_finite(key, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(key, format!("must be positive, got {x}")))
    }
}

/// `x` is finite and `≥ 0`.
pub fn check_non_negative(key: &str, x: f64) -> Result<(), ParamError> {
    check_finite(key, x)?;
    if x >= 0.0 {
        Ok(())
    } else {
        Err(ParamError::new(
            key,
            format!("must be non-negative, got {x}"),
        ))
    }
}

/// `x` is finite and `lo ≤ x ≤ hi`.
pub fn check_range(key: &str, x: f64, lo: f64, hi: f64) -> Result<(), ParamError> {
    check_finite(key, x)?;
    if (lo..=hi).contains(&x) {
        Ok(())
    } else {
        Err(ParamError::new(
            key,
            format!("must be in [{lo}, {hi}], got {x}"),
        ))
    }
}

/// Deserialise a whole YAML document into `T`; `name` (a file name) prefixes errors, and the
/// reason carries the key path and line that serde_yaml_ng reports.
pub fn from_yaml_str<T: DeserializeOwned>(name: &str, text: &str) -> Result<T, ParamError> {
    serde_yaml_ng::from_str(text).map_err(|e| ParamError::new(name, e.to_string()))
}

/// Read a YAML file into `T` (no section, no validation).
pub fn load_yaml<T: DeserializeOwned>(path: &Path) -> Result<T, ParamError> {
    let name = path.display().to_string();
    let text = read(path, &name)?;
    from_yaml_str(&name, &text)
}

/// Deserialise section `section` of a YAML document (a mapping with that single top-level key;
/// a missing section gives `T::default()`) and validate it with key prefix `section`.
pub fn section_from_str<T>(name: &str, text: &str, section: &str) -> Result<T, ParamError>
where
    T: DeserializeOwned + Default + Validate,
{
    section_among(name, text, section, &[])
}

/// [`section_from_str`] for a file that may also have the top-level keys `others`.
pub fn section_among<T>(
    name: &str,
    text: &str,
    section: &str,
    others: &[&str],
) -> Result<T, ParamError>
where
    T: DeserializeOwned + Default + Validate,
{
    let de = serde_yaml_ng::Deserializer::from_str(text);
    let value = SectionSeed::<T> {
        section,
        others,
        _t: PhantomData,
    }
    .deserialize(de)
    .map_err(|e| ParamError::new(name, e.to_string()))?;
    value.validate_at(section).map_err(|e| e.in_file(name))?;
    Ok(value)
}

/// Read section `section` of a YAML file into a validated `T` (see [`section_from_str`]).
pub fn load_section<T>(path: &Path, section: &str) -> Result<T, ParamError>
where
    T: DeserializeOwned + Default + Validate,
{
    let name = path.display().to_string();
    let text = read(path, &name)?;
    section_from_str(&name, &text, section)
}

fn read(path: &Path, name: &str) -> Result<String, ParamError> {
    std::fs::read_to_string(path).map_err(|e| cannot_read(path, name, &e))
}

/// A file that cannot be read: the package's data file that no place has names every place
/// looked in ([`crate::data::NotFound`]); any other path, the I/O error.
pub fn cannot_read(path: &Path, name: &str, e: &std::io::Error) -> ParamError {
    match crate::data::missing(path) {
        Some(nf) if e.kind() == std::io::ErrorKind::NotFound => {
            ParamError::new(nf.relative.clone(), nf.reason())
        }
        _ => ParamError::new(name, format!("cannot read: {e}")),
    }
}

/// Streams the top-level mapping so that serde_yaml_ng keeps its line numbers and key paths
/// (going through a `Value` would lose them).
struct SectionSeed<'a, T> {
    section: &'a str,
    /// Other top-level keys the file may have (skipped).
    others: &'a [&'a str],
    _t: PhantomData<T>,
}

impl<'de, T: DeserializeOwned + Default> DeserializeSeed<'de> for SectionSeed<'_, T> {
    type Value = T;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<T, D::Error> {
        d.deserialize_any(self)
    }
}

impl<'de, T: DeserializeOwned + Default> Visitor<'de> for SectionSeed<'_, T> {
    type Value = T;

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "a mapping with the single top-level key `{}`",
            self.section
        )
    }

    fn visit_unit<E: de::Error>(self) -> Result<T, E> {
        Ok(T::default()) // an empty file
    }

    fn visit_none<E: de::Error>(self) -> Result<T, E> {
        Ok(T::default())
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<T, A::Error> {
        let mut value = None;
        while let Some(key) = map.next_key::<String>()? {
            if key != self.section {
                if self.others.contains(&key.as_str()) {
                    map.next_value::<de::IgnoredAny>()?;
                    continue;
                }
                let expected: Vec<String> = std::iter::once(self.section)
                    .chain(self.others.iter().copied())
                    .map(|k| format!("`{k}`"))
                    .collect();
                return Err(de::Error::custom(format!(
                    "unknown top-level key `{key}`, expected {}",
                    expected.join(" or ")
                )));
            }
            if value.is_some() {
                return Err(de::Error::custom(format!("duplicate key `{key}`")));
            }
            value = Some(map.next_value::<T>()?);
        }
        Ok(value.unwrap_or_default())
    }
}

/// The paper's four simulated cases (section 4) as presets: I free motion, II a torque at the
/// end effector's joint actuator once the reference passes 36.5° (the paper's case II), III end
/// effectors colliding, IV contact rising and falling; and `II_force`, a force on the end
/// effector itself from when joint 1 has moved 36.5° (our case II before it followed the paper).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Case {
    I,
    II,
    IIForce,
    III,
    IV,
}

impl Case {
    pub const ALL: [Case; 5] = [Case::I, Case::II, Case::IIForce, Case::III, Case::IV];

    pub fn as_str(self) -> &'static str {
        match self {
            Case::I => "I",
            Case::II => "II",
            Case::IIForce => "II_force",
            Case::III => "III",
            Case::IV => "IV",
        }
    }
}

impl fmt::Display for Case {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Case {
    type Err = ParamError;
    /// `I`, `II`, `II_force`, `III`, `IV` (any letter case).
    fn from_str(s: &str) -> Result<Case, ParamError> {
        Case::ALL
            .into_iter()
            .find(|c| c.as_str().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| {
                ParamError::new(
                    "case",
                    format!("must be one of I, II, II_force, III, IV, got '{s}'"),
                )
            })
    }
}

impl<'de> serde::Deserialize<'de> for Case {
    fn deserialize<D: de::Deserializer<'de>>(d: D) -> Result<Case, D::Error> {
        let s = String::deserialize(d)?;
        s.parse()
            .map_err(|e: ParamError| de::Error::custom(e.reason))
    }
}

impl AsRef<str> for Case {
    fn as_ref(&self) -> &str {
        self.as_str()
    }
}

/// `NAME=VALUE` entries (locked joint positions and the like): each a non-empty name and a
/// finite number; an entry that is not is an error naming it.
pub fn parse_name_values<'a>(
    entries: impl IntoIterator<Item = &'a str>,
) -> Result<Vec<(String, f64)>, String> {
    entries
        .into_iter()
        .map(|e| {
            let (n, v) = e
                .split_once('=')
                .filter(|(n, _)| !n.trim().is_empty())
                .ok_or_else(|| format!("'{e}' is not NAME=VALUE"))?;
            let x: f64 = v
                .trim()
                .parse()
                .ok()
                .filter(|x: &f64| x.is_finite())
                .ok_or_else(|| format!("'{e}': '{}' is not a finite number", v.trim()))?;
            Ok((n.trim().to_string(), x))
        })
        .collect()
}

/// A value for every joint: one scalar for all, or a list (one per joint of the model in model
/// order, or one per joint of an arm applied to every arm).
#[derive(Clone, Debug, PartialEq, serde::Deserialize)]
#[serde(untagged)]
pub enum PerJoint {
    Scalar(f64),
    List(Vec<f64>),
}

impl PerJoint {
    pub fn values(&self) -> &[f64] {
        match self {
            PerJoint::Scalar(x) => std::slice::from_ref(x),
            PerJoint::List(v) => v,
        }
    }

    /// Expand to one value per joint, given the joints per arm; `key` names errors.
    pub fn expand(&self, key: &str, arm_nv: &[usize]) -> Result<Vec<f64>, ParamError> {
        let total: usize = arm_nv.iter().sum();
        match self {
            PerJoint::Scalar(x) => Ok(vec![*x; total]),
            PerJoint::List(v) if v.len() == total => Ok(v.clone()),
            PerJoint::List(v) if arm_nv.iter().all(|&n| n == v.len()) => {
                Ok(arm_nv.iter().flat_map(|_| v.iter().copied()).collect())
            }
            PerJoint::List(v) => Err(ParamError::new(
                key,
                format!(
                    "expected a scalar, {total} values (all joints) or {} per arm, got {}",
                    arm_nv.first().copied().unwrap_or(0),
                    v.len()
                ),
            )),
        }
    }
}
