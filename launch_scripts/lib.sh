# Sourced by the launch scripts: the processes they start go into PIDS, and `stop_pids` stops
# them by pid (SIGINT, then SIGKILL after GRACE_S seconds, default 5), so nothing is left running.
PIDS=()
stop_pids() {
  local grace="${1:-5}" p
  for p in "${PIDS[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do
    for _ in $(seq $((grace * 10))); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$p" 2>/dev/null || true
  done
}
