//! `log` backend: stderr in rcl's format, plus forwarding to `/rosout`.
//!
//! - Level: `--log-level LEVEL` sets the default (info otherwise);
//!   `--log-level target:=LEVEL` sets a level for a `log` target prefix
//!   (`rustdds`, `ros2_client`, `smcspo::ros`; `.` may stand for `::`).
//! - `rustdds`/`ros2_client`/`mio` are chatty at info (every topic creation,
//!   every parameter request), so they are capped at error unless named; one known harmless
//!   error of ros2-client at shutdown is dropped by its text, nothing else.
//! - Records from our own code are also published on `/rosout` once a node
//!   exists ([`attach_rosout`]); records of the middleware are not, and a
//!   thread-local guard stops recursion (publishing logs through RustDDS).

use std::{
    cell::Cell,
    io::Write,
    sync::{Mutex, OnceLock},
    time::{Duration, Instant, SystemTime, UNIX_EPOCH},
};

use log::{Level, LevelFilter, Log, Metadata, Record};
use ros2_client::{builtin_interfaces::Time, log::LogLevel, rosout::RosoutRaw, NodeLoggingHandle};

use super::args::RosArgs;

/// Targets capped at error unless a `--log-level target:=...` names them.
const QUIET_TARGETS: &[&str] = &["rustdds", "ros2_client", "mio", "polling", "async_io"];

/// Logging configuration derived from `--ros-args`.
#[derive(Debug, Clone, PartialEq)]
pub struct LogConfig {
    pub default_level: LevelFilter,
    /// (target prefix with `::`, level), most specific match wins.
    pub target_levels: Vec<(String, LevelFilter)>,
    pub stderr: bool,
    pub rosout: bool,
}

impl LogConfig {
    pub fn from_args(args: &RosArgs) -> LogConfig {
        LogConfig {
            default_level: args.log_level.unwrap_or(LevelFilter::Info),
            target_levels: args
                .logger_levels
                .iter()
                .map(|(n, l)| (n.replace('.', "::"), *l))
                .collect(),
            stderr: args.stdout_logs,
            rosout: args.rosout_logs,
        }
    }

    /// Level for a target: the longest configured prefix, else the default,
    /// capped at error for the middleware crates.
    pub fn level_for(&self, target: &str) -> LevelFilter {
        let matches = |p: &str| {
            target == p
                || target
                    .strip_prefix(p)
                    .is_some_and(|rest| rest.starts_with("::"))
        };
        if let Some((_, l)) = self
            .target_levels
            .iter()
            .filter(|(p, _)| matches(p))
            .max_by_key(|(p, _)| p.len())
        {
            return *l;
        }
        // RustDDS reports every multicast group it cannot leave at exit (loopback has no
        // multicast, so with loopback-only discovery there is none to leave): nothing a user
        // can act on. Its other errors, and ros2-client's, are shown (see `is_known_noise`
        // for the one harmless report ros2-client makes at every shutdown).
        if matches("rustdds::network::udp_listener") {
            return LevelFilter::Off;
        }
        // The middleware warns about peers that leave first (no locators left), which is the
        // normal end of a run: show its errors only, unless asked for more.
        if QUIET_TARGETS.iter().any(|p| matches(p)) {
            return self.default_level.min(LevelFilter::Error);
        }
        self.default_level
    }

    fn max_level(&self) -> LevelFilter {
        self.target_levels
            .iter()
            .map(|(_, l)| *l)
            .fold(self.default_level, |a, b| a.max(b))
    }
}

struct RosLogger {
    config: LogConfig,
    /// rcl logger name: node name with namespace as dots (`robot1.ctl`).
    name: Mutex<String>,
    rosout: OnceLock<NodeLoggingHandle>,
}

static LOGGER: OnceLock<RosLogger> = OnceLock::new();

thread_local! {
    static IN_LOGGER: Cell<bool> = const { Cell::new(false) };
}

/// Install the logger (once per process; later calls only update the name).
/// Returns false if another `log` backend was installed first.
pub fn init(config: LogConfig, logger_name: &str) -> bool {
    if let Some(l) = LOGGER.get() {
        *l.name.lock().unwrap_or_else(|p| p.into_inner()) = logger_name.to_string();
        return true;
    }
    let max = config.max_level();
    let logger = LOGGER.get_or_init(|| RosLogger {
        config,
        name: Mutex::new(logger_name.to_string()),
        rosout: OnceLock::new(),
    });
    if log::set_logger(logger).is_ok() {
        log::set_max_level(max);
        true
    } else {
        false
    }
}

/// rcl's logger name for a node: `/robot1/ctl` → `robot1.ctl`.
pub fn logger_name(fully_qualified_node_name: &str) -> String {
    fully_qualified_node_name
        .trim_start_matches('/')
        .replace('/', ".")
}

/// Start forwarding our records to `/rosout` through this node's handle.
pub fn attach_rosout(handle: NodeLoggingHandle) {
    if let Some(l) = LOGGER.get() {
        if l.config.rosout {
            let _ = l.rosout.set(handle);
        }
    }
}

fn is_middleware(target: &str) -> bool {
    QUIET_TARGETS.iter().any(|p| {
        target
            .strip_prefix(p)
            .is_some_and(|r| r.is_empty() || r.starts_with("::"))
    })
}

fn rcl_level(l: Level) -> (&'static str, LogLevel) {
    match l {
        Level::Error => ("ERROR", LogLevel::Error),
        Level::Warn => ("WARN", LogLevel::Warn),
        Level::Info => ("INFO", LogLevel::Info),
        Level::Debug | Level::Trace => ("DEBUG", LogLevel::Debug),
    }
}

/// The one report of the middleware that is known harmless and comes at every shutdown:
/// ros2-client's `Node` sends its spinner a stop request when it is dropped, after
/// [`crate::node::RosNode::shutdown`] has already stopped and joined the spinner, so the
/// request has no receiver. Anything else from ros2-client stays visible.
fn is_known_noise(record: &Record) -> bool {
    record.target().starts_with("ros2_client::node")
        && record
            .args()
            .to_string()
            .starts_with("Cannot notify spin task to stop")
}

impl Log for RosLogger {
    fn enabled(&self, m: &Metadata) -> bool {
        m.level() <= self.config.level_for(m.target())
    }

    fn log(&self, record: &Record) {
        if !self.enabled(record.metadata()) || is_known_noise(record) {
            return;
        }
        // Publishing to rosout goes through RustDDS, which logs too.
        if IN_LOGGER.with(|g| g.replace(true)) {
            return;
        }
        let (sev, level) = rcl_level(record.level());
        let name = self.name.lock().unwrap_or_else(|p| p.into_inner()).clone();
        let msg = record.args().to_string();
        if self.config.stderr {
            let now = SystemTime::now()
                .duration_since(UNIX_EPOCH)
                .unwrap_or(Duration::ZERO);
            let target = if is_middleware(record.target()) {
                format!(" ({})", record.target())
            } else {
                String::new()
            };
            // rcl's default console format: [SEVERITY] [sec.nsec] [name]: msg
            let _ = writeln!(
                std::io::stderr().lock(),
                "[{sev}] [{}.{:09}] [{name}]{target}: {msg}",
                now.as_secs(),
                now.subsec_nanos()
            );
        }
        if let Some(h) = self.rosout.get() {
            if !is_middleware(record.target()) {
                h.rosout_raw(
                    Time::now(),
                    level,
                    &name,
                    &msg,
                    record.file().unwrap_or(""),
                    record.module_path().unwrap_or(""),
                    record.line().unwrap_or(0),
                );
            }
        }
        IN_LOGGER.with(|g| g.set(false));
    }

    fn flush(&self) {
        let _ = std::io::stderr().flush();
    }
}

/// Emit at most once per `period` per key, counting what was suppressed.
///
/// Keys are `&'static str` and looked up by a linear scan of a small vector:
/// the suppressed path neither allocates nor formats. Use through
/// [`crate::warn_rate_limited!`], or call [`Self::check`] directly.
#[derive(Debug, Clone)]
pub struct RateLimited {
    period: Duration,
    entries: Vec<Entry>,
}

#[derive(Debug, Clone)]
struct Entry {
    key: &'static str,
    last: Instant,
    suppressed: u64,
}

impl RateLimited {
    pub fn new(period: Duration) -> Self {
        RateLimited {
            period,
            entries: Vec::new(),
        }
    }

    /// `Some(n)` when the caller should emit now (`n` messages were suppressed
    /// since the last emission), `None` when it should stay quiet.
    pub fn check(&mut self, key: &'static str) -> Option<u64> {
        self.check_at(key, Instant::now())
    }

    /// [`Self::check`] at a given instant (deterministic tests).
    pub fn check_at(&mut self, key: &'static str, now: Instant) -> Option<u64> {
        if let Some(e) = self.entries.iter_mut().find(|e| e.key == key) {
            if now.saturating_duration_since(e.last) >= self.period {
                e.last = now;
                Some(std::mem::take(&mut e.suppressed))
            } else {
                e.suppressed += 1;
                None
            }
        } else {
            // First sighting of this key: the only allocation.
            self.entries.push(Entry {
                key,
                last: now,
                suppressed: 0,
            });
            Some(0)
        }
    }

    /// Suppressed count since the last emission for `key`.
    pub fn suppressed(&self, key: &str) -> u64 {
        self.entries
            .iter()
            .find(|e| e.key == key)
            .map_or(0, |e| e.suppressed)
    }
}

/// `warn_rate_limited!(limiter, "key", "format {}", args)`: a `log::warn!`
/// at most once per period per key, appending the suppressed count.
#[macro_export]
macro_rules! warn_rate_limited {
    ($limiter:expr, $key:expr, $($arg:tt)+) => {
        if let Some(n) = $limiter.check($key) {
            if n > 0 {
                $crate::__log::warn!("{} ({} similar messages suppressed)", format_args!($($arg)+), n);
            } else {
                $crate::__log::warn!($($arg)+);
            }
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn levels() {
        let args = RosArgs::parse([
            "--ros-args",
            "--log-level",
            "debug",
            "--log-level",
            "rustdds.discovery:=info",
            "--log-level",
            "smcspo::ros:=error",
        ])
        .unwrap();
        let c = LogConfig::from_args(&args);
        assert_eq!(c.level_for("smcspo::control"), LevelFilter::Debug);
        assert_eq!(c.level_for("smcspo::ros::args"), LevelFilter::Error);
        assert_eq!(c.level_for("smcspo::rosx"), LevelFilter::Debug);
        assert_eq!(c.level_for("rustdds::rtps"), LevelFilter::Error);
        assert_eq!(c.level_for("rustdds::discovery::x"), LevelFilter::Info);
        assert_eq!(c.level_for("ros2_client::pubsub"), LevelFilter::Error);
        // ros2-client's node errors are shown (only one known message is dropped).
        assert_eq!(c.level_for("ros2_client::node"), LevelFilter::Error);
        assert_eq!(c.max_level(), LevelFilter::Debug);
        let c =
            LogConfig::from_args(&RosArgs::parse(["--ros-args", "--log-level", "error"]).unwrap());
        assert_eq!(c.level_for("rustdds"), LevelFilter::Error);
        assert_eq!(logger_name("/robot1/ctl"), "robot1.ctl");
    }

    #[test]
    fn rate_limited() {
        let mut r = RateLimited::new(Duration::from_secs(1));
        let t0 = Instant::now();
        assert_eq!(r.check_at("a", t0), Some(0));
        assert_eq!(r.check_at("a", t0 + Duration::from_millis(10)), None);
        assert_eq!(r.check_at("a", t0 + Duration::from_millis(20)), None);
        assert_eq!(r.check_at("b", t0 + Duration::from_millis(30)), Some(0));
        assert_eq!(r.suppressed("a"), 2);
        assert_eq!(r.check_at("a", t0 + Duration::from_millis(1000)), Some(2));
        assert_eq!(r.suppressed("a"), 0);
        // Going back in time (a non-monotonic caller) stays quiet, no panic.
        assert_eq!(r.check_at("a", t0), None);
        let mut r = RateLimited::new(Duration::from_secs(60));
        for _ in 0..3 {
            warn_rate_limited!(r, "k", "value {}", 1);
        }
        assert_eq!(r.suppressed("k"), 2);
    }
}
