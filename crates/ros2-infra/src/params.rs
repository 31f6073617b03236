//! Typed parameter declarations, startup validation and live changes.
//!
//! How `ros2-client` 0.12 serves parameters (read from its source, checked
//! against rclpy in `tests/ros2`):
//! - `NodeOptions::declare_parameter(name, value)` seeds a store that the six
//!   `rcl_interfaces` services (`~/list_parameters`, `~/get_parameters`,
//!   `~/set_parameters`, ...) read and write; they run inside the node's
//!   `Spinner`, so parameters are served only while it spins.
//! - `use_sim_time` is always present (Boolean, default false) and handled by
//!   the store itself: our validator is never called for it.
//! - Setting an undeclared name or changing a value's type is refused by the
//!   store before our validator runs. Setting `NOT_SET` would delete the
//!   parameter, so the validator here refuses it.
//! - The validator and set action are also called once per *declared* value
//!   when the node is built, so they must accept the startup values: the
//!   hooks here only enforce live rules after [`LiveParams::arm`].
//! - `describe_parameters` answers a generic descriptor (no description, no
//!   read-only flag, no ranges): descriptions here are for our own error
//!   messages and `--help`-like output, not visible through `ros2 param describe`.

use std::{
    collections::BTreeMap,
    fmt,
    sync::{
        atomic::{AtomicBool, AtomicU64, Ordering},
        Arc, Mutex,
    },
};

use ros2_client::{NodeOptions, ParameterValue};

use super::args::{ParamOverride, ParamSource};

/// The type of a declared parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    Bool,
    Integer,
    Double,
    String,
    BoolArray,
    IntegerArray,
    DoubleArray,
    StringArray,
}

impl ParamType {
    /// Type of a value, `None` for `NotSet` and byte arrays (not used here).
    pub fn of(v: &ParameterValue) -> Option<ParamType> {
        Some(match v {
            ParameterValue::Boolean(_) => ParamType::Bool,
            ParameterValue::Integer(_) => ParamType::Integer,
            ParameterValue::Double(_) => ParamType::Double,
            ParameterValue::String(_) => ParamType::String,
            ParameterValue::BooleanArray(_) => ParamType::BoolArray,
            ParameterValue::IntegerArray(_) => ParamType::IntegerArray,
            ParameterValue::DoubleArray(_) => ParamType::DoubleArray,
            ParameterValue::StringArray(_) => ParamType::StringArray,
            ParameterValue::NotSet | ParameterValue::ByteArray(_) => return None,
        })
    }

    fn is_array(self) -> bool {
        matches!(
            self,
            ParamType::BoolArray
                | ParamType::IntegerArray
                | ParamType::DoubleArray
                | ParamType::StringArray
        )
    }
}

impl fmt::Display for ParamType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // The names `ros2 param` prints.
        f.write_str(match self {
            ParamType::Bool => "boolean",
            ParamType::Integer => "integer",
            ParamType::Double => "double",
            ParamType::String => "string",
            ParamType::BoolArray => "boolean array",
            ParamType::IntegerArray => "integer array",
            ParamType::DoubleArray => "double array",
            ParamType::StringArray => "string array",
        })
    }
}

fn type_name(v: &ParameterValue) -> String {
    match ParamType::of(v) {
        Some(t) => t.to_string(),
        None if matches!(v, ParameterValue::NotSet) => "not set".into(),
        None => "byte array".into(),
    }
}

/// Inclusive numeric bounds; for arrays they apply to every element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    Integer { min: i64, max: i64 },
    Double { min: f64, max: f64 },
}

impl fmt::Display for Range {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Range::Integer { min, max } => write!(f, "[{min}, {max}]"),
            Range::Double { min, max } => write!(f, "[{min}, {max}]"),
        }
    }
}

/// One declared parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    pub name: String,
    pub ty: ParamType,
    pub default: ParameterValue,
    pub description: String,
    /// Never changes after startup (not even by the services).
    pub read_only: bool,
    /// May be changed while running through the parameter services.
    /// Parameters that are neither read-only nor live are startup-only:
    /// settable by `-p` / params file, refused live with a reason.
    pub live: bool,
    pub range: Option<Range>,
}

/// Parameter problems; every variant names the parameter (and the source).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("unknown parameter '{name}' from {origin}")]
    Unknown { name: String, origin: ParamSource },
    #[error("parameter '{name}' from {origin}: expected {expected}, got {got}")]
    WrongType {
        name: String,
        expected: ParamType,
        got: String,
        origin: ParamSource,
    },
    #[error("parameter '{name}' from {origin}: value {value} is outside {range}")]
    OutOfRange {
        name: String,
        value: String,
        range: Range,
        origin: ParamSource,
    },
    #[error("parameter '{name}' declared twice")]
    Duplicate { name: String },
    #[error("parameter '{name}': default value is {got}, declared {expected}")]
    BadDefault {
        name: String,
        expected: ParamType,
        got: String,
    },
    #[error("parameter '{name}' is not declared")]
    NotDeclared { name: String },
    #[error("parameter '{name}' is {got}, asked as {expected}")]
    Access {
        name: String,
        expected: ParamType,
        got: String,
    },
}

/// Built-in parameter present on every node.
pub const USE_SIM_TIME: &str = "use_sim_time";

/// The parameter declarations of a node (builder style).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamDecls {
    specs: Vec<ParamSpec>,
    duplicates: Vec<String>,
}

impl Default for ParamDecls {
    fn default() -> Self {
        Self::new()
    }
}

impl ParamDecls {
    /// Declarations holding only `use_sim_time` (as every ROS node has).
    pub fn new() -> Self {
        ParamDecls {
            specs: vec![ParamSpec {
                name: USE_SIM_TIME.into(),
                ty: ParamType::Bool,
                default: ParameterValue::Boolean(false),
                description: "use /clock instead of the system clock".into(),
                read_only: false,
                live: true,
                range: None,
            }],
            duplicates: Vec::new(),
        }
    }

    /// Declare a parameter. Redeclaring `use_sim_time` replaces the built-in
    /// entry; any other duplicate is reported by [`Self::resolve`].
    pub fn declare(mut self, spec: ParamSpec) -> Self {
        if let Some(i) = self.specs.iter().position(|s| s.name == spec.name) {
            if spec.name == USE_SIM_TIME {
                self.specs[i] = spec;
            } else {
                self.duplicates.push(spec.name);
            }
        } else {
            self.specs.push(spec);
        }
        self
    }

    fn simple(self, name: &str, default: ParameterValue, description: &str) -> Self {
        let ty = ParamType::of(&default).unwrap_or(ParamType::String);
        self.declare(ParamSpec {
            name: name.into(),
            ty,
            default,
            description: description.into(),
            read_only: false,
            live: false,
            range: None,
        })
    }

    pub fn bool(self, name: &str, default: bool, description: &str) -> Self {
        self.simple(name, ParameterValue::Boolean(default), description)
    }
    pub fn int(self, name: &str, default: i64, description: &str) -> Self {
        self.simple(name, ParameterValue::Integer(default), description)
    }
    pub fn double(self, name: &str, default: f64, description: &str) -> Self {
        self.simple(name, ParameterValue::Double(default), description)
    }
    pub fn string(self, name: &str, default: &str, description: &str) -> Self {
        self.simple(name, ParameterValue::String(default.into()), description)
    }
    pub fn double_array(self, name: &str, default: &[f64], description: &str) -> Self {
        self.simple(
            name,
            ParameterValue::DoubleArray(default.to_vec()),
            description,
        )
    }
    pub fn int_array(self, name: &str, default: &[i64], description: &str) -> Self {
        self.simple(
            name,
            ParameterValue::IntegerArray(default.to_vec()),
            description,
        )
    }
    pub fn string_array(self, name: &str, default: &[&str], description: &str) -> Self {
        let v = default.iter().map(|s| s.to_string()).collect();
        self.simple(name, ParameterValue::StringArray(v), description)
    }

    fn last_mut(&mut self) -> Option<&mut ParamSpec> {
        self.specs.last_mut()
    }

    /// Mark the last declared parameter read-only.
    pub fn read_only(mut self) -> Self {
        if let Some(s) = self.last_mut() {
            s.read_only = true;
            s.live = false;
        }
        self
    }
    /// Mark the last declared parameter changeable while running.
    pub fn live(mut self) -> Self {
        if let Some(s) = self.last_mut() {
            s.live = true;
            s.read_only = false;
        }
        self
    }
    /// Bound the last declared parameter (integer or integer array).
    pub fn range_i64(mut self, min: i64, max: i64) -> Self {
        if let Some(s) = self.last_mut() {
            s.range = Some(Range::Integer { min, max });
        }
        self
    }
    /// Bound the last declared parameter (double or double array).
    pub fn range_f64(mut self, min: f64, max: f64) -> Self {
        if let Some(s) = self.last_mut() {
            s.range = Some(Range::Double { min, max });
        }
        self
    }

    pub fn specs(&self) -> &[ParamSpec] {
        &self.specs
    }

    pub fn spec(&self, name: &str) -> Option<&ParamSpec> {
        self.specs.iter().find(|s| s.name == name)
    }

    /// Check a value against a declaration, converting where the intent is
    /// unambiguous: an integer for a double (rclcpp would refuse `-p gain:=1`
    /// for a double; that trap is not worth keeping), an integer array for a
    /// double array, and an empty array for any array type.
    pub fn check(
        &self,
        name: &str,
        value: ParameterValue,
        source: &ParamSource,
    ) -> Result<ParameterValue, ParamError> {
        let spec = self.spec(name).ok_or_else(|| ParamError::Unknown {
            name: name.into(),
            origin: source.clone(),
        })?;
        let value = coerce(spec.ty, value).map_err(|got| ParamError::WrongType {
            name: name.into(),
            expected: spec.ty,
            got,
            origin: source.clone(),
        })?;
        if let Some(range) = spec.range {
            if let Some(bad) = out_of_range(&value, range) {
                return Err(ParamError::OutOfRange {
                    name: name.into(),
                    value: bad,
                    range,
                    origin: source.clone(),
                });
            }
        }
        Ok(value)
    }

    /// Startup values: defaults, then the overrides in order. Unknown names
    /// are errors when they come from `-p` or from a params-file section
    /// naming this node; from a wildcard section (`/**:`), shared by several
    /// nodes, they are skipped with a warning.
    pub fn resolve(&self, overrides: &[ParamOverride]) -> Result<ParamValues, ParamError> {
        if let Some(name) = self.duplicates.first() {
            return Err(ParamError::Duplicate { name: name.clone() });
        }
        let mut values = BTreeMap::new();
        for s in &self.specs {
            if ParamType::of(&s.default) != Some(s.ty) {
                return Err(ParamError::BadDefault {
                    name: s.name.clone(),
                    expected: s.ty,
                    got: type_name(&s.default),
                });
            }
            let v = self.check(&s.name, s.default.clone(), &ParamSource::CommandLine);
            // A default outside its own range is a declaration bug; report it as such.
            let v = v.map_err(|_| ParamError::BadDefault {
                name: s.name.clone(),
                expected: s.ty,
                got: format!("outside its range ({})", format_value(&s.default)),
            })?;
            values.insert(s.name.clone(), v);
        }
        for o in overrides {
            if self.spec(&o.name).is_none() {
                if let ParamSource::File { exact: false, path } = &o.source {
                    log::warn!(
                        "ignoring parameter '{}' from wildcard section of '{}': not declared by this node",
                        o.name,
                        path.display()
                    );
                    continue;
                }
            }
            let v = self.check(&o.name, o.value.clone(), &o.source)?;
            values.insert(o.name.clone(), v);
        }
        Ok(ParamValues { values })
    }

    /// `NodeOptions` declaring every parameter with its startup value, and
    /// the validator / set action that enforce the live rules and keep
    /// [`LiveParams`] current. `hook` may refuse a live change with a reason
    /// (e.g. cross-parameter checks); it runs after the rules here.
    pub fn node_options(
        &self,
        values: &ParamValues,
        hook: Option<Box<LiveHook>>,
    ) -> (NodeOptions, LiveParams) {
        let live = LiveParams {
            inner: Arc::new(LiveInner {
                values: Mutex::new(values.values.clone()),
                generation: AtomicU64::new(0),
                armed: AtomicBool::new(false),
            }),
        };
        let mut opts = NodeOptions::new()
            .enable_rosout(true)
            .start_parameter_services(true);
        for (name, v) in &values.values {
            opts = opts.declare_parameter(name, v.clone());
        }
        let rules = LiveRules {
            decls: self.clone(),
            live: live.clone(),
            hook,
        };
        let validator = move |name: &str, value: &ParameterValue| rules.validate(name, value);
        let live_a = live.clone();
        let set_action = move |name: &str, value: &ParameterValue| {
            live_a.store(name, value.clone());
            Ok(())
        };
        opts = opts
            .parameter_validator(Box::new(validator))
            .parameter_set_action(Box::new(set_action));
        (opts, live)
    }
}

/// Extra check on a live change: `Err(reason)` refuses it.
pub type LiveHook = dyn Fn(&str, &ParameterValue) -> Result<(), String> + Send + Sync;

/// The rules behind the parameter validator given to ros2-client.
struct LiveRules {
    decls: ParamDecls,
    live: LiveParams,
    hook: Option<Box<LiveHook>>,
}

impl LiveRules {
    fn validate(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        if !self.live.is_armed() {
            return Ok(()); // startup values: already checked by resolve()
        }
        let Some(spec) = self.decls.spec(name) else {
            return Err(format!("parameter '{name}' is not declared"));
        };
        if spec.read_only {
            return Err(format!("parameter '{name}' is read-only"));
        }
        if !spec.live {
            return Err(format!(
                "parameter '{name}' can only be set at startup (--ros-args -p or a params file)"
            ));
        }
        if matches!(value, ParameterValue::NotSet) {
            return Err(format!("parameter '{name}' cannot be unset"));
        }
        let checked = self
            .decls
            .check(name, value.clone(), &ParamSource::CommandLine)
            .map_err(|e| match e {
                ParamError::OutOfRange { value, range, .. } => {
                    format!("parameter '{name}': value {value} is outside {range}")
                }
                ParamError::WrongType { expected, got, .. } => {
                    format!("parameter '{name}': expected {expected}, got {got}")
                }
                other => other.to_string(),
            })?;
        match &self.hook {
            Some(h) => h(name, &checked),
            None => Ok(()),
        }
    }
}

fn coerce(ty: ParamType, v: ParameterValue) -> Result<ParameterValue, String> {
    use ParameterValue as V;
    let got = ParamType::of(&v);
    if got == Some(ty) {
        return Ok(v);
    }
    Ok(match (ty, v) {
        (ParamType::Double, V::Integer(i)) => V::Double(i as f64),
        (ParamType::DoubleArray, V::IntegerArray(a)) => {
            V::DoubleArray(a.into_iter().map(|i| i as f64).collect())
        }
        (t, V::StringArray(a)) if a.is_empty() && t.is_array() => match t {
            ParamType::BoolArray => V::BooleanArray(vec![]),
            ParamType::IntegerArray => V::IntegerArray(vec![]),
            ParamType::DoubleArray => V::DoubleArray(vec![]),
            _ => V::StringArray(vec![]),
        },
        (_, other) => return Err(type_name(&other)),
    })
}

fn out_of_range(v: &ParameterValue, r: Range) -> Option<String> {
    let bad_i = |i: i64| match r {
        Range::Integer { min, max } => !(min..=max).contains(&i),
        Range::Double { min, max } => !(min..=max).contains(&(i as f64)),
    };
    let bad_f = |d: f64| match r {
        Range::Integer { min, max } => !(min as f64..=max as f64).contains(&d),
        Range::Double { min, max } => !(min..=max).contains(&d), // NaN is out
    };
    match v {
        ParameterValue::Integer(i) if bad_i(*i) => Some(i.to_string()),
        ParameterValue::Double(d) if bad_f(*d) => Some(d.to_string()),
        ParameterValue::IntegerArray(a) => a.iter().find(|i| bad_i(**i)).map(|i| i.to_string()),
        ParameterValue::DoubleArray(a) => a.iter().find(|d| bad_f(**d)).map(|d| d.to_string()),
        _ => None,
    }
}

/// A value as `ros2 param get` would show it.
pub fn format_value(v: &ParameterValue) -> String {
    match v {
        ParameterValue::NotSet => "not set".into(),
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(d) => d.to_string(),
        ParameterValue::String(s) => s.clone(),
        ParameterValue::ByteArray(a) => format!("{a:?}"),
        ParameterValue::BooleanArray(a) => format!("{a:?}"),
        ParameterValue::IntegerArray(a) => format!("{a:?}"),
        ParameterValue::DoubleArray(a) => format!("{a:?}"),
        ParameterValue::StringArray(a) => format!("{a:?}"),
    }
}

/// Validated parameter values with typed getters (errors name the parameter).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ParamValues {
    values: BTreeMap<String, ParameterValue>,
}

macro_rules! getter {
    ($fn:ident, $variant:ident, $ty:ty, $pt:expr, $x:ident => $conv:expr) => {
        pub fn $fn(&self, name: &str) -> Result<$ty, ParamError> {
            match self.values.get(name) {
                Some(ParameterValue::$variant($x)) => Ok($conv),
                Some(other) => Err(ParamError::Access {
                    name: name.into(),
                    expected: $pt,
                    got: type_name(other),
                }),
                None => Err(ParamError::NotDeclared { name: name.into() }),
            }
        }
    };
}

impl ParamValues {
    pub fn get(&self, name: &str) -> Option<&ParameterValue> {
        self.values.get(name)
    }
    pub fn iter(&self) -> impl Iterator<Item = (&str, &ParameterValue)> {
        self.values.iter().map(|(k, v)| (k.as_str(), v))
    }
    getter!(bool, Boolean, bool, ParamType::Bool, x => *x);
    getter!(i64, Integer, i64, ParamType::Integer, x => *x);
    getter!(f64, Double, f64, ParamType::Double, x => *x);
    getter!(str, String, &str, ParamType::String, x => x.as_str());
    getter!(f64_array, DoubleArray, &[f64], ParamType::DoubleArray, x => x.as_slice());
    getter!(i64_array, IntegerArray, &[i64], ParamType::IntegerArray, x => x.as_slice());
    getter!(bool_array, BooleanArray, &[bool], ParamType::BoolArray, x => x.as_slice());
    getter!(string_array, StringArray, &[String], ParamType::StringArray, x => x.as_slice());
}

struct LiveInner {
    values: Mutex<BTreeMap<String, ParameterValue>>,
    generation: AtomicU64,
    armed: AtomicBool,
}

/// Current parameter values as changed through the services. Cheap to poll
/// from a control loop: compare [`Self::generation`] with the last one seen
/// (one atomic load) and take a [`Self::snapshot`] only when it moved.
#[derive(Clone)]
pub struct LiveParams {
    inner: Arc<LiveInner>,
}

impl fmt::Debug for LiveParams {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LiveParams")
            .field("generation", &self.generation())
            .field("armed", &self.is_armed())
            .finish()
    }
}

impl LiveParams {
    /// Start enforcing the live rules (called once the node exists).
    pub fn arm(&self) {
        self.inner.armed.store(true, Ordering::SeqCst);
    }
    pub fn is_armed(&self) -> bool {
        self.inner.armed.load(Ordering::SeqCst)
    }
    /// Incremented on every accepted live change.
    pub fn generation(&self) -> u64 {
        self.inner.generation.load(Ordering::Acquire)
    }
    pub fn snapshot(&self) -> ParamValues {
        ParamValues {
            values: lock(&self.inner.values).clone(),
        }
    }
    pub fn get(&self, name: &str) -> Option<ParameterValue> {
        lock(&self.inner.values).get(name).cloned()
    }
    fn store(&self, name: &str, value: ParameterValue) {
        lock(&self.inner.values).insert(name.to_string(), value);
        if self.is_armed() {
            self.inner.generation.fetch_add(1, Ordering::AcqRel);
        }
    }
}

/// Lock ignoring poisoning: the map stays consistent (single inserts).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

// ---------------------------------------------------------------------------------------------
// Parameter tables: one declarative row per parameter, bound to a typed configuration

/// One row of a node's parameter table: a ROS parameter bound to a field of the node's typed
/// configuration `C`. The row is the only place the parameter is described: its type and
/// default come from `get` on the default configuration, and declaration, startup
/// validation, the live rules of the parameter services and the documentation table are all
/// derived from the rows ([`ParamTable`]).
pub struct ParamDef<C> {
    pub name: &'static str,
    pub description: &'static str,
    /// Changeable while running through the parameter services (otherwise startup only,
    /// refused live with a reason).
    pub live: bool,
    /// Bounds of a numeric parameter (or of every element of an array).
    pub range: Option<Range>,
    /// The default is not the program's but the value in the node's parameter file (see the
    /// table's documentation); documentation and generated params files say so.
    pub from_file: bool,
    /// The field as a parameter value; its variant is the parameter's type.
    pub get: fn(&C) -> ParameterValue,
    /// Set the field from a value of that type (already range-checked); `Err(reason)` refuses
    /// it (a string that is not one of an enum's names, say).
    pub set: fn(&mut C, &ParameterValue) -> Result<(), String>,
}

impl<C> ParamDef<C> {
    /// A startup-only row without a range, its default the program's.
    pub const fn new(
        name: &'static str,
        description: &'static str,
        get: fn(&C) -> ParameterValue,
        set: fn(&mut C, &ParameterValue) -> Result<(), String>,
    ) -> ParamDef<C> {
        ParamDef {
            name,
            description,
            live: false,
            range: None,
            from_file: false,
            get,
            set,
        }
    }

    /// The row, changeable while running.
    pub const fn live(mut self) -> ParamDef<C> {
        self.live = true;
        self
    }

    /// The row, bounded by `range`.
    pub const fn range(mut self, range: Option<Range>) -> ParamDef<C> {
        self.range = range;
        self
    }

    /// The row, its default from the node's parameter file.
    pub const fn from_file(mut self) -> ParamDef<C> {
        self.from_file = true;
        self
    }
}

/// A node's parameters as a table of [`ParamDef`]s over its configuration `C`, and the checks
/// across fields of the whole configuration (`validate`, run after every change, at startup
/// and live).
pub struct ParamTable<C: 'static> {
    /// The rows, in groups (rows several nodes share, then a node's own), in order.
    pub groups: &'static [&'static [ParamDef<C>]],
    pub validate: fn(&C) -> Result<(), String>,
}

impl<C: Clone + Send + 'static> ParamTable<C> {
    /// Every row, in order.
    pub fn rows(&self) -> impl Iterator<Item = &'static ParamDef<C>> + Clone {
        self.groups.iter().flat_map(|g| g.iter())
    }

    /// The row of `name`.
    pub fn row(&self, name: &str) -> Option<&'static ParamDef<C>> {
        self.rows().find(|r| r.name == name)
    }

    /// Declarations of every row, with the values of `defaults` as their defaults.
    pub fn decls(&self, defaults: &C) -> ParamDecls {
        let mut d = ParamDecls::new();
        for r in self.rows() {
            let default = (r.get)(defaults);
            let ty = ParamType::of(&default).unwrap_or(ParamType::String);
            d = d.declare(ParamSpec {
                name: r.name.into(),
                ty,
                default,
                description: r.description.into(),
                read_only: false,
                live: r.live,
                range: r.range,
            });
        }
        d
    }

    /// `defaults` with every value of `values` (the resolved startup values) applied, then
    /// validated as a whole. Errors name the parameter and, for a value given from outside,
    /// where it came from.
    pub fn configure(
        &self,
        defaults: C,
        values: &ParamValues,
        overrides: &[ParamOverride],
    ) -> Result<C, String> {
        let mut c = defaults;
        for r in self.rows() {
            let Some(v) = values.get(r.name) else {
                continue;
            };
            (r.set)(&mut c, v).map_err(|reason| {
                let from = overrides
                    .iter()
                    .rev()
                    .find(|o| o.name == r.name)
                    .map_or(String::new(), |o| format!(" from {}", o.source));
                format!("parameter '{}'{from}: {reason}", r.name)
            })?;
        }
        (self.validate)(&c)?;
        Ok(c)
    }

    /// Apply the live values of `values` (a [`LiveParams::snapshot`]) to `c`. The services
    /// accepted them through [`ParamTable::live_hook`], so this cannot fail on a value that
    /// came that way; a value that does not apply is skipped and reported.
    pub fn apply_live(&self, values: &ParamValues, c: &mut C) -> Vec<String> {
        let mut errors = Vec::new();
        for r in self.rows().filter(|r| r.live) {
            if let Some(v) = values.get(r.name) {
                if let Err(e) = (r.set)(c, v) {
                    errors.push(format!("parameter '{}': {e}", r.name));
                }
            }
        }
        errors
    }

    /// The hook that checks a live change against the whole configuration: the change is
    /// applied to a copy of `current` and validated; accepted, it becomes `current`.
    pub fn live_hook(&self, current: Arc<Mutex<C>>) -> Box<LiveHook> {
        let groups = self.groups;
        let validate = self.validate;
        Box::new(move |name: &str, value: &ParameterValue| {
            let Some(r) = groups
                .iter()
                .flat_map(|g| g.iter())
                .find(|r| r.name == name)
            else {
                return Ok(()); // use_sim_time: the store's own
            };
            let mut c = lock(&current).clone();
            (r.set)(&mut c, value).map_err(|e| format!("parameter '{name}': {e}"))?;
            validate(&c).map_err(|e| format!("parameter '{name}': {e}"))?;
            *lock(&current) = c;
            Ok(())
        })
    }
}

/// Typed access to a value in a [`ParamDef::set`] (the declared type is checked before `set`
/// runs, so the errors here only name a mismatch between a row's `get` and `set`).
pub mod value {
    use ros2_client::ParameterValue;

    fn mismatch(want: &str, v: &ParameterValue) -> String {
        format!("expected {want}, got {}", super::format_value(v))
    }

    pub fn f64(v: &ParameterValue) -> Result<f64, String> {
        match v {
            ParameterValue::Double(x) => Ok(*x),
            ParameterValue::Integer(i) => Ok(*i as f64),
            other => Err(mismatch("a double", other)),
        }
    }

    pub fn i64(v: &ParameterValue) -> Result<i64, String> {
        match v {
            ParameterValue::Integer(i) => Ok(*i),
            other => Err(mismatch("an integer", other)),
        }
    }

    pub fn bool(v: &ParameterValue) -> Result<bool, String> {
        match v {
            ParameterValue::Boolean(b) => Ok(*b),
            other => Err(mismatch("a boolean", other)),
        }
    }

    pub fn string(v: &ParameterValue) -> Result<String, String> {
        match v {
            ParameterValue::String(s) => Ok(s.clone()),
            other => Err(mismatch("a string", other)),
        }
    }

    pub fn strings(v: &ParameterValue) -> Result<Vec<String>, String> {
        match v {
            ParameterValue::StringArray(a) => Ok(a.clone()),
            other => Err(mismatch("a string array", other)),
        }
    }

    /// A string parsed by `FromStr` (an enum's name), the parse error as the reason.
    pub fn parsed<T: std::str::FromStr>(v: &ParameterValue) -> Result<T, String>
    where
        T::Err: std::fmt::Display,
    {
        let s = string(v)?;
        s.parse::<T>().map_err(|e| e.to_string())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn decls() -> ParamDecls {
        ParamDecls::new()
            .double("gain", 1.0, "loop gain")
            .live()
            .range_f64(0.0, 10.0)
            .int("rate_hz", 100, "control rate")
            .range_i64(1, 1000)
            .string("urdf", "", "robot description file")
            .read_only()
            .string_array("joints", &["a", "b"], "joint order")
            .double_array("rho", &[1.0, 2.0], "SPO gains")
            .live()
    }

    fn cli(name: &str, v: ParameterValue) -> ParamOverride {
        ParamOverride {
            name: name.into(),
            value: v,
            source: ParamSource::CommandLine,
        }
    }

    #[test]
    fn defaults_and_overrides() {
        let v = decls()
            .resolve(&[
                cli("gain", ParameterValue::Integer(2)),
                cli("rho", ParameterValue::IntegerArray(vec![3, 4])),
                cli("joints", ParameterValue::StringArray(vec![])),
                cli("use_sim_time", ParameterValue::Boolean(true)),
            ])
            .unwrap();
        assert_eq!(v.f64("gain").unwrap(), 2.0);
        assert_eq!(v.i64("rate_hz").unwrap(), 100);
        assert_eq!(v.f64_array("rho").unwrap(), &[3.0, 4.0]);
        assert!(v.string_array("joints").unwrap().is_empty());
        assert!(v.bool("use_sim_time").unwrap());
        let e = v.f64("rate_hz").unwrap_err();
        assert!(e.to_string().contains("rate_hz"), "{e}");
        assert!(matches!(v.f64("nope"), Err(ParamError::NotDeclared { .. })));
    }

    #[test]
    fn bad_overrides_name_param_and_source() {
        let path = PathBuf::from("/tmp/ctl.yaml");
        let e = decls()
            .resolve(&[cli("rate_hz", ParameterValue::String("fast".into()))])
            .unwrap_err();
        assert!(
            e.to_string().contains("rate_hz") && e.to_string().contains("integer"),
            "{e}"
        );
        let e = decls()
            .resolve(&[ParamOverride {
                name: "gian".into(),
                value: ParameterValue::Double(1.0),
                source: ParamSource::File {
                    path: path.clone(),
                    exact: true,
                },
            }])
            .unwrap_err();
        assert!(
            e.to_string().contains("gian") && e.to_string().contains("/tmp/ctl.yaml"),
            "{e}"
        );
        // Wildcard sections may carry other nodes' parameters.
        assert!(decls()
            .resolve(&[ParamOverride {
                name: "sim_only".into(),
                value: ParameterValue::Double(1.0),
                source: ParamSource::File { path, exact: false },
            }])
            .is_ok());
        let e = decls()
            .resolve(&[cli("gain", ParameterValue::Double(11.0))])
            .unwrap_err();
        assert!(matches!(e, ParamError::OutOfRange { .. }), "{e}");
        let e = decls()
            .resolve(&[cli("rate_hz", ParameterValue::Integer(0))])
            .unwrap_err();
        assert!(e.to_string().contains("[1, 1000]"), "{e}");
        let e = decls()
            .double("gain", 1.0, "again")
            .resolve(&[])
            .unwrap_err();
        assert_eq!(
            e,
            ParamError::Duplicate {
                name: "gain".into()
            }
        );
        let e = ParamDecls::new()
            .double("g", 5.0, "")
            .range_f64(0.0, 1.0)
            .resolve(&[])
            .unwrap_err();
        assert!(matches!(e, ParamError::BadDefault { .. }), "{e}");
    }

    #[test]
    fn live_rules() {
        let d = decls();
        let v = d.resolve(&[]).unwrap();
        let hook: Box<LiveHook> = Box::new(|name, value| match (name, value) {
            ("gain", ParameterValue::Double(g)) if *g == 3.0 => Err("3 is unlucky".into()),
            _ => Ok(()),
        });
        let (_opts, live) = d.node_options(&v, None);
        let rules = LiveRules {
            decls: d,
            live: live.clone(),
            hook: Some(hook),
        };
        // Before arming (node construction), everything passes.
        assert!(rules
            .validate("urdf", &ParameterValue::String("x".into()))
            .is_ok());
        live.store("gain", ParameterValue::Double(2.0));
        assert_eq!(live.generation(), 0, "startup stores do not count");
        live.arm();
        let refuse = |n: &str, v: ParameterValue| rules.validate(n, &v).unwrap_err();
        assert!(refuse("urdf", ParameterValue::String("x".into())).contains("read-only"));
        assert!(refuse("rate_hz", ParameterValue::Integer(5)).contains("startup"));
        assert!(refuse("gain", ParameterValue::Double(20.0)).contains("outside"));
        assert!(refuse("gain", ParameterValue::Double(3.0)).contains("unlucky"));
        assert!(refuse("gain", ParameterValue::NotSet).contains("unset"));
        assert!(refuse("nope", ParameterValue::Integer(1)).contains("not declared"));
        assert!(rules.validate("gain", &ParameterValue::Double(4.0)).is_ok());
        live.store("gain", ParameterValue::Double(4.0));
        assert_eq!(live.generation(), 1);
        assert_eq!(live.get("gain"), Some(ParameterValue::Double(4.0)));
        assert_eq!(live.snapshot().f64("gain").unwrap(), 4.0);
    }
}
