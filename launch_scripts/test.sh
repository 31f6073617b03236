#!/usr/bin/env bash
# The README's test command: builds everything, installs the Python venv with the ROS 2 Jazzy
# peers (rclpy + Fast DDS from PyPI) and Pinocchio, then runs the Rust tests and the Python
# tests. Exits non-zero if anything fails.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export CARGO_TERM_COLOR=never

echo "== format and lints"
cargo fmt --check
cargo clippy --all-targets --locked -- -D warnings

echo "== build (release)"
cargo build --release --all-targets --locked

echo "== python venv (ROS 2 Jazzy rclpy, Fast DDS, Pinocchio)"
bash launch_scripts/setup_venv.sh

echo "== cargo test"
cargo test --release --locked

echo "== python tests"
# Each ROS test gets its own ROS_DOMAIN_ID and loopback-only discovery (tests/ros2/conftest.py).
.venv/bin/python -m pytest -q tests/python tests/ros2
