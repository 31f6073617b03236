"""The installed package on its own (issue 14, item 1; docs/installed.md).

`launch_scripts/check_installed.sh build` builds the package with colcon (colcon-ros-cargo,
cargo-ament-build, from the venv) in a scratch workspace whose src/ holds a copy of the
package, then deletes the copy: the binaries' compiled-in source tree is gone. The tests run
the installed executables, found as `ros2 run` finds them (ament_index_python on the
AMENT_PREFIX_PATH that install/setup.sh sets), from a directory that is not the source tree,
on the test's own domain and loopback (conftest.py), and stop them by pid.

- with no arguments (`ros2 run smcspo smcspo_node`, `ros2 run smcspo dual_arm_sim`): both in
  the graph, their default files from the installed share, a wrench on
  /left_arm/reaction_wrench;
- with the command lines the installed launch file gives (launch_ros followed by hand, as
  test_nodes_interop.launch_command_lines does: no launch_ros on PyPI), the same;
- a missing preset names the installed share, and only it.

No skip: without colcon (or the build failing) the tests fail with the build step's reason.
"""

from __future__ import annotations

import fcntl
import os
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped

import test_nodes_interop as interop
from conftest import ROOT, RustProcess
from test_nodes_interop import CTL, CTL_EXE, SIM, SIM_EXE, all_finite, start_node

SCRIPT = ROOT / "launch_scripts" / "check_installed.sh"
BUILD_TIMEOUT_S = 1800.0
WRENCH = "/left_arm/reaction_wrench"


@dataclass
class Installed:
    install: Path  # the colcon install base (install/)
    prefix: Path  # the package's prefix (install/smcspo: colcon's isolated layout)
    share: Path  # <prefix>/share/smcspo
    source_copy: Path  # the copy the binaries were built from (deleted)
    build_s: float


def _workspace() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR") or ROOT / "target")
    if not target.is_absolute():
        target = ROOT / target
    return Path(os.environ.get("SMCSPO_INSTALLED_WS") or target / "installed-check")


@pytest.fixture(scope="module")
def installed(request):
    """The build step, once per module, holding the workspace's lock while the tests run."""
    ws = _workspace()
    ws.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(ws.with_name(ws.name + ".lock"), os.O_CREAT | os.O_RDWR, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        t0 = time.monotonic()
        try:
            r = subprocess.run(["bash", str(SCRIPT), "build"], capture_output=True, text=True,
                               timeout=BUILD_TIMEOUT_S, stdin=subprocess.DEVNULL,
                               env={**os.environ, "SMCSPO_INSTALLED_WS": str(ws)})
        except subprocess.TimeoutExpired as e:
            pytest.fail(f"{SCRIPT.name} build did not finish in {BUILD_TIMEOUT_S} s:\n{e.stdout}")
        build_s = time.monotonic() - t0
        if r.returncode != 0:
            pytest.fail(f"{SCRIPT.name} build failed (exit {r.returncode}):\n"
                        f"{r.stdout[-3000:]}\n{r.stderr[-3000:]}")
        # On the terminal past pytest's capture, so that CI's log has the build's time.
        timing = next((ln for ln in r.stdout.splitlines() if ln.startswith("colcon build:")), "")
        capture = request.config.pluginmanager.get_plugin("capturemanager")
        with capture.global_and_fixture_disabled():
            print(f"\ncheck_installed: {timing}; build step {build_s:.1f} s", flush=True)
        install = Path(r.stdout.strip().splitlines()[-1])
        prefix = install / "smcspo"
        yield Installed(install, prefix, prefix / "share" / "smcspo",
                        ws / "src" / "smcspo", build_s)
    finally:
        fcntl.flock(fd, fcntl.LOCK_UN)
        os.close(fd)


def installed_env(installed: Installed, base: dict[str, str], cwd: Path) -> dict[str, str]:
    """`base` as after `. install/setup.sh` (colcon's POSIX setup script; its bash one,
    setup.bash, comes with colcon-bash and sets the same variables), without SMCSPO_DATA_DIR."""
    base = {k: v for k, v in base.items() if k not in ("SMCSPO_DATA_DIR", "AMENT_PREFIX_PATH")}
    out = subprocess.run(["bash", "-c", '. "$1/setup.sh" >/dev/null && env -0', "bash",
                          str(installed.install)],
                         env=base, cwd=cwd, capture_output=True, check=True, timeout=60).stdout
    env = dict(kv.split("=", 1) for kv in out.decode().split("\0") if "=" in kv)
    assert env.get("AMENT_PREFIX_PATH", "").split(os.pathsep)[0] == str(installed.prefix), env
    return env


def ros2_run_path(env: dict[str, str], exe: str) -> Path:
    """Where `ros2 run smcspo EXE` finds EXE: <prefix of smcspo in the ament index>/lib/smcspo
    (ros2run's get_executable_path)."""
    from ament_index_python.packages import get_package_prefix
    with pytest.MonkeyPatch.context() as mp:  # only for this call: rclpy does not see it
        mp.setenv("AMENT_PREFIX_PATH", env["AMENT_PREFIX_PATH"])
        prefix = Path(get_package_prefix("smcspo"))
    path = prefix / "lib" / "smcspo" / exe
    assert path.is_file() and os.access(path, os.X_OK), path
    return path


@pytest.fixture
def away(tmp_path) -> Path:
    """A working directory that is not the source tree."""
    d = tmp_path / "cwd"
    d.mkdir()
    return d


@pytest.fixture
def spawn_installed(installed, ros_env, away, tmp_path):
    """spawn(exe, *args) -> RustProcess: the installed EXE, in `away`, stopped at teardown."""
    env = installed_env(installed, ros_env, away)
    started: list[RustProcess] = []

    def spawn(name: str, *args: str) -> RustProcess:
        exe = ros2_run_path(env, name)
        i = len(started)
        out, err = tmp_path / f"{name}.{i}.stdout", tmp_path / f"{name}.{i}.stderr"
        with open(out, "wb") as fo, open(err, "wb") as fe:
            proc = subprocess.Popen([str(exe), *args], env=env, cwd=away,
                                    stdin=subprocess.DEVNULL, stdout=fo, stderr=fe)
        rp = RustProcess(name, proc, out, err)
        started.append(rp)
        return rp

    yield spawn
    for rp in started:
        code = rp.stop()
        print(f"--- {rp.name} (pid {rp.pid}) exit {code}; stderr:\n{rp.stderr()[-4000:]}")


def check_pair(peer, param_client, installed: Installed, ctl, sim):
    """Both in the graph, their files from the installed share, and one wrench."""
    for node in (CTL, SIM):
        peer.wait_for_node(node)
    share = str(installed.share)
    ctl_file, = param_client(f"/{CTL}").get("control_params_file")
    sim_file, = param_client(f"/{SIM}").get("sim_params_file")
    assert ctl_file == f"{share}/params/control.yaml"
    assert sim_file == f"{share}/params/sim.yaml"
    wrench = peer.wait_for_messages(WrenchStamped, WRENCH, n=1, timeout=30.0)[0]
    f, t = wrench.wrench.force, wrench.wrench.torque
    assert all_finite([f.x, f.y, f.z, t.x, t.y, t.z])
    assert ctl.running() and sim.running()
    for p in (ctl, sim):
        assert "cannot read" not in p.stderr() and "not found" not in p.stderr(), p.stderr()


def test_the_source_copy_is_gone(installed):
    assert not installed.source_copy.exists()
    for f in ("launch/smcspo.launch.xml", "params/ros_params.yaml", "params/scenarios/IV.yaml",
              "urdf/dual_arm.urdf", "urdf/baxter/baxter.urdf"):
        assert (installed.share / f).is_file(), f


def test_ros2_run_with_no_arguments(spawn_installed, peer, param_client, installed):
    ctl = start_node(spawn_installed, peer, CTL_EXE, CTL)
    peer.spin_for(0.5)
    sim = start_node(spawn_installed, peer, SIM_EXE, SIM)
    check_pair(peer, param_client, installed, ctl, sim)


def test_launch_file_command_lines_from_the_share(spawn_installed, peer, param_client,
                                                  installed, monkeypatch):
    # $(find-pkg-share smcspo) is the installed share, and the launch file the installed one.
    monkeypatch.setattr(interop, "ROOT", installed.share)
    monkeypatch.setattr(interop, "LAUNCH_FILE", installed.share / "launch" / "smcspo.launch.xml")
    cmds = interop.launch_command_lines()
    assert set(cmds) == {CTL, SIM}, cmds
    for name, cmd in cmds.items():
        paths = [a for a in cmd if a.startswith("/") or "_file:=/" in a]
        assert paths and all(str(installed.share) in a for a in paths), (name, cmd)
    ctl = start_node(spawn_installed, peer, cmds[CTL][0], CTL, *cmds[CTL][1:])
    peer.spin_for(0.5)
    sim = start_node(spawn_installed, peer, cmds[SIM][0], SIM, *cmds[SIM][1:])
    check_pair(peer, param_client, installed, ctl, sim)


def test_a_missing_preset_names_the_installed_share(installed, ros_env, away):
    env = installed_env(installed, ros_env, away)
    r = subprocess.run([str(ros2_run_path(env, "smcspo")), "scenario", "no_such_preset"],
                       env=env, cwd=away, capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    assert (f"params/scenarios/no_such_preset.yaml: not found in {installed.share} "
            "(installed package)\n") in r.stderr, r.stderr
