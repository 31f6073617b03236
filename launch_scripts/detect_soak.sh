#!/usr/bin/env bash
# Detection soak: both nodes close the loop in real time at 1 kHz over DDS, on a domain of their
# own (ROS_DOMAIN_ID if set, loopback only), for DURATION_S seconds of wall time (default 600),
# on the paper's free motion (case I) with the paper's encoder noise (the simulator's default:
# 0.08 deg held 0.1 s). The simulator starts the world again at t = 0 every LOOP_S (12 s, the
# case's length), so the whole run is free motion; the controller sees the stamps restart and
# starts over (its estimate is invalid for the 0.1 s warm-up after each restart). The noise
# starts again with the world, from its seed.
#
# An rclpy subscriber counts every message on each arm's `contact_detected` and
# `collision_detected` (reliable, as `ros2 topic echo`) and the `true` ones; the controller's
# log is searched for detection events. At the end it prints one JSON summary and exits 1 if a
# level was ever raised or a topic fell silent (2 on a usage or start-up error).
#
# Usage: launch_scripts/detect_soak.sh [DURATION_S]
# (SMCSPO_BIN_DIR: the binaries from there instead of building target/release; PYTHON: an
# interpreter with rclpy, default .venv/bin/python from launch_scripts/setup_venv.sh.)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
DURATION="${1:-600}"
if ! [[ "$DURATION" =~ ^[0-9]+$ ]] || (( DURATION < 10 )); then
  echo "usage: $0 [DURATION_S >= 10] (default 600)" >&2
  exit 2
fi
LOOP_S=12
SCENARIO="${SCENARIO:-I}"  # another preset only to check that the count sees a detection
PYTHON="${PYTHON:-$ROOT/.venv/bin/python}"
if ! "$PYTHON" -c "import rclpy" 2>/dev/null; then
  echo "$PYTHON has no rclpy: run launch_scripts/setup_venv.sh or set PYTHON" >&2
  exit 2
fi

if [[ -n "${SMCSPO_BIN_DIR:-}" ]]; then
  BIN="$SMCSPO_BIN_DIR"
else
  echo "== building (release)" >&2
  cargo build --release --bins --locked 2>&1 | tail -n 1 >&2
  BIN="$ROOT/target/release"
fi

# A domain id leased as the DDS tests lease theirs (tests/ros2/conftest.py: a lock file per id,
# held while we run), unless ROS_DOMAIN_ID is given.
if [[ -z "${ROS_DOMAIN_ID:-}" ]]; then
  LOCKS="${SMCSPO_DOMAIN_LOCK_DIR:-/tmp/smcspo-ros-domains}"
  mkdir -p "$LOCKS"
  for k in $(seq 0 99); do
    d=$(( ($$ + k) % 100 + 1 ))
    exec {LOCK_FD}>>"$LOCKS/$d.lock"
    if flock -n "$LOCK_FD"; then ROS_DOMAIN_ID=$d; break; fi
    exec {LOCK_FD}>&-
  done
  [[ -n "${ROS_DOMAIN_ID:-}" ]] || { echo "no free ROS domain id in 1..100" >&2; exit 2; }
fi
export ROS_DOMAIN_ID
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export RMW_IMPLEMENTATION=rmw_fastrtps_cpp
export FASTRTPS_DEFAULT_PROFILES_FILE="$ROOT/tests/ros2/fastdds_loopback.xml"
export FASTDDS_DEFAULT_PROFILES_FILE="$FASTRTPS_DEFAULT_PROFILES_FILE"
LOGDIR="$(mktemp -d)"
echo "== detection soak: ${DURATION} s of case $SCENARIO (paper's noise) on ROS_DOMAIN_ID=$ROS_DOMAIN_ID, logs in $LOGDIR" >&2

source "$ROOT/launch_scripts/lib.sh"
trap "stop_pids 10" EXIT

# The counter first, so that it sees every message from the first one.
"$PYTHON" - "$LOGDIR/counts.json" "$DURATION" > "$LOGDIR/counter.log" 2>&1 <<'EOF' &
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool
from sensor_msgs.msg import JointState

out, duration = sys.argv[1], float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("detect_soak_counter")
topics = [f"/{arm}_arm/{level}_detected" for arm in ("left", "right")
          for level in ("contact", "collision")]
counts = {t: {"messages": 0, "true": 0, "first_true_wall_s": None} for t in topics}
js = {"messages": 0}
start = time.monotonic()

def on(t):
    def cb(m):
        c = counts[t]
        c["messages"] += 1
        if m.data:
            c["true"] += 1
            if c["first_true_wall_s"] is None:
                c["first_true_wall_s"] = round(time.monotonic() - start, 3)
    return cb

qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
subs = [node.create_subscription(Bool, t, on(t), qos) for t in topics]
js_sub = node.create_subscription(JointState, "/joint_states",
                                  lambda m: js.__setitem__("messages", js["messages"] + 1),
                                  QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT))
# Counts are written every second, so that the shell reads them whenever it stops us.
last = 0.0
while rclpy.ok() and time.monotonic() - start < duration + 30:
    rclpy.spin_once(node, timeout_sec=0.05)
    if time.monotonic() - last > 1.0:
        last = time.monotonic()
        with open(out + ".tmp", "w") as f:
            json.dump({"topics": counts, "joint_states": js}, f)
        import os
        os.replace(out + ".tmp", out)
EOF
CNT=$!
PIDS+=("$CNT")
sleep 2
"$BIN/smcspo_node" --ros-args -p scenario:="$SCENARIO" 2> "$LOGDIR/controller.log" &
CTL=$!
PIDS+=("$CTL")
sleep 0.5
"$BIN/dual_arm_sim" --ros-args -p scenario:="$SCENARIO" -p noise:=true -p loop_period:="$LOOP_S" \
  -p stats_file:="$LOGDIR/loop_stats.json" 2> "$LOGDIR/sim.log" &
SIM=$!
PIDS+=("$SIM")

START=$(date +%s)
DIED=""
while (( $(date +%s) - START < DURATION )); do
  sleep 5
  for pair in "controller:$CTL" "sim:$SIM" "counter:$CNT"; do
    kill -0 "${pair#*:}" 2>/dev/null || DIED="${DIED:+$DIED,}${pair%%:*}"
  done
  [[ -n "$DIED" ]] && break
  T=$(( $(date +%s) - START ))
  if (( T % 60 < 5 )); then echo "   $T s" >&2; fi
done
sleep 1.5  # the counter's last write

# Stop: the simulator first (its final statistics), then the controller; the counter last.
for p in "$SIM" "$CTL" "$CNT"; do
  kill -INT "$p" 2>/dev/null || true
  for _ in $(seq 100); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
done

python3 - "$LOGDIR" "$DURATION" "$DIED" "$LOOP_S" "$SCENARIO" <<'EOF'
import json, sys
logdir, duration, died, loop_s, case = sys.argv[1], float(sys.argv[2]), sys.argv[3], float(sys.argv[4]), sys.argv[5]
broken = []
try:
    counts = json.load(open(f"{logdir}/counts.json"))
except (OSError, ValueError):
    counts = None
    broken.append("no counts from the rclpy counter")
try:
    stats = json.load(open(f"{logdir}/loop_stats.json"))
except (OSError, ValueError):
    stats = None
ctl_log = open(f"{logdir}/controller.log", errors="replace").read()
events = [l for l in ctl_log.splitlines() if " detected on arm " in l]
restarts = ctl_log.count("joint_states stamps restarted at")
if counts:
    for t, c in counts["topics"].items():
        if c["true"]:
            broken.append(f"{t}: {c['true']} true")
        # On change and at 10 Hz: at least 5 a second over the run.
        if c["messages"] < 5 * duration:
            broken.append(f"{t}: only {c['messages']} messages")
if events:
    broken.append(f"{len(events)} detection events in the controller's log")
if died:
    broken.append(f"process died: {died}")
summary = {"detect_soak_s": duration, "case": case, "noise": True, "loop_s": loop_s,
           "ok": not broken, "broken": broken, "counts": counts,
           "controller_restarts_seen": restarts, "events": events[:10],
           "loop": stats and {k: stats.get(k) for k in ("cycles", "missed_cycles", "scenario_loops",
                                                          "round_trip_p50_us", "round_trip_p99_us")},
           "logs": logdir}
print(json.dumps(summary))
sys.exit(1 if broken else 0)
EOF
