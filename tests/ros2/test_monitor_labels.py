"""`smcspo_monitor` labels a run with what the pair reports, not with fixed defaults.

The controller's `<node>: estimator` status on `/diagnostics` gives the mode, the estimator,
the decoupling and jump rejection; in observe mode the simulator's `plant_controller` and
`plant_bandwidth_hz` parameters (asked through its `~/get_parameters`) give who drives, so that
the metrics line says `observe/<plant controller> <bandwidth> Hz` as the offline tool does for
the same configuration.

Build first: cargo build --release --bins.
"""

from __future__ import annotations

import json
import subprocess

from conftest import ROOT, rust_binary
from test_nodes_interop import start_nodes  # noqa: F401 (fixture)

LABELS = ("mode", "estimator", "decoupling", "jump_rejection")


def test_an_observe_run_over_dds_is_labelled_as_offline(start_nodes, spawn_rust, peer):
    # 2 s of simulated time in real time: the labels, not the estimate, are tested here.
    mon = spawn_rust("smcspo_monitor", "--duration", "2.0", "--runs", "1", "--noise", "off",
                     "--quiet")
    peer.spin_for(0.5)
    start_nodes(
        ctl_args=("--ros-args", "-p", "scenario:=IV", "-p", "mode:=observe",
                  "-p", "estimator:=momentum", "-p", "jump_rejection:=true"),
        sim_args=("--ros-args", "-p", "scenario:=IV", "-p", "noise:=false",
                  "-p", "plant_controller:=pd_gravity", "-p", "plant_bandwidth_hz:=4.0"))
    peer.spin_until(lambda: not mon.running(), 60.0, "the monitor to finish its run")
    assert mon.wait_exit(5.0) == 0, mon.stderr()[-3000:]
    lines = [json.loads(ln) for ln in mon.stdout().splitlines() if ln.startswith("{")]
    assert len(lines) == 1 and "error" not in lines[0], mon.stdout()
    dds = lines[0]
    assert dds["window_samples"] > 500, dds
    # The reference the robot's own controller follows is on no topic: unknown, not invented.
    assert dds["tracking_rms_rad"] is None, dds
    # Nothing to say on stderr about the labels: all of them were reported.
    assert "labelled" not in mon.stderr(), mon.stderr()[-3000:]

    offline = json.loads(subprocess.run(
        [str(rust_binary("smcspo")), "scenario", "IV", "--noise", "off", "--mode", "observe",
         "--plant-controller", "pd-gravity", "--plant-bandwidth", "4", "--estimator",
         "momentum", "--jump-rejection", "on", "--json"],
        check=True, capture_output=True, text=True, timeout=60, cwd=ROOT).stdout)
    print("DDS:", {k: dds[k] for k in LABELS}, "offline:", {k: offline[k] for k in LABELS})
    assert {k: dds[k] for k in LABELS} == {
        "mode": "observe/pd_gravity 4 Hz", "estimator": "momentum", "decoupling": "model",
        "jump_rejection": True}
    assert {k: dds[k] for k in LABELS} == {k: offline[k] for k in LABELS}
