#!/usr/bin/env bash
# The README's main command: build in release, start the controller and the simulator on a
# domain of their own, run the default scenario (case IV) in real time, print a live line every
# 0.5 s (time, true and estimated end-effector force per arm) and the final metrics, then stop
# both nodes cleanly. Usage: launch_scripts/run_demo.sh [CASE] [extra --ros-args for the sim]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
CASE="${1:-IV}"
shift || true
PRESET="params/scenarios/$CASE.yaml"
[ -f "$PRESET" ] || { echo "no preset $PRESET (I, II, III, IV, baxter)" >&2; exit 2; }
DUR=$(sed -n 's/^  duration_s: *\([0-9.]*\).*/\1/p' "$PRESET" | head -n 1)

echo "== building (release)"
cargo build --release --bins --locked 2>&1 | tail -n 1
BIN="$ROOT/target/release"

# A domain of our own: ROS_DOMAIN_ID if set, else one derived from our pid (1..100).
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}"
# Loopback only: nothing leaves this machine.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
LOGDIR="$(mktemp -d)"
echo "== case $CASE on ROS_DOMAIN_ID=$ROS_DOMAIN_ID (logs in $LOGDIR)"

source "$ROOT/launch_scripts/lib.sh"
trap stop_pids EXIT

"$BIN/smcspo_monitor" --scenario "$CASE" --duration "$DUR" --out "$LOGDIR/run" > "$LOGDIR/monitor.out" 2> "$LOGDIR/monitor.log" &
MON=$!
PIDS+=("$MON")
sleep 0.5
"$BIN/smcspo_node" --ros-args -p scenario:="$CASE" 2> "$LOGDIR/controller.log" &
PIDS+=("$!")
sleep 0.5
"$BIN/dual_arm_sim" --ros-args -p scenario:="$CASE" -p stats_file:="$LOGDIR/loop_stats.json" "$@" 2> "$LOGDIR/sim.log" &
SIM=$!
PIDS+=("$SIM")

# Live lines as they come; the last line of the monitor is the metrics JSON.
tail -n +1 -f "$LOGDIR/monitor.out" --pid "$MON" | grep --line-buffered '^t = ' || true
wait "$MON" || { echo "monitor failed:"; cat "$LOGDIR/monitor.log"; exit 1; }
kill -INT "$SIM" 2>/dev/null || true
wait "$SIM" 2>/dev/null || true
echo "== metrics (over DDS, against the simulator's ground truth)"
tail -n 1 "$LOGDIR/monitor.out"
if [[ -f "$LOGDIR/loop_stats.json" ]]; then
  echo "== loop (simulator side)"
  cat "$LOGDIR/loop_stats.json"
fi
echo "== plots and CSV: $LOGDIR/run"
