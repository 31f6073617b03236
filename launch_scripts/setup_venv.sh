#!/usr/bin/env bash
# Create (or reuse) the Python venv used by the ROS 2 interop tests (tests/ros2).
# Idempotent: when .venv exists and its stamp matches the package list, it does nothing.
# The ROS 2 Jazzy Python packages come from PyPI (ros-jazzy-* wheels), no apt/ROS install needed.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"

PACKAGES=(
  ros-jazzy-rclpy
  ros-jazzy-rmw-fastrtps-cpp
  ros-jazzy-sensor-msgs
  ros-jazzy-geometry-msgs
  ros-jazzy-std-msgs
  ros-jazzy-std-srvs
  ros-jazzy-rosgraph-msgs
  ros-jazzy-rcl-interfaces
  pytest
  # the independent reference for our dynamics (tests/python)
  pin
  numpy
)
STAMP="$VENV/.smcspo-packages"
WANT="$(printf '%s\n' "${PACKAGES[@]}")"

if [[ -x "$VENV/bin/python" && -f "$STAMP" && "$(cat "$STAMP")" == "$WANT" ]]; then
  exit 0
fi

if [[ ! -x "$VENV/bin/python" ]]; then
  "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "${PACKAGES[@]}"
# Smoke check: rclpy must import with the Fast DDS rmw (fails loudly if a wheel is missing).
RMW_IMPLEMENTATION=rmw_fastrtps_cpp "$VENV/bin/python" -c "import rclpy, sensor_msgs.msg, geometry_msgs.msg, std_msgs.msg, std_srvs.srv, rosgraph_msgs.msg, rcl_interfaces.srv"
printf '%s\n' "$WANT" > "$STAMP"
