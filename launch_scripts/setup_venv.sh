#!/usr/bin/env bash
# Create (or reuse) the Python venv of the tests: tests/requirements.txt, pinned.
# Idempotent: when .venv exists and its stamp matches the requirements file, it does nothing.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
REQ="$ROOT/tests/requirements.txt"
STAMP="$VENV/.smcspo-requirements"

if [[ -x "$VENV/bin/python" && -f "$STAMP" ]] && cmp -s "$STAMP" "$REQ"; then
  exit 0
fi

if [[ ! -x "$VENV/bin/python" ]]; then
  "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ"
# Smoke checks: rclpy must import with the Fast DDS rmw, and Pinocchio must import (the
# dynamics cross-check fails, not skips, without it).
RMW_IMPLEMENTATION=rmw_fastrtps_cpp "$VENV/bin/python" -c "import rclpy, sensor_msgs.msg, geometry_msgs.msg, std_msgs.msg, std_srvs.srv, rosgraph_msgs.msg, rcl_interfaces.srv, yaml"
"$VENV/bin/python" -c "import pinocchio, numpy"
cp "$REQ" "$STAMP"
