//! DDS context creation honoring the ROS 2 environment.
//!
//! `ros2_client::Context::new()` always uses domain 0 and every network
//! interface. rcl reads `ROS_DOMAIN_ID` and the discovery range, so we do too:
//! - `ROS_DOMAIN_ID`: unset or empty → 0; otherwise an integer in 0..=232
//!   (the largest domain whose RTPS ports fit in 16 bits); anything else is
//!   an error naming the value.
//! - `ROS_AUTOMATIC_DISCOVERY_RANGE` (Jazzy): `LOCALHOST` or `OFF` keep us on
//!   loopback; `SUBNET`/`SYSTEM_DEFAULT`/unset use all interfaces, unless the
//!   deprecated `ROS_LOCALHOST_ONLY=1` asks for loopback.
//!
//! Loopback with RustDDS: `DomainParticipantBuilder::with_only_networks([127.0.0.1])`
//! restricts multicast joins/sends and the unicast locators we advertise to
//! loopback (Linux `lo` has no MULTICAST flag, so no multicast is sent at
//! all), and `same_host_loopback(true)` (the default) announces SPDP to the
//! well-known unicast ports on 127.0.0.1, which is how peers on this host
//! find us, and how Fast DDS in `LOCALHOST` mode finds others too.

use std::net::{IpAddr, Ipv4Addr};

use ros2_client::{dds::rustdds::DomainParticipantBuilder, Context};

/// Largest usable domain id (port = 7400 + 250 * domain + offsets < 65536).
pub const MAX_DOMAIN_ID: u16 = 232;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ContextError {
    #[error("ROS_DOMAIN_ID='{value}' is invalid: expected an integer in 0..={max}")]
    DomainId { value: String, max: u16 },
    #[error("ROS_AUTOMATIC_DISCOVERY_RANGE='{value}' is invalid: expected SUBNET, LOCALHOST, OFF or SYSTEM_DEFAULT")]
    DiscoveryRange { value: String },
    #[error("ROS_LOCALHOST_ONLY='{value}' is invalid: expected 0 or 1")]
    LocalhostOnly { value: String },
    #[error("cannot create DDS participant on domain {domain_id}: {reason}")]
    Dds { domain_id: u16, reason: String },
}

/// The ROS 2 environment that decides how we join DDS.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DdsEnv {
    pub domain_id: u16,
    /// Restrict all traffic to 127.0.0.1.
    pub localhost_only: bool,
}

impl DdsEnv {
    /// Read `ROS_DOMAIN_ID`, `ROS_AUTOMATIC_DISCOVERY_RANGE`, `ROS_LOCALHOST_ONLY`.
    pub fn from_env() -> Result<DdsEnv, ContextError> {
        DdsEnv::from_lookup(|k| std::env::var(k).ok())
    }

    /// As [`Self::from_env`], with variables from `get` (for tests).
    pub fn from_lookup(get: impl Fn(&str) -> Option<String>) -> Result<DdsEnv, ContextError> {
        let domain_id = match get("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) if v.trim().is_empty() => 0,
            Some(v) => match v.trim().parse::<u16>() {
                Ok(d) if d <= MAX_DOMAIN_ID => d,
                _ => {
                    return Err(ContextError::DomainId {
                        value: v,
                        max: MAX_DOMAIN_ID,
                    })
                }
            },
        };
        let range_local = match get("ROS_AUTOMATIC_DISCOVERY_RANGE") {
            None => None,
            Some(v) => match v.trim().to_ascii_uppercase().as_str() {
                "" | "SYSTEM_DEFAULT" => None,
                "SUBNET" => Some(false),
                "LOCALHOST" | "OFF" => Some(true),
                _ => return Err(ContextError::DiscoveryRange { value: v }),
            },
        };
        let legacy_local = match get("ROS_LOCALHOST_ONLY") {
            None => false,
            Some(v) => match v.trim() {
                "" | "0" => false,
                "1" => true,
                _ => return Err(ContextError::LocalhostOnly { value: v }),
            },
        };
        Ok(DdsEnv {
            domain_id,
            // As rmw in Jazzy: an explicit range wins over the legacy flag.
            localhost_only: range_local.unwrap_or(legacy_local),
        })
    }
}

/// Create a `ros2-client` context for `env`.
pub fn create_context(env: &DdsEnv) -> Result<Context, ContextError> {
    let mut b = DomainParticipantBuilder::new(env.domain_id).same_host_loopback(true);
    if env.localhost_only {
        b = b.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
    }
    let dds_err = |e: &dyn std::fmt::Display| ContextError::Dds {
        domain_id: env.domain_id,
        reason: e.to_string(),
    };
    let dp = b.build().map_err(|e| dds_err(&e))?;
    Context::from_domain_participant(dp).map_err(|e| dds_err(&e))
}

/// A `ROS_DOMAIN_ID` held for as long as the lease lives: an exclusive `flock` on
/// `<dir>/<id>.lock`, the scheme of this package's Python test fixtures (`tests/ros2/conftest.py`),
/// so that concurrent test runs, in Rust or Python, never share a domain.
#[derive(Debug)]
pub struct DomainLease {
    id: u16,
    _file: std::fs::File,
}

impl DomainLease {
    pub fn id(&self) -> u16 {
        self.id
    }
}

/// The default lock directory of [`lease_domain`] (`SMCSPO_DOMAIN_LOCK_DIR` overrides it, as for
/// the Python fixtures).
pub fn default_lock_dir() -> std::path::PathBuf {
    std::env::var_os("SMCSPO_DOMAIN_LOCK_DIR")
        .map(Into::into)
        .unwrap_or_else(|| "/tmp/smcspo-ros-domains".into())
}

/// The first free domain of `ids`, trying from an offset that depends on our pid (so that
/// concurrent runs rarely even contend).
pub fn lease_domain(
    dir: &std::path::Path,
    ids: std::ops::RangeInclusive<u16>,
) -> std::io::Result<DomainLease> {
    use std::os::fd::AsRawFd;
    std::fs::create_dir_all(dir)?;
    let (lo, hi) = (*ids.start(), *ids.end());
    let n = (hi - lo + 1) as u32;
    let start = std::process::id() % n;
    for k in 0..n {
        let id = lo + ((start + k) % n) as u16;
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(dir.join(format!("{id}.lock")))?;
        // SAFETY: flock on a descriptor we own; the lock goes with the file.
        let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if r == 0 {
            return Ok(DomainLease { id, _file: file });
        }
    }
    Err(std::io::Error::other(format!(
        "no free ROS domain id in {lo}..={hi} (all locked in {})",
        dir.display()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(vars: &[(&str, &str)]) -> Result<DdsEnv, ContextError> {
        let vars: Vec<(String, String)> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        DdsEnv::from_lookup(|k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    #[test]
    fn domain_id() {
        assert_eq!(env(&[]).unwrap().domain_id, 0);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
        assert_eq!(env(&[("ROS_DOMAIN_ID", " 42 ")]).unwrap().domain_id, 42);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
        for bad in ["233", "-1", "abc", "1.5", "70000"] {
            let e = env(&[("ROS_DOMAIN_ID", bad)]).unwrap_err();
            assert!(e.to_string().contains(bad), "{e}");
        }
    }

    #[test]
    fn localhost_only() {
        assert!(!env(&[]).unwrap().localhost_only);
        assert!(
            env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")])
                .unwrap()
                .localhost_only
        );
        assert!(
            env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "off")])
                .unwrap()
                .localhost_only
        );
        assert!(env(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap().localhost_only);
        assert!(
            !env(&[
                ("ROS_LOCALHOST_ONLY", "1"),
                ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
            ])
            .unwrap()
            .localhost_only
        );
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]).is_err());
        assert!(env(&[("ROS_LOCALHOST_ONLY", "yes")]).is_err());
    }

    #[test]
    fn loopback_context_on_a_leased_domain() {
        let lease = lease_domain(&default_lock_dir(), 1..=100).unwrap();
        let ctx = create_context(&DdsEnv {
            domain_id: lease.id(),
            localhost_only: true,
        })
        .unwrap();
        assert_eq!(ctx.domain_id(), lease.id());
    }

    #[test]
    fn a_leased_domain_is_not_leased_twice() {
        let dir = std::env::temp_dir().join(format!("ros2-infra-lease-{}", std::process::id()));
        let a = lease_domain(&dir, 5..=6).unwrap();
        let b = lease_domain(&dir, 5..=6).unwrap();
        assert_ne!(a.id(), b.id());
        assert!(lease_domain(&dir, 5..=6).is_err(), "both taken");
        drop(a);
        assert!(lease_domain(&dir, 5..=6).is_ok(), "released with the lease");
        drop(b);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
