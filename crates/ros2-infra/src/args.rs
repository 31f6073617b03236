//! `--ros-args` parsing and name resolution, following rcl's rules.
//!
//! Supported inside a `--ros-args` section (which ends at `--` or at the end;
//! several sections may appear):
//! - `-p/--param [node:]name:=value` with YAML-typed values,
//! - `--params-file FILE` (ROS 2 YAML layout, `node:`/`/ns/node:`/`/**:` →
//!   `ros__parameters:` → nested keys flattened with `.`),
//! - `-r/--remap [node:]from:=to`, including `__node:=` (alias `__name:=`) and
//!   `__ns:=`,
//! - `--log-level LEVEL` and `--log-level logger:=LEVEL`,
//! - `-e/--enclave X`, `--log-config-file X`, `--log-file-name X` (accepted,
//!   ignored), `--enable/--disable-{rosout,stdout,external-lib}-logs`.
//!
//! Everything outside the sections is left, in order, for the program.
//! Precedence is rcl's: parameter files in the order given, then `-p`
//! (regardless of position) overrides them.
//!
//! Differences from rcl (deliberate, documented): scalar `-p` values
//! `yes/no/on/off` (any case) are booleans like rcl, but inside arrays and
//! files YAML 1.2 rules apply (only `true/false`); arrays mixing integers and
//! doubles become double arrays; an empty array `[]` carries no element type
//! and is accepted for any declared array type (see `params`).

use std::{
    fmt,
    path::{Path, PathBuf},
};

use log::LevelFilter;
use ros2_client::{Name, NodeName, ParameterValue};
use serde_yaml_ng::Value as Yaml;

/// What is wrong with the command line; every variant names the argument.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgsError {
    #[error("ROS argument {flag} needs a value")]
    MissingValue { flag: String },
    #[error("unknown ROS argument '{arg}' (inside --ros-args; put program arguments before --ros-args or after --)")]
    Unknown { arg: String },
    #[error("bad ROS argument {flag} '{arg}': {reason}")]
    Bad {
        flag: String,
        arg: String,
        reason: String,
    },
    #[error("params file '{path}': {reason}")]
    ParamsFile { path: PathBuf, reason: String },
    #[error("params file '{path}', key '{key}': {reason}")]
    ParamsFileKey {
        path: PathBuf,
        key: String,
        reason: String,
    },
    #[error("bad ROS name '{name}': {reason}")]
    Name { name: String, reason: String },
}

/// Where a parameter override came from (for error messages).
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    /// `-p name:=value`.
    CommandLine,
    /// A params file section. `exact` when the section names this node
    /// (e.g. `/ns/node:`) rather than matching it by a wildcard (`/**:`).
    File { path: PathBuf, exact: bool },
}

impl fmt::Display for ParamSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamSource::CommandLine => write!(f, "command line (-p)"),
            ParamSource::File { path, .. } => write!(f, "params file '{}'", path.display()),
        }
    }
}

/// One parameter value given from outside the program.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamOverride {
    pub name: String,
    pub value: ParameterValue,
    pub source: ParamSource,
}

#[derive(Debug, Clone, PartialEq)]
struct ParamArg {
    node: Option<String>,
    name: String,
    value: ParameterValue,
}

#[derive(Debug, Clone, PartialEq)]
struct RemapArg {
    node: Option<String>,
    from: String,
    to: String,
}

/// Parsed command line: program arguments plus the ROS arguments.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RosArgs {
    /// Arguments not inside a `--ros-args` section, in order (no argv\[0\]).
    pub program_args: Vec<String>,
    /// `--log-level LEVEL` (the default level), if given.
    pub log_level: Option<LevelFilter>,
    /// `--log-level name:=LEVEL`, in order.
    pub logger_levels: Vec<(String, LevelFilter)>,
    /// `--enclave`, accepted and ignored (no security here).
    pub enclave: Option<String>,
    /// `--disable-rosout-logs` turns this off.
    pub rosout_logs: bool,
    /// `--disable-stdout-logs` turns this off (we log to stderr, as rcl).
    pub stdout_logs: bool,
    params: Vec<ParamArg>,
    params_files: Vec<PathBuf>,
    remaps: Vec<RemapArg>,
}

const FLAGS_WITH_VALUE_IGNORED: &[&str] = &["--log-config-file", "--log-file-name"];
const FLAGS_IGNORED: &[&str] = &["--enable-external-lib-logs", "--disable-external-lib-logs"];

impl RosArgs {
    /// Parse the process arguments (skipping argv\[0\]).
    pub fn from_env() -> Result<RosArgs, ArgsError> {
        RosArgs::parse(std::env::args().skip(1))
    }

    /// Parse arguments, without argv\[0\].
    pub fn parse<I, S>(args: I) -> Result<RosArgs, ArgsError>
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        let mut out = RosArgs {
            rosout_logs: true,
            stdout_logs: true,
            ..RosArgs::default()
        };
        let mut it = args.into_iter().map(Into::into);
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if !in_ros {
                if arg == "--ros-args" {
                    in_ros = true;
                } else {
                    out.program_args.push(arg);
                }
                continue;
            }
            let mut value_for = |flag: &str| {
                it.next().ok_or_else(|| ArgsError::MissingValue {
                    flag: flag.to_string(),
                })
            };
            match arg.as_str() {
                "--ros-args" => {}
                "--" => in_ros = false,
                "-p" | "--param" => {
                    let v = value_for(&arg)?;
                    out.params.push(parse_param_arg(&arg, &v)?);
                }
                "--params-file" => {
                    let v = value_for(&arg)?;
                    out.params_files.push(PathBuf::from(v));
                }
                "-r" | "--remap" => {
                    let v = value_for(&arg)?;
                    out.remaps.push(parse_remap_arg(&arg, &v)?);
                }
                "--log-level" => {
                    let v = value_for(&arg)?;
                    match v.split_once(":=") {
                        Some((name, level)) => {
                            if let Some(l) = parse_level(&arg, level)? {
                                out.logger_levels.push((name.to_string(), l));
                            }
                        }
                        None => out.log_level = parse_level(&arg, &v)?,
                    }
                }
                "-e" | "--enclave" => out.enclave = Some(value_for(&arg)?),
                "--enable-rosout-logs" => out.rosout_logs = true,
                "--disable-rosout-logs" => out.rosout_logs = false,
                "--enable-stdout-logs" => out.stdout_logs = true,
                "--disable-stdout-logs" => out.stdout_logs = false,
                f if FLAGS_WITH_VALUE_IGNORED.contains(&f) => {
                    value_for(&arg)?;
                }
                f if FLAGS_IGNORED.contains(&f) => {}
                _ => return Err(ArgsError::Unknown { arg }),
            }
        }
        Ok(out)
    }

    /// The `--params-file` paths, in order.
    pub fn params_files(&self) -> &[PathBuf] {
        &self.params_files
    }

    /// Node name and namespace after `__node:=` / `__ns:=`, with the topic
    /// remap rules that apply to this node.
    pub fn resolver(
        &self,
        default_node_name: &str,
        default_namespace: &str,
    ) -> Result<NameResolver, ArgsError> {
        let applies = |node: &Option<String>| match node {
            None => true,
            Some(n) => n == default_node_name,
        };
        let mut node_name = default_node_name.to_string();
        let mut namespace = default_namespace.to_string();
        for r in self.remaps.iter().filter(|r| applies(&r.node)) {
            match r.from.as_str() {
                "__node" | "__name" => node_name = r.to.clone(),
                "__ns" => namespace = r.to.clone(),
                _ => {}
            }
        }
        if !namespace.starts_with('/') {
            namespace.insert(0, '/');
        }
        while namespace.len() > 1 && namespace.ends_with('/') {
            namespace.pop();
        }
        // Let ros2-client validate both, reporting our names.
        NodeName::new(&namespace, &node_name).map_err(|e| ArgsError::Name {
            name: format!("{namespace} {node_name}"),
            reason: e.to_string(),
        })?;
        let mut res = NameResolver {
            node_name,
            namespace,
            remaps: Vec::new(),
        };
        for r in self.remaps.iter().filter(|r| applies(&r.node)) {
            if matches!(r.from.as_str(), "__node" | "__name" | "__ns") {
                continue;
            }
            let from = res.expand(&r.from)?;
            let to = res.expand(&r.to)?;
            res.remaps.push((from, to));
        }
        Ok(res)
    }

    /// Parameter overrides addressed to the node `node_fqn` (e.g. `/ns/node`):
    /// matching sections of the params files in order, then `-p` arguments.
    /// Later entries override earlier ones of the same name.
    pub fn parameter_overrides(&self, node_fqn: &str) -> Result<Vec<ParamOverride>, ArgsError> {
        let mut out: Vec<ParamOverride> = Vec::new();
        let mut push = |o: ParamOverride| {
            out.retain(|p| p.name != o.name);
            out.push(o);
        };
        for path in &self.params_files {
            for o in load_params_file(path, node_fqn)? {
                push(o);
            }
        }
        let base = node_fqn.rsplit('/').next().unwrap_or(node_fqn);
        for p in &self.params {
            if let Some(n) = &p.node {
                if n != base && n != node_fqn {
                    continue;
                }
            }
            push(ParamOverride {
                name: p.name.clone(),
                value: p.value.clone(),
                source: ParamSource::CommandLine,
            });
        }
        Ok(out)
    }
}

impl RosArgs {
    /// The string value given for parameter `name` of node `node_fqn` (the last of the params
    /// files and `-p`, rcl's precedence), for a parameter that decides others' defaults and so
    /// must be known before the node's parameters are declared (the node's own parameter
    /// file). A value of another type is an error naming the parameter.
    pub fn string_override(&self, node_fqn: &str, name: &str) -> Result<Option<String>, String> {
        let ov = self
            .parameter_overrides(node_fqn)
            .map_err(|e| e.to_string())?;
        match ov.iter().rev().find(|o| o.name == name) {
            None => Ok(None),
            Some(ParamOverride {
                value: ParameterValue::String(s),
                ..
            }) => Ok(Some(s.clone())),
            Some(o) => Err(format!(
                "parameter '{name}' from {}: expected a string",
                o.source
            )),
        }
    }
}

fn parse_level(flag: &str, s: &str) -> Result<Option<LevelFilter>, ArgsError> {
    Ok(Some(match s.to_ascii_lowercase().as_str() {
        "debug" => LevelFilter::Debug,
        "info" => LevelFilter::Info,
        "warn" | "warning" => LevelFilter::Warn,
        "error" | "fatal" => LevelFilter::Error,
        "unset" => return Ok(None),
        _ => {
            return Err(ArgsError::Bad {
                flag: flag.to_string(),
                arg: s.to_string(),
                reason: "log level must be one of debug, info, warn, error, fatal, unset".into(),
            })
        }
    }))
}

/// Split `[node:]lhs:=rhs`. The node prefix is what precedes a single ':'.
fn split_assignment<'a>(
    flag: &str,
    arg: &'a str,
) -> Result<(Option<&'a str>, &'a str, &'a str), ArgsError> {
    let (lhs, rhs) = arg.split_once(":=").ok_or_else(|| ArgsError::Bad {
        flag: flag.to_string(),
        arg: arg.to_string(),
        reason: "expected name:=value".into(),
    })?;
    let (node, lhs) = match lhs.split_once(':') {
        Some((n, l)) => (Some(n), l),
        None => (None, lhs),
    };
    if lhs.is_empty() || node == Some("") {
        return Err(ArgsError::Bad {
            flag: flag.to_string(),
            arg: arg.to_string(),
            reason: "empty name".into(),
        });
    }
    Ok((node, lhs, rhs))
}

fn parse_param_arg(flag: &str, arg: &str) -> Result<ParamArg, ArgsError> {
    let (node, name, raw) = split_assignment(flag, arg)?;
    let value = parse_param_value(raw).map_err(|reason| ArgsError::Bad {
        flag: flag.to_string(),
        arg: arg.to_string(),
        reason,
    })?;
    Ok(ParamArg {
        node: node.map(str::to_string),
        name: name.to_string(),
        value,
    })
}

fn parse_remap_arg(flag: &str, arg: &str) -> Result<RemapArg, ArgsError> {
    let (node, from, to) = split_assignment(flag, arg)?;
    if to.is_empty() {
        return Err(ArgsError::Bad {
            flag: flag.to_string(),
            arg: arg.to_string(),
            reason: "empty replacement".into(),
        });
    }
    Ok(RemapArg {
        node: node.map(str::to_string),
        from: from.to_string(),
        to: to.to_string(),
    })
}

/// rcl's boolean words for a scalar `-p` value.
const TRUE_WORDS: &[&str] = &["true", "yes", "on", "y"];
const FALSE_WORDS: &[&str] = &["false", "no", "off", "n"];

/// Parse a `-p` value the way rcl does: as a YAML scalar or flow sequence.
pub fn parse_param_value(raw: &str) -> Result<ParameterValue, String> {
    let t = raw.trim();
    let lower = t.to_ascii_lowercase();
    if TRUE_WORDS.contains(&lower.as_str()) {
        return Ok(ParameterValue::Boolean(true));
    }
    if FALSE_WORDS.contains(&lower.as_str()) {
        return Ok(ParameterValue::Boolean(false));
    }
    if t.is_empty() {
        return Ok(ParameterValue::String(String::new()));
    }
    let y: Yaml = serde_yaml_ng::from_str(raw).map_err(|e| format!("not valid YAML: {e}"))?;
    yaml_to_param(&y)
}

/// Convert a YAML scalar or sequence to a parameter value.
fn yaml_to_param(y: &Yaml) -> Result<ParameterValue, String> {
    Ok(match y {
        Yaml::Bool(b) => ParameterValue::Boolean(*b),
        Yaml::Number(n) => number(n)?,
        Yaml::String(s) => ParameterValue::String(s.clone()),
        Yaml::Sequence(seq) => sequence(seq)?,
        Yaml::Null => return Err("null is not a parameter value".into()),
        Yaml::Mapping(_) => return Err("a mapping is not a parameter value".into()),
        Yaml::Tagged(_) => return Err("YAML tags are not supported".into()),
    })
}

fn number(n: &serde_yaml_ng::Number) -> Result<ParameterValue, String> {
    if let Some(i) = n.as_i64() {
        Ok(ParameterValue::Integer(i))
    } else if n.is_u64() {
        Err(format!("integer {n} does not fit in int64"))
    } else {
        Ok(ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)))
    }
}

fn sequence(seq: &[Yaml]) -> Result<ParameterValue, String> {
    // Empty: no element type; `params` accepts it for any array type.
    if seq.is_empty() {
        return Ok(ParameterValue::StringArray(Vec::new()));
    }
    if seq.iter().all(|v| matches!(v, Yaml::Bool(_))) {
        return Ok(ParameterValue::BooleanArray(
            seq.iter().filter_map(Yaml::as_bool).collect(),
        ));
    }
    if seq.iter().all(|v| matches!(v, Yaml::String(_))) {
        return Ok(ParameterValue::StringArray(
            seq.iter()
                .filter_map(|v| v.as_str().map(str::to_string))
                .collect(),
        ));
    }
    if seq.iter().all(|v| matches!(v, Yaml::Number(_))) {
        let nums: Vec<ParameterValue> = seq
            .iter()
            .map(|v| match v {
                Yaml::Number(n) => number(n),
                _ => unreachable!("checked above"),
            })
            .collect::<Result<_, _>>()?;
        if nums.iter().all(|v| matches!(v, ParameterValue::Integer(_))) {
            return Ok(ParameterValue::IntegerArray(
                nums.iter()
                    .map(|v| match v {
                        ParameterValue::Integer(i) => *i,
                        _ => 0,
                    })
                    .collect(),
            ));
        }
        return Ok(ParameterValue::DoubleArray(
            nums.iter()
                .map(|v| match v {
                    ParameterValue::Integer(i) => *i as f64,
                    ParameterValue::Double(d) => *d,
                    _ => f64::NAN,
                })
                .collect(),
        ));
    }
    Err("array elements must all be of one type (bool, number or string)".into())
}

/// Read one params file and return the overrides for node `node_fqn`.
fn load_params_file(path: &Path, node_fqn: &str) -> Result<Vec<ParamOverride>, ArgsError> {
    let file_err = |reason: String| ArgsError::ParamsFile {
        path: path.to_path_buf(),
        reason,
    };
    let text = std::fs::read_to_string(path).map_err(|e| file_err(format!("cannot read: {e}")))?;
    let root: Yaml =
        serde_yaml_ng::from_str(&text).map_err(|e| file_err(format!("not valid YAML: {e}")))?;
    let mut out = Vec::new();
    match &root {
        Yaml::Null => {} // empty file
        Yaml::Mapping(_) => walk_nodes(path, &root, &mut Vec::new(), node_fqn, &mut out)?,
        _ => return Err(file_err("top level must be a mapping of node names".into())),
    }
    Ok(out)
}

fn key_str(path: &Path, k: &Yaml, at: &str) -> Result<String, ArgsError> {
    match k {
        Yaml::String(s) => Ok(s.clone()),
        Yaml::Number(n) => Ok(n.to_string()),
        Yaml::Bool(b) => Ok(b.to_string()),
        _ => Err(ArgsError::ParamsFileKey {
            path: path.to_path_buf(),
            key: at.to_string(),
            reason: "keys must be strings".into(),
        }),
    }
}

/// Descend node-name keys (`/ns:` → `node:` nests like `/ns/node:`) until a
/// `ros__parameters` key is found.
fn walk_nodes(
    path: &Path,
    v: &Yaml,
    node_keys: &mut Vec<String>,
    node_fqn: &str,
    out: &mut Vec<ParamOverride>,
) -> Result<(), ArgsError> {
    let at = node_keys.join("/");
    let Yaml::Mapping(m) = v else {
        return Err(ArgsError::ParamsFileKey {
            path: path.to_path_buf(),
            key: at,
            reason: "expected a mapping with a 'ros__parameters' key".into(),
        });
    };
    for (k, child) in m {
        let key = key_str(path, k, &at)?;
        if key == "ros__parameters" {
            let pattern = node_pattern(node_keys);
            let Some(exact) = node_matches(&pattern, node_fqn) else {
                continue;
            };
            let source = ParamSource::File {
                path: path.to_path_buf(),
                exact,
            };
            match child {
                Yaml::Mapping(_) => flatten(path, child, "", &source, out)?,
                Yaml::Null => {}
                _ => {
                    return Err(ArgsError::ParamsFileKey {
                        path: path.to_path_buf(),
                        key: format!("{pattern}/ros__parameters"),
                        reason: "must be a mapping of parameter names".into(),
                    })
                }
            }
        } else {
            node_keys.push(key);
            walk_nodes(path, child, node_keys, node_fqn, out)?;
            node_keys.pop();
        }
    }
    Ok(())
}

fn flatten(
    path: &Path,
    v: &Yaml,
    prefix: &str,
    source: &ParamSource,
    out: &mut Vec<ParamOverride>,
) -> Result<(), ArgsError> {
    match v {
        Yaml::Mapping(m) => {
            for (k, child) in m {
                let key = key_str(path, k, prefix)?;
                let name = if prefix.is_empty() {
                    key
                } else {
                    format!("{prefix}.{key}")
                };
                flatten(path, child, &name, source, out)?;
            }
            Ok(())
        }
        leaf => {
            let value = yaml_to_param(leaf).map_err(|reason| ArgsError::ParamsFileKey {
                path: path.to_path_buf(),
                key: prefix.to_string(),
                reason,
            })?;
            out.retain(|p| p.name != prefix);
            out.push(ParamOverride {
                name: prefix.to_string(),
                value,
                source: source.clone(),
            });
            Ok(())
        }
    }
}

/// Join nested node keys into an absolute pattern like `/ns/node` or `/**`.
fn node_pattern(keys: &[String]) -> String {
    let tokens: Vec<&str> = keys
        .iter()
        .flat_map(|k| k.split('/'))
        .filter(|t| !t.is_empty())
        .collect();
    format!("/{}", tokens.join("/"))
}

/// Does a params-file node pattern address this node? `Some(exact)` if so.
/// `*` matches one name token (or part of one), `**` any number of tokens.
fn node_matches(pattern: &str, node_fqn: &str) -> Option<bool> {
    let p: Vec<&str> = pattern.split('/').filter(|t| !t.is_empty()).collect();
    let n: Vec<&str> = node_fqn.split('/').filter(|t| !t.is_empty()).collect();
    let exact = !pattern.contains('*');
    match_tokens(&p, &n).then_some(exact)
}

fn match_tokens(p: &[&str], n: &[&str]) -> bool {
    match p.first() {
        None => n.is_empty(),
        Some(&"**") => (0..=n.len()).any(|k| match_tokens(&p[1..], &n[k..])),
        Some(tok) => !n.is_empty() && glob(tok, n[0]) && match_tokens(&p[1..], &n[1..]),
    }
}

/// Glob within one token: `*` matches any run of characters.
fn glob(p: &str, s: &str) -> bool {
    match p.split_once('*') {
        None => p == s,
        Some((head, rest)) => {
            let Some(s) = s.strip_prefix(head) else {
                return false;
            };
            (0..=s.len()).any(|i| s.is_char_boundary(i) && glob(rest, &s[i..]))
        }
    }
}

/// Node identity and topic-name resolution after remapping.
#[derive(Debug, Clone, PartialEq)]
pub struct NameResolver {
    node_name: String,
    namespace: String,
    /// (from, to), both fully qualified; first match wins, as in rcl.
    remaps: Vec<(String, String)>,
}

impl NameResolver {
    /// A resolver without remaps (tests, tools).
    pub fn new(node_name: &str, namespace: &str) -> Result<NameResolver, ArgsError> {
        RosArgs::default().resolver(node_name, namespace)
    }

    pub fn node_name(&self) -> &str {
        &self.node_name
    }

    /// Absolute namespace, `/` or `/a/b` (no trailing slash).
    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    /// `/ns/node`.
    pub fn fully_qualified_node_name(&self) -> String {
        if self.namespace == "/" {
            format!("/{}", self.node_name)
        } else {
            format!("{}/{}", self.namespace, self.node_name)
        }
    }

    /// The `ros2-client` node name (validated when the resolver was built).
    pub fn ros_node_name(&self) -> Result<NodeName, ArgsError> {
        NodeName::new(&self.namespace, &self.node_name).map_err(|e| ArgsError::Name {
            name: self.fully_qualified_node_name(),
            reason: e.to_string(),
        })
    }

    /// Expand `~`, `{node}`, `{ns}` and make absolute, then validate.
    fn expand(&self, name: &str) -> Result<String, ArgsError> {
        let bad = |reason: &str| ArgsError::Name {
            name: name.to_string(),
            reason: reason.to_string(),
        };
        let ns_prefix = if self.namespace == "/" {
            ""
        } else {
            self.namespace.as_str()
        };
        let subst = name
            .replace("{node}", &self.node_name)
            .replace("{ns}", ns_prefix)
            .replace("{namespace}", ns_prefix);
        let full = if subst == "~" {
            self.fully_qualified_node_name()
        } else if let Some(rest) = subst.strip_prefix("~/") {
            format!("{}/{rest}", self.fully_qualified_node_name())
        } else if subst.starts_with('~') {
            return Err(bad("'~' must be followed by '/'"));
        } else if subst.starts_with('/') {
            subst
        } else {
            format!("{ns_prefix}/{subst}")
        };
        if full.len() > 1 && full.ends_with('/') {
            return Err(bad("must not end with '/'"));
        }
        Name::parse(&full).map_err(|e| bad(&e.to_string()))?;
        Ok(full)
    }

    /// Fully qualified topic (or service) name for `name` (relative, absolute
    /// or `~/private`), after this node's remap rules.
    pub fn resolve_topic(&self, name: &str) -> Result<String, ArgsError> {
        let full = self.expand(name)?;
        Ok(self
            .remaps
            .iter()
            .find(|(from, _)| *from == full)
            .map(|(_, to)| to.clone())
            .unwrap_or(full))
    }

    /// [`Self::resolve_topic`] as the absolute `ros2-client` [`Name`] that
    /// `Node::create_topic` takes. Always absolute: ros2-client prefixes a
    /// relative name with the namespace itself and gets `rt//x` for the root
    /// namespace, and it does not apply remaps.
    pub fn topic_name(&self, name: &str) -> Result<Name, ArgsError> {
        let full = self.resolve_topic(name)?;
        Name::parse(&full).map_err(|e| ArgsError::Name {
            name: full.clone(),
            reason: e.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn parse(args: &[&str]) -> RosArgs {
        RosArgs::parse(args.iter().copied()).unwrap()
    }

    #[test]
    fn program_args_are_left() {
        let a = parse(&[
            "x",
            "--ros-args",
            "-p",
            "a:=1",
            "--",
            "y",
            "--ros-args",
            "-r",
            "a:=b",
        ]);
        assert_eq!(a.program_args, vec!["x", "y"]);
        assert_eq!(a.params.len(), 1);
        assert_eq!(a.remaps.len(), 1);
        let a = parse(&["--flag"]);
        assert_eq!(a.program_args, vec!["--flag"]);
    }

    #[test]
    fn param_values_are_yaml_typed() {
        use ParameterValue::*;
        let v = |s: &str| parse_param_value(s).unwrap();
        assert_eq!(v("1"), Integer(1));
        assert_eq!(v("-2"), Integer(-2));
        assert_eq!(v("1.5"), Double(1.5));
        assert_eq!(v("1e3"), Double(1000.0));
        assert_eq!(v("true"), Boolean(true));
        assert_eq!(v("False"), Boolean(false));
        assert_eq!(v("yes"), Boolean(true));
        assert_eq!(v("'true'"), String("true".into()));
        assert_eq!(v("hello"), String("hello".into()));
        assert_eq!(v(""), String("".into()));
        assert_eq!(v("[1, 2]"), IntegerArray(vec![1, 2]));
        assert_eq!(v("[1, 2.5]"), DoubleArray(vec![1.0, 2.5]));
        assert_eq!(v("[true, false]"), BooleanArray(vec![true, false]));
        assert_eq!(v("[a, 'b']"), StringArray(vec!["a".into(), "b".into()]));
        assert_eq!(v("[]"), StringArray(vec![]));
        assert!(parse_param_value("[1, a]").is_err());
        assert!(parse_param_value("{a: 1}").is_err());
        assert!(parse_param_value("[[1]]").is_err());
        assert!(parse_param_value("99999999999999999999").is_err());
    }

    #[test]
    fn errors_name_the_argument() {
        let e = RosArgs::parse(["--ros-args", "-p"]).unwrap_err();
        assert_eq!(e, ArgsError::MissingValue { flag: "-p".into() });
        let e = RosArgs::parse(["--ros-args", "-p", "novalue"]).unwrap_err();
        assert!(e.to_string().contains("novalue"), "{e}");
        let e = RosArgs::parse(["--ros-args", "--bogus"]).unwrap_err();
        assert!(e.to_string().contains("--bogus"), "{e}");
        let e = RosArgs::parse(["--ros-args", "--log-level", "loud"]).unwrap_err();
        assert!(e.to_string().contains("loud"), "{e}");
        let e = RosArgs::parse(["--ros-args", "-p", "x:=[1, a]"]).unwrap_err();
        assert!(e.to_string().contains("x:=[1, a]"), "{e}");
    }

    #[test]
    fn log_levels_and_ignored_flags() {
        let a = parse(&[
            "--ros-args",
            "--log-level",
            "DEBUG",
            "--log-level",
            "rustdds:=warn",
            "--enclave",
            "/e",
            "-e",
            "/f",
            "--disable-rosout-logs",
            "--log-file-name",
            "x",
        ]);
        assert_eq!(a.log_level, Some(LevelFilter::Debug));
        assert_eq!(
            a.logger_levels,
            vec![("rustdds".to_string(), LevelFilter::Warn)]
        );
        assert_eq!(a.enclave.as_deref(), Some("/f"));
        assert!(!a.rosout_logs);
    }

    #[test]
    fn node_and_namespace_remap() {
        let a = parse(&["--ros-args", "-r", "__node:=ctl", "-r", "__ns:=/robot1/"]);
        let r = a.resolver("controller", "/").unwrap();
        assert_eq!(r.fully_qualified_node_name(), "/robot1/ctl");
        assert_eq!(
            r.ros_node_name().unwrap().fully_qualified_name(),
            "/robot1/ctl"
        );
        // Node-specific rule for another node does not apply.
        let a = parse(&["--ros-args", "-r", "sim:__node:=x"]);
        assert_eq!(
            a.resolver("controller", "/").unwrap().node_name(),
            "controller"
        );
        let a = parse(&["--ros-args", "-r", "__ns:=relative"]);
        assert_eq!(a.resolver("n", "/").unwrap().namespace(), "/relative");
        let a = parse(&["--ros-args", "-r", "__node:=bad-name"]);
        assert!(a
            .resolver("n", "/")
            .unwrap_err()
            .to_string()
            .contains("bad-name"));
    }

    #[test]
    fn topic_resolution_and_remaps() {
        let r = NameResolver::new("ctl", "/").unwrap();
        assert_eq!(r.resolve_topic("joint_states").unwrap(), "/joint_states");
        assert_eq!(
            r.resolve_topic("left_arm/reaction_wrench").unwrap(),
            "/left_arm/reaction_wrench"
        );
        assert_eq!(r.resolve_topic("/clock").unwrap(), "/clock");
        assert_eq!(r.resolve_topic("~/debug").unwrap(), "/ctl/debug");
        assert!(r.resolve_topic("bad//name").is_err());
        assert!(r.resolve_topic("9lives").is_err());
        assert!(r.resolve_topic("trailing/").is_err());

        let a = parse(&[
            "--ros-args",
            "-r",
            "__ns:=/r1",
            "-r",
            "joint_states:=/sim/joint_states",
            "-r",
            "/clock:=sim_clock",
            "-r",
            "other:effort:=x",
        ]);
        let r = a.resolver("ctl", "/").unwrap();
        assert_eq!(
            r.resolve_topic("joint_states").unwrap(),
            "/sim/joint_states"
        );
        assert_eq!(
            r.resolve_topic("/r1/joint_states").unwrap(),
            "/sim/joint_states"
        );
        assert_eq!(r.resolve_topic("/clock").unwrap(), "/r1/sim_clock");
        assert_eq!(r.resolve_topic("effort").unwrap(), "/r1/effort");
        assert_eq!(r.resolve_topic("{node}/x").unwrap(), "/r1/ctl/x");
        assert_eq!(
            r.topic_name("joint_effort").unwrap().to_string(),
            "/r1/joint_effort"
        );
        assert!(r.topic_name("joint_effort").unwrap().is_absolute());
    }

    fn write_yaml(text: &str) -> tempfile_lite::TempFile {
        let f = tempfile_lite::TempFile::new("params.yaml");
        std::fs::File::create(&f.path)
            .unwrap()
            .write_all(text.as_bytes())
            .unwrap();
        f
    }

    #[test]
    fn params_file_layouts_and_precedence() {
        let f = write_yaml(
            "/**:\n  ros__parameters:\n    use_sim_time: true\n    gain: 1.0\n\
             controller:\n  ros__parameters:\n    gain: 2.0\n    spo:\n      rho: [1, 2, 3]\n      name: x\n\
             /robot1:\n  controller:\n    ros__parameters:\n      gain: 3.0\n\
             other:\n  ros__parameters:\n    gain: 9.0\n",
        );
        let p = f.path.to_str().unwrap().to_string();
        let a = parse(&[
            "--ros-args",
            "-p",
            "gain:=5.0",
            "--params-file",
            &p,
            "-p",
            "sim:gain:=7.0",
        ]);
        let o = a.parameter_overrides("/controller").unwrap();
        let get = |n: &str| o.iter().find(|x| x.name == n).cloned().unwrap();
        // -p wins over the file whatever the order; node-specific -p for another node ignored.
        assert_eq!(get("gain").value, ParameterValue::Double(5.0));
        assert_eq!(get("gain").source, ParamSource::CommandLine);
        assert_eq!(get("use_sim_time").value, ParameterValue::Boolean(true));
        assert_eq!(
            get("use_sim_time").source,
            ParamSource::File {
                path: f.path.clone(),
                exact: false
            }
        );
        assert_eq!(
            get("spo.rho").value,
            ParameterValue::IntegerArray(vec![1, 2, 3])
        );
        assert_eq!(
            get("spo.name").source,
            ParamSource::File {
                path: f.path.clone(),
                exact: true
            }
        );

        let a = parse(&["--ros-args", "--params-file", &p]);
        let o = a.parameter_overrides("/robot1/controller").unwrap();
        let gain = o.iter().find(|x| x.name == "gain").unwrap();
        assert_eq!(gain.value, ParameterValue::Double(3.0));
        // "controller:" addresses the root namespace only.
        assert!(o.iter().all(|x| x.name != "spo.rho"));
    }

    #[test]
    fn params_file_errors_name_file_and_key() {
        let a = parse(&["--ros-args", "--params-file", "/nonexistent/p.yaml"]);
        let e = a.parameter_overrides("/n").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/p.yaml"), "{e}");
        let f = write_yaml("n:\n  ros__parameters:\n    a:\n      b: [1, x]\n");
        let a = parse(&["--ros-args", "--params-file", f.path.to_str().unwrap()]);
        let e = a.parameter_overrides("/n").unwrap_err();
        assert!(
            matches!(&e, ArgsError::ParamsFileKey { key, .. } if key == "a.b"),
            "{e}"
        );
        let f = write_yaml("n:\n  gain: 1\n");
        let a = parse(&["--ros-args", "--params-file", f.path.to_str().unwrap()]);
        assert!(a.parameter_overrides("/n").is_err());
        let f = write_yaml("[1, 2]");
        let a = parse(&["--ros-args", "--params-file", f.path.to_str().unwrap()]);
        assert!(a.parameter_overrides("/n").is_err());
    }

    #[test]
    fn wildcards() {
        assert_eq!(node_matches("/**", "/a/b"), Some(false));
        assert_eq!(node_matches("/a/b", "/a/b"), Some(true));
        assert_eq!(node_matches("/*/b", "/a/b"), Some(false));
        assert_eq!(node_matches("/*/b", "/b"), None);
        assert_eq!(node_matches("/**/b", "/b"), Some(false));
        assert_eq!(node_matches("/con*", "/controller"), Some(false));
        assert_eq!(node_matches("/b", "/a/b"), None);
    }

    /// Minimal temp file helper (no extra dev-dependency).
    mod tempfile_lite {
        use std::path::PathBuf;
        use std::sync::atomic::{AtomicUsize, Ordering};

        pub struct TempFile {
            pub path: PathBuf,
        }
        impl TempFile {
            pub fn new(name: &str) -> TempFile {
                static N: AtomicUsize = AtomicUsize::new(0);
                let dir = std::env::temp_dir().join(format!(
                    "smcspo-args-{}-{}",
                    std::process::id(),
                    N.fetch_add(1, Ordering::Relaxed)
                ));
                std::fs::create_dir_all(&dir).unwrap();
                TempFile {
                    path: dir.join(name),
                }
            }
        }
        impl Drop for TempFile {
            fn drop(&mut self) {
                if let Some(d) = self.path.parent() {
                    let _ = std::fs::remove_dir_all(d);
                }
            }
        }
    }
}
