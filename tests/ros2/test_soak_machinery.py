"""The pieces launch_scripts/soak.sh is built from, in a few seconds: the simulator's
`loop_period` (the world starts again at t = 0, the controller follows by itself), its
`stats_file` rewritten while it runs, and the monitor's `--runs` (one line of metrics per run,
each from the restart on).

Build first: cargo build --release --bins --examples.
"""

from __future__ import annotations

import json
import time

from test_nodes_interop import SIM, start_nodes, wait_for_log  # noqa: F401 (fixture)


def test_loop_period_runs_the_scenario_again_and_the_monitor_measures_each_run(
        start_nodes, spawn_rust, peer, tmp_path):
    stats = tmp_path / "loop_stats.json"
    mon = spawn_rust("smcspo_monitor", "--duration", "3.0", "--runs", "3", "--noise", "off",
                     "--quiet")
    peer.spin_for(0.5)
    ctl, sim = start_nodes(sim_args=("--ros-args", "-p", "noise:=false", "-p",
                                     "loop_period:=3.5", "-p", f"stats_file:={stats}"))
    # Three runs of 3 s of sim time, each begun at a restart but the first: the metrics window
    # (from t0 = 1 s) holds 2 s of samples of every run.
    code = mon.wait_exit(timeout=90.0)
    assert code == 0, mon.stderr()
    runs = [json.loads(ln) for ln in mon.stdout().splitlines() if ln.startswith("{")]
    assert len(runs) == 3, mon.stdout()
    for r in runs:
        assert "error" not in r, r
        assert r["noise"] is False and r["duration_s"] >= 3.0, r
        # Judged on the whole window: 2 s at 1 kHz (a sample lost on the way may be missing).
        assert r["window_samples"] >= 1900, r
        # Free motion from the home pose, noise off: the tracking of a closed loop, each time.
        assert r["tracking_max_rad"] < 1e-4, r
        assert r["free_peak_nm"] is not None and r["free_peak_nm"] < 0.01, r
    err = wait_for_log(sim, "loop_period: 3.5 s done (2 times): the world starts again at t = 0")
    cerr = ctl.stderr()
    assert cerr.count("joint_states stamps restarted at") >= 2, cerr[-3000:]
    # The statistics file is there while the simulator runs, and counts the loops.
    deadline = time.monotonic() + 10.0
    while True:
        s = json.loads(stats.read_text()) if stats.exists() else {}
        if s.get("scenario_loops", 0) >= 2:
            break
        assert time.monotonic() < deadline, s
        peer.spin_for(0.5)
    assert s["mode"] == "realtime" and s["cycles"] > 1000 and s["commands"] > 1000, s
    assert sim.running() and ctl.running()
    assert "simulation stopped" not in err
