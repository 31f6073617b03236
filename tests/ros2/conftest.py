"""Fixtures for ROS 2 interop tests: our Rust nodes against rclpy (Fast DDS).

Isolation and safety:
- every test leases its own ROS_DOMAIN_ID in 1..100 with a lock file, so that parallel
  pytest runs (or xdist workers) on this machine never share one; the Rust tests take the
  same locks (ros2_infra::context::lease_domain);
- all DDS traffic stays on loopback: rclpy via ROS_AUTOMATIC_DISCOVERY_RANGE=
  LOCALHOST (no multicast, unicast localhost initial peers) plus a Fast DDS
  profile (fastdds_loopback.xml: UDPv4 transport whitelisting 127.0.0.1),
  our nodes via the same variable (see crates/ros2-infra/src/context.rs).
  `test_traffic_stays_on_loopback` checks this host's multicast and socket tables;
- Rust processes are always stopped (SIGINT, then SIGKILL after a timeout),
  even when a test fails.

Run: bash launch_scripts/setup_venv.sh && cargo build --release --bins --examples
     && .venv/bin/python -m pytest tests/ros2 -v
(binaries are looked up in $SMCSPO_BIN_DIR, $CARGO_TARGET_DIR/release, then target/release)
"""

from __future__ import annotations

import fcntl
import os
import signal
import subprocess
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional

import pytest

# Must be in the environment before rclpy initializes the rmw.
os.environ["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_LOCALHOST_ONLY", None)  # deprecated; would only warn
os.environ["ROS_STATIC_PEERS"] = ""
# Fast DDS 2.14 (Jazzy) reads FASTRTPS_DEFAULT_PROFILES_FILE (3.x: FASTDDS_...).
# The profile binds its UDP listeners to 127.0.0.1 only; without it,
# LOCALHOST mode still listens on 0.0.0.0 and advertises the eth0 address.
_PROFILE = str(Path(__file__).with_name("fastdds_loopback.xml"))
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", _PROFILE)
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", _PROFILE)

import rclpy  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DOMAIN_LOCK_DIR = Path(os.environ.get("SMCSPO_DOMAIN_LOCK_DIR", "/tmp/smcspo-ros-domains"))
DOMAIN_RANGE = range(1, 101)  # rcl recommends 0..101; 0 is everyone's default
STOP_TIMEOUT_S = 10.0


# --------------------------------------------------------------------------
# Domain id and environment


@pytest.fixture
def ros_domain_id():
    """A ROS_DOMAIN_ID unique on this machine for the duration of one test."""
    DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
    ids = list(DOMAIN_RANGE)
    # Start at a pid-dependent offset so concurrent runs rarely even contend.
    start = zlib.crc32(f"{os.getpid()}".encode()) % len(ids)
    for k in range(len(ids)):
        dom = ids[(start + k) % len(ids)]
        fd = os.open(DOMAIN_LOCK_DIR / f"{dom}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        try:
            yield dom
        finally:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        return
    pytest.fail("no free ROS domain id in 1..100 (all locked by other test runs)")


@pytest.fixture
def ros_env(ros_domain_id) -> dict[str, str]:
    """Environment for Rust node subprocesses: same domain, loopback only."""
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(ros_domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        RUST_BACKTRACE="1",
    )
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


# --------------------------------------------------------------------------
# Rust processes


def rust_binary(name: str, example: bool = False) -> Path:
    """Path of a release binary (or example) of this package."""
    dirs = []
    if os.environ.get("SMCSPO_BIN_DIR"):
        dirs.append(Path(os.environ["SMCSPO_BIN_DIR"]))
    if os.environ.get("CARGO_TARGET_DIR"):
        dirs.append(Path(os.environ["CARGO_TARGET_DIR"]) / "release")
    dirs.append(ROOT / "target" / "release")
    for d in dirs:
        p = (d / "examples" / name) if example else (d / name)
        if p.is_file() and os.access(p, os.X_OK):
            return p
    kind = f"--example {name}" if example else f"--bin {name}"
    pytest.fail(
        f"binary '{name}' not found in {[str(d) for d in dirs]}; "
        f"build it with: cargo build --release {kind}"
    )


@dataclass
class RustProcess:
    """A Rust node subprocess; output goes to files under the test's tmp dir."""

    name: str
    proc: subprocess.Popen
    stdout_path: Path
    stderr_path: Path
    returncode: Optional[int] = None

    @property
    def pid(self) -> int:
        return self.proc.pid

    def running(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout: float = STOP_TIMEOUT_S) -> int:
        """SIGINT, wait, then SIGKILL. Returns the exit code (-9 if killed)."""
        if self.proc.poll() is None:
            try:
                os.kill(self.proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.returncode = self.proc.returncode
        return self.returncode

    def wait_exit(self, timeout: float) -> int:
        self.returncode = self.proc.wait(timeout=timeout)
        return self.returncode

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")

    def stdout(self) -> str:
        return self.stdout_path.read_text(errors="replace")


@pytest.fixture
def spawn_rust(ros_env, tmp_path):
    """Factory: spawn_rust(name, *args, example=False, env=None) -> RustProcess.

    Every process started is stopped at teardown, whatever the test outcome;
    its stderr is printed on failure by pytest's captured output.
    """
    started: list[RustProcess] = []

    def spawn(name: str, *args: str, example: bool = False, env: Optional[dict] = None):
        exe = rust_binary(name, example=example)
        i = len(started)
        out = tmp_path / f"{name}.{i}.stdout"
        err = tmp_path / f"{name}.{i}.stderr"
        with open(out, "wb") as fo, open(err, "wb") as fe:
            proc = subprocess.Popen(
                [str(exe), *args],
                env=env or ros_env,
                stdin=subprocess.DEVNULL,
                stdout=fo,
                stderr=fe,
                cwd=ROOT,
            )
        rp = RustProcess(name, proc, out, err)
        started.append(rp)
        return rp

    yield spawn
    for rp in started:
        code = rp.stop()
        print(f"--- {rp.name} (pid {rp.pid}) exit {code}; stderr:\n{rp.stderr()[-4000:]}")


# --------------------------------------------------------------------------
# rclpy peer


@dataclass
class Peer:
    """An rclpy node on the test's domain, with waiting helpers."""

    context: Any
    node: Node
    executor: SingleThreadedExecutor
    _clients: dict = field(default_factory=dict)

    def spin_until(self, pred: Callable[[], Any], timeout: float, what: str = "condition"):
        """Spin until pred() is truthy; returns its value or fails naming `what`."""
        deadline = time.monotonic() + timeout
        while True:
            v = pred()
            if v:
                return v
            if time.monotonic() > deadline:
                pytest.fail(f"timed out after {timeout:.1f} s waiting for {what}")
            self.executor.spin_once(timeout_sec=0.05)

    def spin_for(self, seconds: float):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    # graph ---------------------------------------------------------------
    def has_node(self, name: str, namespace: str = "/") -> bool:
        return (name, namespace) in self.node.get_node_names_and_namespaces()

    def wait_for_node(self, name: str, namespace: str = "/", timeout: float = 15.0):
        try:
            self.spin_until(lambda: self.has_node(name, namespace), timeout,
                            f"node {namespace.rstrip('/')}/{name} in the graph")
        except BaseException:
            print("graph nodes:", self.node.get_node_names_and_namespaces())
            raise

    def wait_for_node_gone(self, name: str, namespace: str = "/", timeout: float = 10.0):
        self.spin_until(lambda: not self.has_node(name, namespace), timeout,
                        f"node {namespace.rstrip('/')}/{name} to leave the graph")

    def topic_types(self) -> dict[str, list[str]]:
        return dict(self.node.get_topic_names_and_types())

    def wait_for_topic(self, topic: str, type_name: str, timeout: float = 15.0):
        self.spin_until(lambda: type_name in self.topic_types().get(topic, []), timeout,
                        f"topic {topic} [{type_name}]")

    # messages ------------------------------------------------------------
    def collect(self, msg_type, topic: str, qos: QoSProfile | int = 10) -> list:
        """Subscribe and return the (growing) list of received messages."""
        got: list = []
        self.node.create_subscription(msg_type, topic, got.append, qos)
        return got

    def wait_for_messages(self, msg_type, topic: str, n: int = 1, timeout: float = 15.0,
                          qos: QoSProfile | int = 10, pred: Callable[[Any], bool] = lambda m: True):
        got = self.collect(msg_type, topic, qos)
        self.spin_until(lambda: len([m for m in got if pred(m)]) >= n, timeout,
                        f"{n} message(s) on {topic}")
        return [m for m in got if pred(m)]

    # services ------------------------------------------------------------
    def call(self, srv_type, service: str, request, timeout: float = 10.0):
        key = (srv_type, service)
        if key not in self._clients:
            self._clients[key] = self.node.create_client(srv_type, service)
        client = self._clients[key]
        self.spin_until(lambda: client.service_is_ready(), timeout, f"service {service}")
        future = client.call_async(request)
        self.spin_until(future.done, timeout, f"response from {service}")
        return future.result()


@pytest.fixture
def peer(ros_domain_id):
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=ros_domain_id)
    node = rclpy.create_node(f"pytest_peer_{os.getpid()}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        yield Peer(context, node, executor)
    finally:
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown()
        rclpy.shutdown(context=context)


# --------------------------------------------------------------------------
# Parameters through the standard rcl_interfaces services (what `ros2 param`
# does; the ros2cli packages are not on PyPI).


class ParamClient:
    def __init__(self, peer: Peer, node_fqn: str):
        self.peer = peer
        self.node = node_fqn.rstrip("/")

    def list(self, prefixes=(), depth: int = 0) -> list[str]:
        from rcl_interfaces.srv import ListParameters
        req = ListParameters.Request(prefixes=list(prefixes), depth=depth)
        return list(self.peer.call(ListParameters, f"{self.node}/list_parameters", req).result.names)

    def get(self, *names: str):
        """Python values (None for NOT_SET), as rclpy's Parameter would give."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        req = GetParameters.Request(names=list(names))
        resp = self.peer.call(GetParameters, f"{self.node}/get_parameters", req)
        return [parameter_value_to_python(v) for v in resp.values]

    def get_types(self, *names: str) -> list[int]:
        from rcl_interfaces.srv import GetParameterTypes
        req = GetParameterTypes.Request(names=list(names))
        return list(self.peer.call(GetParameterTypes, f"{self.node}/get_parameter_types", req).types)

    def set(self, name: str, value):
        """Returns rcl_interfaces/SetParametersResult (successful, reason)."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        req = SetParameters.Request(parameters=[Parameter(name, value=value).to_parameter_msg()])
        return self.peer.call(SetParameters, f"{self.node}/set_parameters", req).results[0]


@pytest.fixture
def param_client(peer):
    return lambda node_fqn: ParamClient(peer, node_fqn)


# --------------------------------------------------------------------------
# Loopback accounting
