//! Where the package's data files (`urdf/`, `params/`, `launch/`) are found.
//!
//! A file is looked for, in this order, in
//! 1. `SMCSPO_DATA_DIR`, when set (not empty);
//! 2. the installed package's share directory `P/share/smcspo`, when the running executable is
//!    an installed one: it lives in `P/lib/smcspo/`, or below a prefix `P` of
//!    `AMENT_PREFIX_PATH`, and `P` holds the package in its ament index
//!    (`P/share/ament_index/resource_index/packages/smcspo`), as `ament_index` finds it;
//! 3. the working directory, when it holds the package (`params/control.yaml` and `urdf/`: a
//!    user's checkout);
//! 4. the source tree this library was compiled from, when it still exists and the executable
//!    is not an installed one (`cargo run`, the tests).
//!
//! The first place that has the file wins; a file that none has is an error naming every place
//! looked in ([`NotFound`]). The lookup is a function of an [`Env`], so that it can be tested
//! with any environment; [`package_dir`], [`file`] and [`find`] apply it to the process's own.
//! No ROS crate: the ament index is read as `ament_index` does (a file per package).

use std::ffi::OsString;
use std::fmt;
use std::path::{Path, PathBuf};

/// The package's name: its share directory and ament index entry.
pub const PACKAGE: &str = "smcspo";

/// The source tree this library was built from (the package's root, two levels up).
pub fn source_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// What the lookup depends on: the process's own ([`Env::current`]) or a test's.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Env {
    /// `SMCSPO_DATA_DIR`.
    pub data_dir: Option<OsString>,
    /// `AMENT_PREFIX_PATH`.
    pub ament_prefix_path: Option<OsString>,
    /// The running executable.
    pub exe: Option<PathBuf>,
    /// The working directory.
    pub cwd: Option<PathBuf>,
    /// The source tree compiled in.
    pub source_dir: PathBuf,
}

impl Env {
    /// This process's environment, executable, working directory and compiled-in source tree.
    pub fn current() -> Env {
        Env {
            data_dir: std::env::var_os("SMCSPO_DATA_DIR"),
            ament_prefix_path: std::env::var_os("AMENT_PREFIX_PATH"),
            exe: std::env::current_exe().ok(),
            cwd: std::env::current_dir().ok(),
            source_dir: source_dir(),
        }
    }
}

/// Why a directory is looked in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// `SMCSPO_DATA_DIR`.
    DataDirVar,
    /// The share directory of the installed package the executable belongs to.
    Installed,
    /// The working directory, which holds the package.
    WorkingDir,
    /// The source tree compiled in.
    SourceTree,
}

impl fmt::Display for Origin {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(match self {
            Origin::DataDirVar => "SMCSPO_DATA_DIR",
            Origin::Installed => "installed package",
            Origin::WorkingDir => "working directory",
            Origin::SourceTree => "source tree",
        })
    }
}

/// A directory looked in, and why.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Place {
    pub dir: PathBuf,
    pub origin: Origin,
}

/// A data file that no place has: names the file and every place looked in.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct NotFound {
    /// The file, relative to the package (`params/scenarios/IV.yaml`).
    pub relative: String,
    /// The places looked in, in order.
    pub places: Vec<Place>,
    /// With no place at all: what was looked at (the environment, the executable).
    pub looked_at: String,
}

impl NotFound {
    /// Everything but the file's name: `not found in A (installed package), B (source tree)`.
    pub fn reason(&self) -> String {
        if self.places.is_empty() {
            return format!("not found: no data directory ({})", self.looked_at);
        }
        let places: Vec<String> = self
            .places
            .iter()
            .map(|p| format!("{} ({})", p.dir.display(), p.origin))
            .collect();
        format!("not found in {}", places.join(", "))
    }
}

impl fmt::Display for NotFound {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{}: {}", self.relative, self.reason())
    }
}

impl std::error::Error for NotFound {}

/// `p`, with symbolic links and `..` resolved when it exists.
fn canonical(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

/// Prefix `prefix` has the package in its ament index and its share directory.
fn has_package(prefix: &Path) -> bool {
    prefix
        .join("share/ament_index/resource_index/packages")
        .join(PACKAGE)
        .is_file()
        && prefix.join("share").join(PACKAGE).is_dir()
}

/// The install prefix of the running executable, when it is an installed one: it lives in
/// `P/lib/smcspo/`, or below a prefix `P` of `AMENT_PREFIX_PATH`, and `P` has the package.
pub fn installed_prefix(env: &Env) -> Option<PathBuf> {
    let exe = canonical(env.exe.as_deref()?);
    let lib_dir = exe.parent()?;
    if lib_dir.file_name() == Some(PACKAGE.as_ref()) {
        if let Some(prefix) = lib_dir
            .parent()
            .filter(|l| l.file_name() == Some("lib".as_ref()))
            .and_then(Path::parent)
        {
            if has_package(prefix) {
                return Some(prefix.to_path_buf());
            }
        }
    }
    let prefixes = env.ament_prefix_path.as_deref()?;
    std::env::split_paths(prefixes)
        .filter(|p| !p.as_os_str().is_empty() && has_package(p))
        .find(|p| exe.starts_with(canonical(p)))
}

/// The places to look in, in order (see the module's documentation).
pub fn places(env: &Env) -> Vec<Place> {
    let mut out: Vec<Place> = Vec::new();
    let mut push = |dir: PathBuf, origin: Origin| {
        let c = canonical(&dir);
        if !out.iter().any(|p| canonical(&p.dir) == c) {
            out.push(Place { dir, origin });
        }
    };
    if let Some(d) = env.data_dir.as_ref().filter(|d| !d.is_empty()) {
        push(PathBuf::from(d), Origin::DataDirVar);
    }
    let installed = installed_prefix(env);
    if let Some(prefix) = &installed {
        push(prefix.join("share").join(PACKAGE), Origin::Installed);
    }
    if let Some(cwd) = &env.cwd {
        if cwd.join("params/control.yaml").is_file() && cwd.join("urdf").is_dir() {
            push(cwd.clone(), Origin::WorkingDir);
        }
    }
    if installed.is_none() && env.source_dir.is_dir() {
        push(canonical(&env.source_dir), Origin::SourceTree);
    }
    out
}

/// What was looked at when no place qualifies (for [`NotFound::looked_at`]).
fn looked_at(env: &Env) -> String {
    let exe = env
        .exe
        .as_ref()
        .map_or_else(|| "unknown".to_string(), |e| e.display().to_string());
    let ament = env
        .ament_prefix_path
        .as_ref()
        .filter(|a| !a.is_empty())
        .map_or_else(|| "unset".to_string(), |a| a.to_string_lossy().into_owned());
    format!(
        "SMCSPO_DATA_DIR is unset; the executable {exe} is not in an install prefix with package \
         {PACKAGE} (<prefix>/lib/{PACKAGE}/, AMENT_PREFIX_PATH: {ament}); the source tree {} is \
         gone",
        env.source_dir.display()
    )
}

/// `relative` in the first place that has it.
pub fn find_in(env: &Env, relative: &str) -> Result<PathBuf, NotFound> {
    let places = places(env);
    if let Some(p) = places.iter().find(|p| p.dir.join(relative).exists()) {
        return Ok(p.dir.join(relative));
    }
    Err(NotFound {
        relative: relative.to_string(),
        looked_at: if places.is_empty() {
            looked_at(env)
        } else {
            String::new()
        },
        places,
    })
}

/// `relative` in the first place that has it; when none has it, where it would be in the first
/// place (or the source tree), so that reading it fails and [`missing_in`] explains why.
pub fn file_in(env: &Env, relative: &str) -> PathBuf {
    find_in(env, relative).unwrap_or_else(|e| {
        e.places
            .first()
            .map_or_else(|| env.source_dir.clone(), |p| p.dir.clone())
            .join(relative)
    })
}

/// When `path` is what [`file_in`] gives for a file that no place has: the error naming the
/// file and every place looked in. `None` for any other path.
pub fn missing_in(env: &Env, path: &Path) -> Option<NotFound> {
    if path.exists() {
        return None;
    }
    let places = places(env);
    let first = places
        .first()
        .map_or_else(|| env.source_dir.clone(), |p| p.dir.clone());
    let relative = path.strip_prefix(&first).ok()?.to_str()?;
    if relative.is_empty() {
        return None;
    }
    find_in(env, relative).err()
}

/// The first place looked in ([`places`]) for this process: where the package's data is; the
/// source tree when there is none.
pub fn package_dir() -> PathBuf {
    let env = Env::current();
    places(&env)
        .into_iter()
        .next()
        .map_or(env.source_dir, |p| p.dir)
}

/// `relative` as found for this process ([`file_in`]).
pub fn file(relative: &str) -> PathBuf {
    file_in(&Env::current(), relative)
}

/// `relative` as found for this process, or the error naming every place looked in.
pub fn find(relative: &str) -> Result<PathBuf, NotFound> {
    find_in(&Env::current(), relative)
}

/// For this process ([`missing_in`]): why `path`, a data file as [`file`] gives it, is missing.
pub fn missing(path: &Path) -> Option<NotFound> {
    missing_in(&Env::current(), path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh directory under the system's temporary directory, removed on drop.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new() -> TempDir {
            static N: AtomicUsize = AtomicUsize::new(0);
            let d = std::env::temp_dir().join(format!(
                "smcspo-data-test-{}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            let _ = std::fs::remove_dir_all(&d);
            std::fs::create_dir_all(&d).unwrap();
            TempDir(canonical(&d))
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn touch(p: &Path) {
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(p, "x").unwrap();
    }

    /// A package's data directory: `params/control.yaml`, a preset and `urdf/`.
    fn package_tree(dir: &Path) {
        touch(&dir.join("params/control.yaml"));
        touch(&dir.join("params/scenarios/IV.yaml"));
        touch(&dir.join("urdf/dual_arm.urdf"));
    }

    /// An install prefix as colcon lays it: the ament index entry, the share directory and the
    /// executable in `lib/smcspo/`. Returns the executable.
    fn install_prefix(prefix: &Path) -> PathBuf {
        touch(&prefix.join("share/ament_index/resource_index/packages/smcspo"));
        package_tree(&prefix.join("share/smcspo"));
        let exe = prefix.join("lib/smcspo/smcspo_node");
        touch(&exe);
        exe
    }

    fn origins(env: &Env) -> Vec<Origin> {
        places(env).iter().map(|p| p.origin).collect()
    }

    #[test]
    fn an_installed_executable_reads_its_share_and_not_the_source_tree() {
        let t = TempDir::new();
        let exe = install_prefix(&t.0.join("install/smcspo"));
        let src = t.0.join("src");
        package_tree(&src);
        let env = Env {
            exe: Some(exe),
            cwd: Some(t.0.join("elsewhere")),
            source_dir: src,
            ..Env::default()
        };
        // Found by its own location, with no AMENT_PREFIX_PATH.
        assert_eq!(origins(&env), [Origin::Installed]);
        let share = t.0.join("install/smcspo/share/smcspo");
        assert_eq!(
            find_in(&env, "params/scenarios/IV.yaml").unwrap(),
            share.join("params/scenarios/IV.yaml")
        );
        // A file the share lacks is not taken from the source tree, and the error names the
        // share.
        touch(&env.source_dir.join("params/scenarios/only_in_src.yaml"));
        let e = find_in(&env, "params/scenarios/only_in_src.yaml").unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "params/scenarios/only_in_src.yaml: not found in {} (installed package)",
                share.display()
            )
        );
    }

    #[test]
    fn an_executable_below_an_ament_prefix_is_installed() {
        let t = TempDir::new();
        let prefix = t.0.join("opt/ros");
        install_prefix(&prefix);
        let exe = prefix.join("bin/smcspo_node");
        touch(&exe);
        let other = t.0.join("other");
        std::fs::create_dir_all(&other).unwrap();
        let path = std::env::join_paths([other.as_path(), prefix.as_path()]).unwrap();
        let env = Env {
            ament_prefix_path: Some(path.clone()),
            exe: Some(exe),
            source_dir: t.0.join("gone"),
            ..Env::default()
        };
        assert_eq!(installed_prefix(&env), Some(prefix.clone()));
        assert_eq!(
            places(&env),
            [Place {
                dir: prefix.join("share/smcspo"),
                origin: Origin::Installed
            }]
        );
        // The same prefix on AMENT_PREFIX_PATH does not make `cargo run` an installed one.
        let src = t.0.join("src");
        package_tree(&src);
        let exe = src.join("target/release/smcspo_node");
        touch(&exe);
        let env = Env {
            ament_prefix_path: Some(path),
            exe: Some(exe),
            source_dir: src.clone(),
            ..Env::default()
        };
        assert_eq!(installed_prefix(&env), None);
        assert_eq!(
            find_in(&env, "urdf/dual_arm.urdf").unwrap(),
            src.join("urdf/dual_arm.urdf")
        );
    }

    #[test]
    fn a_prefix_without_the_package_is_not_installed() {
        let t = TempDir::new();
        // lib/smcspo/ but no ament index entry: not an install.
        let exe = t.0.join("lib/smcspo/smcspo_node");
        touch(&exe);
        package_tree(&t.0.join("share/smcspo"));
        let src = t.0.join("src");
        package_tree(&src);
        let env = Env {
            ament_prefix_path: Some(t.0.clone().into_os_string()),
            exe: Some(exe),
            source_dir: src.clone(),
            ..Env::default()
        };
        assert_eq!(installed_prefix(&env), None);
        assert_eq!(
            places(&env),
            [Place {
                dir: src,
                origin: Origin::SourceTree
            }]
        );
    }

    #[test]
    fn order_data_dir_installed_working_dir_source() {
        let t = TempDir::new();
        let exe = install_prefix(&t.0.join("install"));
        let data = t.0.join("data");
        touch(&data.join("params/control.yaml"));
        let cwd = t.0.join("checkout");
        package_tree(&cwd);
        touch(&cwd.join("params/mine.yaml"));
        let env = Env {
            data_dir: Some(data.clone().into_os_string()),
            exe: Some(exe),
            cwd: Some(cwd.clone()),
            source_dir: t.0.join("src"),
            ..Env::default()
        };
        assert_eq!(
            origins(&env),
            [Origin::DataDirVar, Origin::Installed, Origin::WorkingDir]
        );
        // Each file from the first place that has it.
        assert_eq!(
            find_in(&env, "params/control.yaml").unwrap(),
            data.join("params/control.yaml")
        );
        assert_eq!(
            find_in(&env, "urdf/dual_arm.urdf").unwrap(),
            t.0.join("install/share/smcspo/urdf/dual_arm.urdf")
        );
        assert_eq!(
            find_in(&env, "params/mine.yaml").unwrap(),
            cwd.join("params/mine.yaml")
        );
        // An empty SMCSPO_DATA_DIR is unset.
        let env = Env {
            data_dir: Some(OsString::new()),
            ..env
        };
        assert_eq!(origins(&env), [Origin::Installed, Origin::WorkingDir]);
    }

    #[test]
    fn from_the_source_tree_as_today() {
        let t = TempDir::new();
        let src = t.0.join("src");
        package_tree(&src);
        let exe = src.join("target/release/deps/sim_core-0123");
        touch(&exe);
        std::fs::create_dir_all(src.join("crates/smcspo-core")).unwrap();
        // cargo test: the working directory is a crate of the tree, which holds no params/.
        let env = Env {
            exe: Some(exe.clone()),
            cwd: Some(src.join("crates/smcspo-core")),
            source_dir: src.join("crates/smcspo-core/../.."),
            ..Env::default()
        };
        assert_eq!(
            places(&env),
            [Place {
                dir: src.clone(),
                origin: Origin::SourceTree
            }]
        );
        // cargo run from the root: the working directory and the tree are one place.
        let env = Env {
            cwd: Some(src.clone()),
            ..env
        };
        assert_eq!(origins(&env), [Origin::WorkingDir]);
        assert_eq!(
            file_in(&env, "params/control.yaml"),
            src.join("params/control.yaml")
        );
    }

    #[test]
    fn a_missing_file_names_every_place() {
        let t = TempDir::new();
        let exe = install_prefix(&t.0.join("install"));
        let cwd = t.0.join("checkout");
        package_tree(&cwd);
        let data = t.0.join("nonexistent");
        let env = Env {
            data_dir: Some(data.clone().into_os_string()),
            exe: Some(exe),
            cwd: Some(cwd.clone()),
            source_dir: t.0.join("src"),
            ..Env::default()
        };
        let share = t.0.join("install/share/smcspo");
        let e = find_in(&env, "params/scenarios/V.yaml").unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "params/scenarios/V.yaml: not found in {} (SMCSPO_DATA_DIR), {} (installed \
                 package), {} (working directory)",
                data.display(),
                share.display(),
                cwd.display()
            )
        );
        // file_in gives the first place's path; missing_in explains it, and only it.
        let path = file_in(&env, "params/scenarios/V.yaml");
        assert_eq!(path, data.join("params/scenarios/V.yaml"));
        assert_eq!(missing_in(&env, &path), Some(e));
        assert_eq!(missing_in(&env, &t.0.join("elsewhere/V.yaml")), None);
        assert_eq!(
            missing_in(&env, &share.join("params/scenarios/IV.yaml")),
            None
        );
    }

    #[test]
    fn with_no_place_the_error_says_what_was_looked_at() {
        let t = TempDir::new();
        let exe = t.0.join("bin/smcspo_node");
        touch(&exe);
        let env = Env {
            ament_prefix_path: Some(t.0.join("opt").into_os_string()),
            exe: Some(exe.clone()),
            cwd: Some(t.0.clone()),
            source_dir: t.0.join("gone"),
            ..Env::default()
        };
        assert!(places(&env).is_empty());
        let e = find_in(&env, "params/sim.yaml").unwrap_err();
        let s = e.to_string();
        assert!(
            s.starts_with("params/sim.yaml: not found: no data directory ("),
            "{s}"
        );
        for part in [
            "SMCSPO_DATA_DIR is unset",
            &exe.display().to_string(),
            &t.0.join("opt").display().to_string(),
            &t.0.join("gone").display().to_string(),
        ] {
            assert!(s.contains(part), "{s} lacks {part}");
        }
        let path = file_in(&env, "params/sim.yaml");
        assert_eq!(path, t.0.join("gone/params/sim.yaml"));
        assert_eq!(missing_in(&env, &path), Some(e));
    }

    #[test]
    fn a_missing_preset_names_the_places() {
        let e = crate::scenario::setup("no_such_preset", None, None).unwrap_err();
        let want = find("params/scenarios/no_such_preset.yaml")
            .unwrap_err()
            .to_string();
        assert_eq!(e, want);
        assert!(
            e.starts_with("params/scenarios/no_such_preset.yaml: not found in "),
            "{e}"
        );
    }

    #[test]
    fn this_process_reads_the_source_tree() {
        // `cargo test`: not installed, so the source tree (or a checkout as cwd) serves.
        let env = Env::current();
        assert_eq!(installed_prefix(&env), None);
        assert!(find("params/control.yaml").is_ok());
        assert!(package_dir().join("params/control.yaml").is_file());
    }
}
