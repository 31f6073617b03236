#!/usr/bin/env bash
# The installed package on its own (docs/installed.md).
#
#   launch_scripts/check_installed.sh         the whole check: tests/ros2/test_installed.py
#                                             (builds with the step below, then runs the
#                                             installed nodes with the source tree gone)
#   launch_scripts/check_installed.sh build   the build step alone: a scratch colcon workspace
#                                             whose src/ holds a copy of this package, built
#                                             with colcon (colcon-ros-cargo, cargo-ament-build
#                                             from .venv), then the copy deleted; prints the
#                                             install prefix on its last line
#
# The workspace is $SMCSPO_INSTALLED_WS (default: <target dir>/installed-check, laid anew each
# time). It shares the compiled units of the project's target directory
# (${CARGO_TARGET_DIR:-target}/release/{deps,build,.fingerprint}, linked; the project's cargo
# lock held meanwhile), so that no dependency is rebuilt, and, the copy being at the same path
# each time, a second build reuses the package's own crates too. Its release/ itself is its
# own, so that the project's target/release/<binary> stay the project's. One setting differs
# from the release profile: smcspo-core's debuginfo (line tables only), so that its units,
# which embed their source path (the source tree it falls back to), are not the project's
# (cargo hashes a workspace member by its path relative to the workspace, the same for the
# copy, and would take the project's build, compiled-in source path and all).
# The build step takes no other lock: the caller does (the pytest holds <workspace>.lock).
# The real source tree is only read.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"

die() {
  echo "check_installed: $*" >&2
  exit 1
}

if [[ "${1:-}" != "build" ]]; then
  [[ $# -eq 0 ]] || die "usage: $0 [build]"
  [[ -x "$VENV/bin/python" ]] || die "no venv at $VENV: run launch_scripts/setup_venv.sh"
  cd "$ROOT"
  exec "$VENV/bin/python" -m pytest -q tests/ros2/test_installed.py
fi

TARGET="${CARGO_TARGET_DIR:-$ROOT/target}"
[[ "$TARGET" = /* ]] || TARGET="$ROOT/$TARGET"
WS="${SMCSPO_INSTALLED_WS:-$TARGET/installed-check}"
PKG_SRC="$WS/src/smcspo"

# colcon and cargo's ament-build subcommand from the venv (tests/requirements.txt).
export PATH="$VENV/bin:$PATH"
command -v colcon >/dev/null ||
  die "colcon not found in $VENV/bin: install tests/requirements.txt (launch_scripts/setup_venv.sh)"
command -v cargo-ament-build >/dev/null ||
  die "cargo-ament-build not found in $VENV/bin: install tests/requirements.txt (launch_scripts/setup_venv.sh)"
python_ok() { "$VENV/bin/python" -c "import colcon_ros_cargo, colcon_cargo, colcon_ros" 2>/dev/null; }
python_ok || die "colcon-ros-cargo (with colcon-cargo, colcon-ros) not importable in $VENV: install tests/requirements.txt"
command -v cargo >/dev/null || die "cargo not found on PATH"

# A new workspace; src/ holds a copy of the package: the files git knows (tracked, and
# untracked but not ignored), with their modification times, so that cargo's fingerprints of
# the previous copy at the same path still hold.
rm -rf "$WS"
mkdir -p "$PKG_SRC" "$WS/build/smcspo/release"
for d in deps build .fingerprint; do
  mkdir -p "$TARGET/release/$d"
  ln -s "$TARGET/release/$d" "$WS/build/smcspo/release/$d"
done
if git -C "$ROOT" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  (cd "$ROOT" && git ls-files -z --cached --others --exclude-standard |
    while IFS= read -r -d '' f; do [[ -e "$f" ]] && printf '%s\0' "$f"; done |
    tar --null -T - -cf -) | tar -xf - -C "$PKG_SRC"
else
  (cd "$ROOT" && tar --exclude=./target --exclude=./.venv --exclude=./.git -cf - .) |
    tar -xf - -C "$PKG_SRC"
fi

# colcon build as a user would, in release (the project's own profile; the same artifacts).
echo "== colcon build in $WS (log: $WS/colcon_build.log)"
start=$EPOCHREALTIME
if ! (cd "$WS" && flock "$TARGET/release/.cargo-lock" colcon build --cargo-args --release --locked \
  --config "profile.release.package.smcspo-core.debug=\"line-tables-only\"" \
  >"$WS/colcon_build.log" 2>&1); then
  tail -n 40 "$WS/colcon_build.log" >&2
  die "colcon build failed (whole log: $WS/colcon_build.log, colcon's: $WS/log/latest_build)"
fi
end=$EPOCHREALTIME
awk -v a="$start" -v b="$end" 'BEGIN { printf "colcon build: %.1f s\n", b - a }' 

PREFIX="$WS/install/smcspo"
for f in lib/smcspo/smcspo_node lib/smcspo/dual_arm_sim lib/smcspo/smcspo \
  share/ament_index/resource_index/packages/smcspo share/smcspo/package.xml \
  share/smcspo/launch/smcspo.launch.xml share/smcspo/params/ros_params.yaml \
  share/smcspo/params/scenarios/IV.yaml share/smcspo/urdf/dual_arm.urdf; do
  [[ -e "$PREFIX/$f" ]] || die "colcon build installed no $PREFIX/$f"
done

# Hide the source: the binaries' compiled-in source tree is the copy, which goes now.
rm -rf "$WS/src"
echo "source copy removed: $PKG_SRC"
echo "$WS/install"
