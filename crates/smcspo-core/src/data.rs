//! Where the package's data files (`urdf/`, `params/`) are found.

use std::path::{Path, PathBuf};

/// The source tree this library was built from (the package's root, two levels up).
pub fn source_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The directory holding the package's `urdf/` and `params/`: `SMCSPO_DATA_DIR` when set,
/// else the working directory when it holds them (a user's checkout), else the source tree.
pub fn package_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("SMCSPO_DATA_DIR").filter(|d| !d.is_empty()) {
        return PathBuf::from(d);
    }
    let cwd = PathBuf::from(".");
    if cwd.join("params/control.yaml").exists() && cwd.join("urdf").exists() {
        cwd
    } else {
        source_dir()
    }
}

/// `relative` below [`package_dir`].
pub fn file(relative: &str) -> PathBuf {
    package_dir().join(relative)
}
