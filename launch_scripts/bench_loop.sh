#!/usr/bin/env bash
# The closed-loop benchmark of the README (issue "The two ROS 2 nodes"): both nodes over DDS on
# loopback, on a domain of their own, the simulator in real time at 1 kHz (or `lockstep`) for
# DURATION seconds, nothing else on the graph. Prints the simulator's loop statistics as JSON:
# round trip (state published -> command received) p50/p99/max, missed cycles, steps/s.
# Usage: launch_scripts/bench_loop.sh [DURATION_S=60] [realtime|lockstep]
# BENCH_ARGS (environment) adds parameters to both nodes, e.g. BENCH_ARGS="-p
# cpu_dma_latency_us:=-1" to measure without the CPU wake-up latency request.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
DUR="${1:-60}"
MODE="${2:-realtime}"
cargo build --release --bins --locked 2>&1 | tail -n 1
BIN="$ROOT/target/release"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 101 ))}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
LOGDIR="$(mktemp -d)"
source "$ROOT/launch_scripts/lib.sh"
trap stop_pids EXIT
# Case II runs 12 s of reference and then holds; the loop keeps running for DUR seconds.
# shellcheck disable=SC2086 # BENCH_ARGS is a list of words
"$BIN/smcspo_node" --ros-args -p scenario:=II ${BENCH_ARGS:-} 2> "$LOGDIR/controller.log" &
PIDS+=("$!")
sleep 0.5
# shellcheck disable=SC2086
"$BIN/dual_arm_sim" --ros-args -p scenario:=II -p mode:="$MODE" -p stats_file:="$LOGDIR/loop_stats.json" ${BENCH_ARGS:-} 2> "$LOGDIR/sim.log" &
SIM=$!
PIDS+=("$SIM")
sleep "$DUR"
kill -INT "$SIM"
for _ in $(seq 100); do kill -0 "$SIM" 2>/dev/null || break; sleep 0.1; done
echo "== $MODE loop for ${DUR} s on ROS_DOMAIN_ID=$ROS_DOMAIN_ID (logs in $LOGDIR)"
cat "$LOGDIR/loop_stats.json"
