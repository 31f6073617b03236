#!/usr/bin/env bash
# Soak: both nodes close the loop in real time at 1 kHz over DDS, on a domain of their own
# (ROS_DOMAIN_ID if set, loopback only), for DURATION_S seconds of wall time (default 600).
# Case IV runs again and again with the noise off: the simulator starts the world again at
# t = 0 every LOOP_S of sim time (its `loop_period` parameter; the controller sees the stamps
# restart and starts over), and the monitor measures every run of RUN_S against the
# simulator's ground truth.
#
# Every SAMPLE_S seconds it records the resident memory (VmRSS) of both nodes and the
# simulator's loop statistics (cycles, missed cycles: `stats_file`). At the end it prints one
# JSON summary and exits 1 if a bound below is broken (2 on a usage or start-up error).
#
# Usage: launch_scripts/soak.sh [DURATION_S]
# (SMCSPO_BIN_DIR: take the binaries from there instead of building target/release.)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
DURATION="${1:-600}"
if ! [[ "$DURATION" =~ ^[0-9]+$ ]] || (( DURATION < 60 )); then
  echo "usage: $0 [DURATION_S >= 60] (default 600)" >&2
  exit 2
fi

# --- the bounds ----------------------------------------------------------------------------
SAMPLE_S=5
WARMUP_S=60              # memory is measured from here on (discovery, first runs, allocator)
RSS_GROWTH_MAX_KIB=2048  # per node: largest VmRSS after WARMUP_S minus VmRSS at WARMUP_S
MISSED_MAX=0.05          # missed cycles / cycles over the whole run, on an otherwise idle
                         # machine (the target, none, is not met: README, Benchmarks)
MISSED_DRIFT_MAX=0.03    # missed fraction of the last minute minus that of the first minute
TORQUE_NRMSE_MAX=0.05    # every run, the issue-3 targets with the noise off
WRENCH_NRMSE_MAX=0.05
LAG_MAX_S=0.03
TRACKING_MAX_RAD=0.026
LOOP_S=10.5              # sim time per run of case IV (10 s) and a margin
RUN_S=10
# --------------------------------------------------------------------------------------------

if [[ -n "${SMCSPO_BIN_DIR:-}" ]]; then
  BIN="$SMCSPO_BIN_DIR"
else
  echo "== building (release)" >&2
  cargo build --release --bins --locked 2>&1 | tail -n 1 >&2
  BIN="$ROOT/target/release"
fi

export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
LOGDIR="$(mktemp -d)"
echo "== soak: ${DURATION} s of case IV (noise off) on ROS_DOMAIN_ID=$ROS_DOMAIN_ID, logs in $LOGDIR" >&2

source "$ROOT/launch_scripts/lib.sh"
trap "stop_pids 10" EXIT

"$BIN/smcspo_monitor" --duration "$RUN_S" --runs 0 --noise off --quiet \
  > "$LOGDIR/runs.jsonl" 2> "$LOGDIR/monitor.log" &
MON=$!
PIDS+=("$MON")
sleep 0.5
"$BIN/smcspo_node" --ros-args -p scenario:=IV 2> "$LOGDIR/controller.log" &
CTL=$!
PIDS+=("$CTL")
sleep 0.5
"$BIN/dual_arm_sim" --ros-args -p scenario:=IV -p noise:=false -p loop_period:="$LOOP_S" \
  -p stats_file:="$LOGDIR/loop_stats.json" 2> "$LOGDIR/sim.log" &
SIM=$!
PIDS+=("$SIM")

rss_kib() { awk '/^VmRSS:/ {print $2}' "/proc/$1/status" 2>/dev/null || echo null; }

# Sample until DURATION; stop early if a process died.
START=$(date +%s.%N)
DIED=""
: > "$LOGDIR/samples.jsonl"
while :; do
  sleep "$SAMPLE_S"
  NOW=$(date +%s.%N)
  T=$(awk -v a="$START" -v b="$NOW" 'BEGIN {printf "%.1f", b - a}')
  for pair in "controller:$CTL" "sim:$SIM" "monitor:$MON"; do
    kill -0 "${pair#*:}" 2>/dev/null || DIED="${DIED:+$DIED,}${pair%%:*}"
  done
  STATS="$(cat "$LOGDIR/loop_stats.json" 2>/dev/null || true)"
  printf '{"t": %s, "rss_kib": {"controller": %s, "sim": %s, "monitor": %s}, "stats": %s}\n' \
    "$T" "$(rss_kib "$CTL")" "$(rss_kib "$SIM")" "$(rss_kib "$MON")" "${STATS:-null}" \
    >> "$LOGDIR/samples.jsonl"
  [[ -n "$DIED" ]] && break
  awk -v t="$T" -v d="$DURATION" 'BEGIN {exit !(t >= d)}' && break
  if (( ${#T} > 0 )) && awk -v t="$T" 'BEGIN {exit !(int(t) % 60 < 5)}'; then
    echo "   $(printf '%5.0f' "$T") s: $(wc -l < "$LOGDIR/runs.jsonl") runs measured" >&2
  fi
done

# Stop: the simulator first (its final statistics), then the controller, then the monitor.
for p in "$SIM" "$CTL" "$MON"; do
  kill -INT "$p" 2>/dev/null || true
  for _ in $(seq 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
done

python3 - "$LOGDIR" "$DURATION" "$DIED" <<EOF
import json, math, sys
logdir, duration, died = sys.argv[1], float(sys.argv[2]), sys.argv[3]
samples = [json.loads(l) for l in open(f"{logdir}/samples.jsonl") if l.strip()]
runs = [json.loads(l) for l in open(f"{logdir}/runs.jsonl") if l.strip().startswith("{")]
try:
    final = json.loads(open(f"{logdir}/loop_stats.json").read())
except (OSError, ValueError):
    final = None
broken = []

def bound(name, value, limit, ok):
    entry = {"value": value, "bound": limit, "ok": bool(ok)}
    if not ok:
        broken.append(name)
    return entry

# memory
memory = {}
for node in ("controller", "sim"):
    series = [(s["t"], s["rss_kib"][node]) for s in samples if s["rss_kib"][node] is not None]
    base = next((r for t, r in series if t >= $WARMUP_S), None)
    after = [r for t, r in series if t >= $WARMUP_S]
    growth = (max(after) - base) if base is not None else None
    memory[node] = {
        "rss_start_kib": series[0][1] if series else None,
        "rss_at_warmup_kib": base,
        "rss_end_kib": series[-1][1] if series else None,
        "rss_max_kib": max(r for _, r in series) if series else None,
        "growth_after_warmup_kib": bound(f"{node} rss growth", growth, $RSS_GROWTH_MAX_KIB,
                                         growth is not None and growth <= $RSS_GROWTH_MAX_KIB),
    }

# missed cycles: whole run (final statistics) and per minute (the samples' running totals)
stats = [(s["t"], s["stats"]) for s in samples if s["stats"]]

def window(t0, t1):
    a = max((st for t, st in stats if t <= t0), key=lambda st: st["cycles"],
            default={"cycles": 0, "missed_cycles": 0})
    b = max((st for t, st in stats if t <= t1), key=lambda st: st["cycles"], default=None)
    if b is None or b["cycles"] <= a["cycles"]:
        return None
    return (b["missed_cycles"] - a["missed_cycles"]) / (b["cycles"] - a["cycles"])

t_end = stats[-1][0] if stats else 0.0
per_minute = [window(t, t + 60.0) for t in range(0, int(t_end - 60.0) + 1, 60)]
per_minute = [m for m in per_minute if m is not None]
missed = final["missed_cycles"] / final["cycles"] if final and final["cycles"] else None
drift = (per_minute[-1] - per_minute[0]) if len(per_minute) >= 2 else None
loop = {
    "cycles": final and final["cycles"], "missed_cycles": final and final["missed_cycles"],
    "missed_fraction": bound("missed cycles", missed, $MISSED_MAX,
                             missed is not None and missed <= $MISSED_MAX),
    "missed_fraction_per_minute": [round(m, 4) for m in per_minute],
    "missed_drift_last_minus_first_minute": bound(
        "missed-cycle drift", drift, $MISSED_DRIFT_MAX, drift is None or drift <= $MISSED_DRIFT_MAX),
    "round_trip_p50_us": final and final["round_trip_p50_us"],
    "round_trip_p99_us": final and final["round_trip_p99_us"],
    "round_trip_max_us": final and final["round_trip_max_us"],
    "steps_per_s": final and final["steps_per_s"],
    "scenario_loops": final and final.get("scenario_loops"),
}

# accuracy: every run against the targets
good = [r for r in runs if "error" not in r]
errors = [r["error"] for r in runs if "error" in r]
expected = math.floor(0.9 * duration / $LOOP_S)

def worst(key):
    vals = [r[key] for r in good if r.get(key) is not None]
    return max(vals) if vals else None

def median(key):
    vals = sorted(r[key] for r in good if r.get(key) is not None)
    return vals[len(vals) // 2] if vals else None

KEYS = ("torque_nrmse", "wrench_nrmse", "lag_s", "tracking_max_rad")
# Case IV has contact in every run: a run without a force to judge was not measured whole.
unmeasured = [i for i, r in enumerate(good) if any(r.get(k) is None for k in KEYS)]
accuracy = {"runs": bound("runs measured", len(good), expected, len(good) >= expected),
            "run_errors": bound("run errors", len(errors), 0, not errors),
            "runs_without_force": bound("runs without force", len(unmeasured), 0, not unmeasured)}
for key, limit in (("torque_nrmse", $TORQUE_NRMSE_MAX), ("wrench_nrmse", $WRENCH_NRMSE_MAX),
                   ("lag_s", $LAG_MAX_S), ("tracking_max_rad", $TRACKING_MAX_RAD)):
    w = worst(key)
    accuracy[key] = {"median": median(key), **bound(key, w, limit, w is not None and w <= limit)}
accuracy["first_run"] = good[0] if good else None
accuracy["last_run"] = good[-1] if good else None

if died:
    broken.append(f"process died: {died}")
summary = {"soak_s": duration, "wall_s": t_end, "case": "IV", "noise": False,
           "rate_hz": 1000, "ok": not broken, "broken": broken,
           "memory": memory, "loop": loop, "accuracy": accuracy, "logs": logdir}
print(json.dumps(summary))
sys.exit(1 if broken else 0)
EOF
