"""Interop of the two node executables with rclpy / Fast DDS (ROS 2 Jazzy from PyPI).

`smcspo_node` (node /smcspo_controller) and `dual_arm_sim` (node /dual_arm_sim) are started
as subprocesses (conftest's `spawn_rust`: own ROS_DOMAIN_ID, loopback only, stopped by PID
at teardown whatever the outcome) and looked at the way ROS 2 tools would: the graph, topic
types, messages with reliable and best-effort readers, the standard parameter services,
`~/reset`, SIGINT, params files and the launch file's command lines.

Our two nodes are started one after the other (each waited for in rclpy's graph): started in
the same instant, they are sometimes never listed by Fast DDS (see test_probe_interop.py).

Build first: cargo build --release --bins --examples  (CARGO_TARGET_DIR is honoured).
"""

from __future__ import annotations

import json
import math
import random
import re
import os
import signal
import struct
import subprocess
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from conftest import ROOT, rust_binary

CTL, SIM = "smcspo_controller", "dual_arm_sim"
CTL_EXE, SIM_EXE = "smcspo_node", "dual_arm_sim"
JOINTS = [f"{arm}_joint_{i}" for arm in ("left", "right") for i in (1, 2, 3)]
HOME_ARM = [-math.pi / 2, math.pi / 2, -math.pi / 4]
HOME = HOME_ARM * 2  # model order: left 1..3, right 1..3
EFFORT_LIMIT = 10.0  # N m, the URDF's effort limit of every joint
PARAMS_FILE = ROOT / "params" / "ros_params.yaml"
LAUNCH_FILE = ROOT / "launch" / "smcspo.launch.xml"

RELIABLE = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
# rclcpp's ClockQoS (what a node with use_sim_time subscribes /clock with).
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT,
                       durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_LAST)


def ros_type(cls) -> str:
    """'sensor_msgs/msg/JointState' for sensor_msgs.msg.JointState."""
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


CONTROLLER_PUBLISHES = {
    "/joint_effort": Float64MultiArray,
    "/left_arm/reaction_wrench": WrenchStamped,
    "/right_arm/reaction_wrench": WrenchStamped,
    "/left_arm/reaction_wrench_in_base": WrenchStamped,
    "/right_arm/reaction_wrench_in_base": WrenchStamped,
    "/external_torque": JointState,
    "/desired_joint_states": JointState,
    f"/{CTL}/estimated_joint_states": JointState,
}
CONTROLLER_SUBSCRIBES = {"/joint_states": JointState}
SIM_PUBLISHES = {
    "/joint_states": JointState,
    "/clock": Clock,
    "/sim/left_arm/contact_wrench": WrenchStamped,
    "/sim/right_arm/contact_wrench": WrenchStamped,
    "/sim/external_torque": JointState,
    "/sim/true_joint_states": JointState,
}
SIM_SUBSCRIBES = {"/joint_effort": Float64MultiArray}


# --------------------------------------------------------------------------
# helpers


def secs(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def all_finite(xs) -> bool:
    return all(math.isfinite(x) for x in xs)


def wait_for_log(proc, needle: str, timeout: float = 10.0, peer=None) -> str:
    """Wait until the process's stderr contains `needle` (spinning `peer` meanwhile)."""
    deadline = time.monotonic() + timeout
    while True:
        err = proc.stderr()
        if needle in err:
            return err
        if not proc.running():
            pytest.fail(f"{proc.name} exited ({proc.proc.poll()}) before logging {needle!r}:\n{err}")
        if time.monotonic() > deadline:
            pytest.fail(f"{proc.name} did not log {needle!r} within {timeout} s:\n{err[-3000:]}")
        if peer is not None:
            peer.spin_for(0.05)
        else:
            time.sleep(0.05)


def start_node(spawn_rust, peer, exe: str, node: str, *args: str):
    """Start a node executable, wait until rclpy lists it and its loop runs.

    "ready on domain" is logged just before the node's main loop (which installs the SIGINT
    handler), after every endpoint is created.
    """
    p = spawn_rust(exe, *args)
    peer.wait_for_node(node)
    wait_for_log(p, "ready on domain", timeout=15.0, peer=peer)
    return p


@pytest.fixture
def start_nodes(spawn_rust, peer):
    """start_nodes(ctl_args=(), sim_args=()) -> (controller, sim), one after the other."""
    def start(ctl_args=(), sim_args=()):
        ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, *ctl_args)
        peer.spin_for(0.5)  # see the module docstring
        sim = start_node(spawn_rust, peer, SIM_EXE, SIM, *sim_args)
        return ctl, sim
    return start


def model_gravity(q) -> list[float]:
    """Gravity torques of the model at q (model joint order), from `smcspo model --json`."""
    exe = rust_binary("smcspo")
    out = subprocess.run(
        [str(exe), "model", "--urdf", str(ROOT / "urdf" / "dual_arm.urdf"),
         "--arms", "left:left_ee,right:right_ee", "--q", ",".join(repr(x) for x in q), "--json"],
        check=True, capture_output=True, text=True, timeout=30, cwd=ROOT)
    arms = json.loads(out.stdout)["arms"]
    assert [j for a in arms for j in a["joints"]] == JOINTS, arms
    return [g for a in arms for g in a["gravity"]]


def package_params() -> dict[str, dict]:
    """params/ros_params.yaml as {node: {name: value}}, the wildcard section merged in."""
    doc = yaml.safe_load(PARAMS_FILE.read_text())
    shared = doc["/**"]["ros__parameters"]
    return {node: {**shared, **doc[node]["ros__parameters"]} for node in (CTL, SIM)}


def assert_params(params, expected: dict, node: str):
    names = list(expected)
    got = dict(zip(names, params.get(*names)))
    for n in names:
        want = expected[n]
        if isinstance(want, float):
            assert got[n] == pytest.approx(want), (node, n, got[n], want)
        else:
            assert got[n] == want, (node, n, got[n], want)


# --------------------------------------------------------------------------
# 1. graph


def test_graph_shows_nodes_topics_and_services(start_nodes, peer, param_client):
    ctl, sim = start_nodes()
    assert peer.has_node(CTL) and peer.has_node(SIM)
    assert "real time at 1000 Hz" in sim.stderr(), sim.stderr()

    expected = {t: ros_type(c) for t, c in
                {**CONTROLLER_PUBLISHES, **SIM_PUBLISHES, **SIM_SUBSCRIBES}.items()}

    def missing():
        types = peer.topic_types()
        return {t: ty for t, ty in expected.items() if ty not in types.get(t, [])}

    try:
        peer.spin_until(lambda: not missing(), 15.0, "every topic with its type")
    except BaseException:
        print("missing:", missing(), "\ngraph:", peer.topic_types())
        raise
    # Exactly one type per topic (no second, mismatched type anywhere in the graph), but
    # /clock: see test_clock_topic_has_one_type.
    types = peer.topic_types()
    for t, ty in expected.items():
        if t != "/clock":
            assert types[t] == [ty], (t, types[t])

    def by_node(getter, node):
        return dict(getter(node, "/"))

    def endpoints_ok():
        cp = by_node(peer.node.get_publisher_names_and_types_by_node, CTL)
        cs = by_node(peer.node.get_subscriber_names_and_types_by_node, CTL)
        sp = by_node(peer.node.get_publisher_names_and_types_by_node, SIM)
        ss = by_node(peer.node.get_subscriber_names_and_types_by_node, SIM)
        return (all(ros_type(c) in cp.get(t, []) for t, c in CONTROLLER_PUBLISHES.items())
                and all(ros_type(c) in cs.get(t, []) for t, c in CONTROLLER_SUBSCRIBES.items())
                and all(ros_type(c) in sp.get(t, []) for t, c in SIM_PUBLISHES.items())
                and all(ros_type(c) in ss.get(t, []) for t, c in SIM_SUBSCRIBES.items())
                and "/joint_states" not in cp and "/joint_effort" not in sp)

    peer.spin_until(endpoints_ok, 10.0, "publishers/subscribers listed per node")

    want_srv = {f"/{n}/reset": "std_srvs/srv/Trigger" for n in (CTL, SIM)}
    for n in (CTL, SIM):
        for s in ("get_parameters", "set_parameters", "list_parameters", "describe_parameters",
                  "get_parameter_types", "set_parameters_atomically"):
            want_srv[f"/{n}/{s}"] = None

    def services_ok():
        srvs = dict(peer.node.get_service_names_and_types())
        return all(s in srvs and (ty is None or ty in srvs[s]) for s, ty in want_srv.items())

    peer.spin_until(services_ok, 10.0, "~/reset and the parameter services of both nodes")
    ctl_srvs = dict(peer.node.get_service_names_and_types_by_node(CTL, "/"))
    assert ctl_srvs.get(f"/{CTL}/reset") == ["std_srvs/srv/Trigger"], ctl_srvs

    # Started without a params file, the nodes have the values of params/ros_params.yaml
    # (the file documents the defaults).
    for node, expected_values in package_params().items():
        assert_params(param_client(f"/{node}"), expected_values, node)
    assert ctl.running() and sim.running()


def test_clock_topic_has_one_type(start_nodes, peer):
    """/clock has one type on the graph, rosgraph_msgs/msg/Clock, so that `ros2 topic echo
    /clock` takes it. ros2-client 0.12.1's spinner subscribed it as builtin_interfaces/msg/Time
    (the bug rclpy#303 and rclnodejs#927 had); the package builds a patched copy
    (vendor/ros2-client/PATCHED.md). Both nodes: each one's spinner subscribes /clock."""
    start_nodes()
    peer.wait_for_topic("/clock", "rosgraph_msgs/msg/Clock")
    peer.spin_for(0.5)
    assert peer.topic_types()["/clock"] == ["rosgraph_msgs/msg/Clock"]


# --------------------------------------------------------------------------
# 2. messages, reliable and best-effort readers


def check_wrench(w, frames):
    assert w.header.frame_id in frames, w.header.frame_id
    f, tq = w.wrench.force, w.wrench.torque
    assert all_finite([f.x, f.y, f.z, tq.x, tq.y, tq.z]), w


def test_messages_decode_with_reliable_and_best_effort_readers(start_nodes, peer):
    # 200 Hz keeps rclpy (two readers on each of 12 topics) from starving our nodes of CPU.
    start_nodes(sim_args=("--ros-args", "-p", "rate_hz:=200.0"))
    topics = {**CONTROLLER_PUBLISHES, **SIM_PUBLISHES}
    got = {}
    subs = []
    for topic, cls in topics.items():
        for qname, qos in (("reliable", RELIABLE), ("best_effort", BEST_EFFORT)):
            if topic == "/clock" and qname == "best_effort":
                qos = CLOCK_QOS
            lst: list = []
            subs.append(peer.node.create_subscription(cls, topic, lst.append, qos))
            got[(topic, qname)] = lst

    def short():
        return sorted(k for k, v in got.items() if len(v) < 5)

    try:
        peer.spin_until(lambda: not short(), 20.0, "5 messages on every topic, both QoS")
    except BaseException:
        print("too few messages:", short())
        raise
    for s in subs:
        peer.node.destroy_subscription(s)

    clock_max = max(secs(c.clock) for q in ("reliable", "best_effort")
                    for c in got[("/clock", q)])
    for (topic, qname), msgs in got.items():
        where = f"{topic} ({qname})"
        for m in msgs:
            if isinstance(m, WrenchStamped):
                arm = "left" if "left_arm" in topic else "right"
                # The base-frame estimate is in the URDF's root link's frame.
                check_wrench(m, {"world" if topic.endswith("_in_base") else f"{arm}_ee"})
                # Stamps are sim time (from joint_states), not the wall clock.
                assert 0.0 <= secs(m.header.stamp) <= clock_max + 1.0, (where, m.header)
                if not topic.startswith("/sim/"):
                    # Published only once the estimate is valid (warm-up 0.1 s of sim time).
                    assert secs(m.header.stamp) >= 0.1 - 1e-6, (where, m.header)
            elif isinstance(m, Float64MultiArray):
                assert len(m.data) == 6, (where, m.data)
                assert all_finite(m.data), (where, m.data)
                assert all(abs(x) <= EFFORT_LIMIT + 1e-9 for x in m.data), (where, m.data)
                assert list(m.layout.dim) == [] and m.layout.data_offset == 0
            elif isinstance(m, JointState):
                assert list(m.name) == JOINTS, (where, m.name)
                assert 0.0 <= secs(m.header.stamp) <= clock_max + 1.0, (where, m.header)
                fields = {"position": m.position, "velocity": m.velocity, "effort": m.effort}
                present = {
                    "/joint_states": ("position", "velocity", "effort"),
                    "/sim/true_joint_states": ("position", "velocity", "effort"),
                    "/external_torque": ("effort",),
                    "/sim/external_torque": ("effort",),
                    "/desired_joint_states": ("position", "velocity"),
                    f"/{CTL}/estimated_joint_states": ("position", "velocity"),
                }[topic]
                for name, values in fields.items():
                    if name in present:
                        assert len(values) == 6 and all_finite(values), (where, name, values)
                    else:
                        assert len(values) == 0, (where, name, values)
                if topic in ("/sim/true_joint_states", "/joint_states"):
                    # Applied effort, clamped at the limits.
                    assert all(abs(e) <= EFFORT_LIMIT + 1e-9 for e in m.effort), (where, m.effort)
            elif isinstance(m, Clock):
                pass
            else:  # pragma: no cover
                raise AssertionError(type(m))
        # Sim time never goes back (it stands still at 0 until the first effort command).
        if topic == "/clock":
            t = [secs(c.clock) for c in msgs]
        else:
            t = [secs(m.header.stamp) for m in msgs if hasattr(m, "header")]
        assert all(b >= a for a, b in zip(t, t[1:])), (where, t)
    clock = [secs(c.clock) for c in got[("/clock", "reliable")]]
    assert clock[-1] > clock[0], clock


def test_closed_loop_over_dds_tracks_the_reference(spawn_rust, peer):
    """Simulator (1 kHz, real time) and controller over DDS follow the reference from t = 0.

    The simulator is started first: until the first effort command it must hold the world
    at its initial state (stamp 0) rather than let the arms fall under gravity, or the
    controller, discovered 0.1-1 s later, starts 0.4 rad off at 8 rad/s.
    """
    deep_be = QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT)
    truth = peer.collect(JointState, "/sim/true_joint_states", deep_be)
    desired = peer.collect(JointState, "/desired_joint_states", deep_be)
    start_node(spawn_rust, peer, SIM_EXE, SIM)
    peer.spin_until(lambda: len(truth) >= 20, 15.0, "20 messages of the simulator alone")
    for m in truth:
        assert secs(m.header.stamp) == 0.0, "the world runs without a controller"
        assert list(m.position) == pytest.approx(HOME, abs=1e-9), list(m.position)

    start_node(spawn_rust, peer, CTL_EXE, CTL)
    peer.spin_until(lambda: desired and secs(desired[-1].header.stamp) > 1.0, 15.0,
                    "1 s of the closed loop")
    by_stamp = {secs(d.header.stamp): d for d in desired}
    pairs = [(m, by_stamp[secs(m.header.stamp)]) for m in truth
             if secs(m.header.stamp) in by_stamp]
    assert len(pairs) >= 50, (len(pairs), len(truth), len(desired))
    worst = max((abs(q - qd), secs(m.header.stamp), i)
                for m, d in pairs for i, (q, qd) in enumerate(zip(m.position, d.position)))
    assert worst[0] < 0.02, f"tracking error {worst[0]:.3f} rad at t = {worst[1]:.3f} s, " \
                            f"joint {JOINTS[worst[2]]}"
    # From its first step on, the world stayed near the home pose (the reference starts
    # there and moves at most 0.7 rad/s).
    for m in truth:
        t = secs(m.header.stamp)
        if t <= 0.1:
            assert list(m.position) == pytest.approx(HOME, abs=0.07 * t + 0.01), (t, m.position)


# --------------------------------------------------------------------------
# 3. rclpy in place of the simulator


def test_rclpy_replaces_the_simulator(spawn_rust, peer):
    gravity = model_gravity(HOME)
    # Sanity of the expectation itself (hanging link 1, link 2 horizontal).
    assert 0.5 < gravity[0] < 3.0 and 0.5 < gravity[3] < 3.0, gravity

    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL)
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    efforts: list = []
    effort_sub = peer.node.create_subscription(
        Float64MultiArray, "/joint_effort", lambda m: efforts.append((time.monotonic(), m)), deep)
    desired: list = []
    desired_sub = peer.node.create_subscription(
        JointState, "/desired_joint_states", desired.append, deep)
    pub = peer.node.create_publisher(JointState, "/joint_states", 10)
    peer.spin_until(lambda: pub.get_subscription_count() > 0, 10.0,
                    "the controller's joint_states subscription to match")
    peer.spin_until(lambda: effort_sub.get_publisher_count() > 0
                    and desired_sub.get_publisher_count() > 0, 10.0,
                    "our readers to match the controller's writers")
    peer.spin_for(0.2)

    # The 6 joints shuffled, plus a joint of another robot the controller must ignore.
    rng = random.Random(7)
    names = JOINTS + ["other_robot_joint_1"]
    rng.shuffle(names)
    pos = dict(zip(JOINTS, HOME), other_robot_joint_1=0.3)
    msg = JointState()
    msg.header.frame_id = ""
    msg.name = names
    msg.position = [pos[n] for n in names]

    rate, duration, t0 = 250.0, 1.0, 1000.0
    dt = 1.0 / rate
    sent: list[float] = []
    t_start = time.monotonic()
    next_t = t_start
    for k in range(int(duration * rate)):
        t = t0 + k * dt
        msg.header.stamp.sec = int(t)
        msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
        pub.publish(msg)
        sent.append(secs(msg.header.stamp))
        next_t += dt
        while (rem := next_t - time.monotonic()) > 0:
            peer.executor.spin_once(timeout_sec=min(rem, 0.002))
    t_stop = time.monotonic()
    peer.spin_for(0.3)  # the rest, then the safe command after state_timeout (50 ms)

    live = [m for (tm, m) in efforts if tm <= t_stop + 0.02]
    after = [m for (tm, m) in efforts if tm > t_stop + 0.15]
    assert len(live) >= 0.5 * len(sent), (len(live), len(sent))
    for m in live + after:
        assert len(m.data) == 6 and all_finite(m.data), list(m.data)
        assert all(abs(x) <= EFFORT_LIMIT + 1e-9 for x in m.data), list(m.data)

    # At the start the reference is at the measurement: the command is gravity compensation.
    first = [list(m.data) for m in live[:10]]
    for e in first:
        assert 0.5 < e[0] < 3.0 and 0.5 < e[3] < 3.0, e  # left/right joint 1
        for i, (x, g) in enumerate(zip(e, gravity)):
            assert abs(x - g) < 0.25 * abs(g) + 0.1, (i, e, gravity)
    # Over the whole second (the reference moves away from the pose we hold): joint 1 of
    # each arm keeps holding the arm up.
    for m in live:
        assert 0.0 < m.data[0] <= EFFORT_LIMIT and 0.0 < m.data[3] <= EFFORT_LIMIT, list(m.data)

    # The controller keeps time from our stamps (sim time 1000 s), never the wall clock.
    sent_set = set(round(s, 6) for s in sent)
    assert desired, "no desired_joint_states"
    assert all(round(secs(d.header.stamp), 6) in sent_set for d in desired), \
        [secs(d.header.stamp) for d in desired[:5]]
    assert list(desired[0].name) == JOINTS

    # Silence: after state_timeout the safe command is gravity at the last position, exactly.
    assert after, "no safe command after joint_states stopped"
    for m in after:
        assert list(m.data) == pytest.approx(gravity, abs=1e-6), (list(m.data), gravity)
    err = wait_for_log(ctl, "no valid joint_states for 50 ms")
    assert "joint_states refused" not in err, err


# --------------------------------------------------------------------------
# 4. parameters through rcl_interfaces services


def test_parameters_through_standard_services(start_nodes, peer, param_client):
    ctl, sim = start_nodes()
    params = param_client(f"/{CTL}")
    names = params.list()
    for n in ("lambda_d", "eps0", "eps", "estimator", "decoupling", "scenario", "joints",
              "state_timeout", "safe_command", "robot_description_file", "arms",
              "use_sim_time"):
        assert n in names, names
    assert params.get("lambda_d", "decoupling", "estimator") == [120.0, "model", "spo"]

    r = params.set("lambda_d", 150.0)
    assert r.successful, r.reason
    assert params.get("lambda_d") == [150.0]
    # The loop acts on it at its next joint_states (the simulator publishes at 1 kHz).
    wait_for_log(ctl, "design changed: λd = 150", peer=peer)

    r = params.set("decoupling", "paper")
    assert not r.successful and "decoupling" in r.reason and "startup" in r.reason, r
    for wrong_type in ("fast", 200, True, [1.0]):
        r = params.set("lambda_d", wrong_type)
        assert not r.successful and "type" in r.reason.lower(), (wrong_type, r)
    for bad in (0.5, 1e5, float("nan")):
        r = params.set("lambda_d", bad)
        assert not r.successful and "lambda_d" in r.reason, (bad, r)
    r = params.set("estimator", "kalman")
    assert not r.successful and r.reason, r
    r = params.set("estimator", "momentum")
    assert r.successful, r.reason
    wait_for_log(ctl, "estimator changed to momentum", peer=peer)
    assert params.get("lambda_d", "decoupling", "estimator") == [150.0, "model", "momentum"]

    # The simulator's startup-only parameters are refused too.
    r = param_client(f"/{SIM}").set("mode", "lockstep")
    assert not r.successful and "mode" in r.reason, r

    # Still running, still commanding finite efforts.
    efforts = peer.wait_for_messages(Float64MultiArray, "/joint_effort", n=3, qos=BEST_EFFORT)
    assert all(all_finite(m.data) and len(m.data) == 6 for m in efforts)
    assert ctl.running() and sim.running()
    assert "design change refused" not in ctl.stderr()


# --------------------------------------------------------------------------
# 5. ~/reset


def test_reset_services_answer_success(start_nodes, peer):
    ctl, sim = start_nodes()
    deep_be = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
    states = peer.collect(JointState, "/joint_states", deep_be)
    desired = peer.collect(JointState, "/desired_joint_states", deep_be)
    peer.spin_until(lambda: states and secs(states[-1].header.stamp) > 0.5, 15.0,
                    "0.5 s of simulated time")

    r = peer.call(Trigger, f"/{CTL}/reset", Trigger.Request())
    assert r.success and r.message, r
    wait_for_log(ctl, "reset: observers and reference start again", peer=peer)

    before = secs(states[-1].header.stamp)
    n_states, n_desired = len(states), len(desired)
    r = peer.call(Trigger, f"/{SIM}/reset", Trigger.Request())
    assert r.success and r.message, r
    wait_for_log(sim, "reset: the world is back at its initial state", peer=peer)
    # Sim time starts again at 0, and the controller follows it (after its state timeout).
    peer.spin_until(lambda: any(secs(m.header.stamp) < before for m in states[n_states:]),
                    15.0, "joint_states stamps restarting after the simulator's reset")
    peer.spin_until(lambda: any(secs(m.header.stamp) < before for m in desired[n_desired:]),
                    15.0, "the controller following the restarted sim time")
    err = wait_for_log(ctl, "joint_states stamps restarted at", timeout=20.0, peer=peer)
    # ... reference included: it starts again at the first stamp taken after the restart, t0
    # (joint 1 of case IV rises by pi/4 s((t - t0) / 1.12 s), s(x) = 1 - (1 + x + x^2/2) e^-x),
    # not from when the controller was reset (0.5 s on the old clock).
    t0 = float(re.search(r"joint_states stamps restarted at (\S+) s", err).group(1))

    def restarted():
        # From the restarted run's first state on, in arrival order: desired states of the old
        # run (the controller's ~/reset restarted its reference there too) can still arrive
        # after the simulator's reset on a loaded machine, with stamps in the same range, but
        # never after the new run's (one writer, in order).
        new = desired[n_desired:]
        start = next((i for i, d in enumerate(new) if t0 <= secs(d.header.stamp) < t0 + 0.01),
                     None)
        return [] if start is None else [d for d in new[start:]
                                         if t0 <= secs(d.header.stamp) < before]

    def rise(t):
        x = (t - t0) / 1.12
        return math.pi / 4 * (1 - (1 + x + x * x / 2) * math.exp(-x))

    peer.spin_until(lambda: any(secs(d.header.stamp) > t0 + 0.4 for d in restarted()), 15.0,
                    "0.4 s of the restarted sim time")
    got = restarted()
    for d in got:
        t = secs(d.header.stamp)
        assert d.position[0] - HOME[0] == pytest.approx(rise(t), abs=1e-9), (t, t0, d.position[0])
    assert rise(max(secs(d.header.stamp) for d in got)) > 1e-3
    assert ctl.running() and sim.running()


# --------------------------------------------------------------------------
# 6. SIGINT


def cpu_latency_target():
    """The kernel's CPU wake-up latency target (µs): the smallest request held; None when
    /dev/cpu_dma_latency cannot be read (not root)."""
    try:
        with open("/dev/cpu_dma_latency", "rb") as f:
            return struct.unpack("i", f.read(4))[0]
    except OSError:
        return None


def holds_latency_request(pid: int) -> bool:
    """Whether process `pid` has /dev/cpu_dma_latency open: a request is in force exactly as long
    as its holder keeps the file open (the kernel's PM QoS interface)."""
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in fd_dir.iterdir():
        try:
            if os.readlink(fd) == "/dev/cpu_dma_latency":
                return True
        except OSError:
            continue
    return False


@pytest.mark.parametrize("exe,node", [(CTL_EXE, CTL), (SIM_EXE, SIM)])
def test_nodes_hold_the_cpu_latency_request_while_running(spawn_rust, peer, exe, node):
    """Each node holds a 0 µs CPU wake-up latency request (cpu_dma_latency_us, default 0) from
    the end of its start-up to its exit, and says so; -1 leaves the system alone. Judged by the
    node's own open file (other processes may hold requests of their own); where the device is
    readable (root, as in CI) the kernel's target is then 0, whatever else is held."""
    p = start_node(spawn_rust, peer, exe, node)
    err = p.stderr()
    if cpu_latency_target() is None:
        assert "parameter 'cpu_dma_latency_us': cannot open /dev/cpu_dma_latency" in err, err
        assert not holds_latency_request(p.pid)
    else:
        assert "holding a CPU wake-up latency request of 0 µs (/dev/cpu_dma_latency)" in err, err
        assert holds_latency_request(p.pid)
        assert cpu_latency_target() == 0
    assert p.stop() == 0

    p = start_node(spawn_rust, peer, exe, node, "--ros-args", "-p", "cpu_dma_latency_us:=-1")
    assert "cpu_dma_latency" not in p.stderr()
    assert not holds_latency_request(p.pid)
    assert p.stop() == 0


def test_sigint_exits_zero_and_leaves_graph(start_nodes, peer, tmp_path):
    stats = tmp_path / "loop_stats.json"
    ctl, sim = start_nodes(sim_args=("--ros-args", "-p", f"stats_file:={stats}"))
    peer.wait_for_messages(Float64MultiArray, "/joint_effort", n=5, qos=BEST_EFFORT)

    for proc, node in ((ctl, CTL), (sim, SIM)):
        t0 = time.monotonic()
        proc.proc.send_signal(signal.SIGINT)
        code = proc.wait_exit(timeout=5.0)
        assert code == 0, (node, code, proc.stderr()[-3000:])
        peer.wait_for_node_gone(node, timeout=5.0)
        assert time.monotonic() - t0 < 6.0
        assert "shutting down" in proc.stderr(), proc.stderr()[-2000:]
    s = json.loads(stats.read_text())
    assert s["mode"] == "realtime" and s["cycles"] > 0 and s["commands"] > 0, s


# --------------------------------------------------------------------------
# params/ros_params.yaml and launch/smcspo.launch.xml


def test_params_file_sets_both_nodes(start_nodes, peer, param_client):
    rel = str(PARAMS_FILE.relative_to(ROOT))  # the nodes run with cwd = package root
    start_nodes(ctl_args=("--ros-args", "--params-file", rel),
                sim_args=("--ros-args", "--params-file", rel))
    for node, expected_values in package_params().items():
        assert_params(param_client(f"/{node}"), expected_values, node)


CHANGED = {  # a valid value different from the file's for every key (arms: the only valid one)
    "scenario": "II", "arms": ["left:left_ee", "right:right_ee"],
    "decoupling": "paper", "estimator": "momentum", "lambda_d": 150.0, "eps0": 0.02,
    "eps": 2.0, "state_timeout": 0.1, "safe_command": "zero",
    "mode": "lockstep", "rate_hz": 500.0, "command_timeout": 0.2, "noise": False,
    "cpu_dma_latency_us": -1, "loop_period": 100.0, "lockstep_subscribers": 0,
    "apply_wrench_ramp": 0.2,
    "qos_reliability": "best_effort", "qos_durability": "transient_local", "qos_depth": 20,
}


def test_params_file_sections_address_each_node(start_nodes, peer, param_client, tmp_path):
    """A copy of the file with every value changed: both sections and the wildcard apply."""
    doc = yaml.safe_load(PARAMS_FILE.read_text())
    for section in doc.values():
        p = section["ros__parameters"]
        assert set(p) <= set(CHANGED), set(p) - set(CHANGED)
        for k in p:
            p[k] = CHANGED[k]
    f = tmp_path / "changed.yaml"
    f.write_text(yaml.safe_dump(doc))
    ctl, sim = start_nodes(ctl_args=("--ros-args", "--params-file", str(f)),
                           sim_args=("--ros-args", "--params-file", str(f)))
    for node in (CTL, SIM):
        expected = {**doc["/**"]["ros__parameters"], **doc[node]["ros__parameters"]}
        assert_params(param_client(f"/{node}"), expected, node)
    assert "scenario II, model decoupling, spo estimator" in ctl.stderr(), ctl.stderr()
    assert "scenario II, lockstep" in sim.stderr(), sim.stderr()


def launch_command_lines() -> dict[str, list[str]]:
    """The --ros-args that `ros2 launch smcspo smcspo.launch.xml` gives each node.

    No launch_ros on PyPI, so this follows launch_ros (Jazzy) by hand: `ros_args`, then
    `--ros-args -r __node:=NAME`, then each <param> in order: `from=` as --params-file,
    name/value as `-p name:=<yaml.dump(value)>`; $(find-pkg-share smcspo) is the package
    root, $(var X) the argument's default.
    """
    root = ET.parse(LAUNCH_FILE).getroot()
    assert root.tag == "launch"
    defaults = {}

    def subst(s: str) -> str:
        s = s.replace("$(find-pkg-share smcspo)", str(ROOT))
        for k, v in defaults.items():
            s = s.replace(f"$(var {k})", v)
        assert "$(" not in s, s
        return s

    for a in root.findall("arg"):
        defaults[a.get("name")] = subst(a.get("default"))
    out = {}
    for n in root.findall("node"):
        assert n.get("pkg") == "smcspo"
        if n.get("if") is not None:
            assert subst(n.get("if")) == "true"
        cmd = [n.get("exec")]
        if n.get("args"):
            cmd += subst(n.get("args")).split()
        if n.get("ros_args"):
            cmd += ["--ros-args", *subst(n.get("ros_args")).split()]
        cmd += ["--ros-args", "-r", f"__node:={n.get('name')}"]
        for p in n.findall("param"):
            if p.get("from") is not None:
                path = subst(p.get("from"))
                assert Path(path).is_file(), path
                cmd += ["--params-file", path]
            else:
                cmd += ["-p", f"{p.get('name')}:={yaml.dump(subst(p.get('value')))}"]
        out[n.get("name")] = cmd
    return out


def test_launch_file_command_lines_start_both_nodes(spawn_rust, peer, param_client):
    cmds = launch_command_lines()
    assert set(cmds) == {CTL, SIM}, cmds
    assert cmds[CTL][0] == CTL_EXE and cmds[SIM][0] == SIM_EXE
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, *cmds[CTL][1:])
    peer.spin_for(0.5)
    sim = start_node(spawn_rust, peer, SIM_EXE, SIM, *cmds[SIM][1:])
    expected = package_params()
    # robot_description_file empty: the preset's robot (case IV's: urdf/dual_arm.urdf).
    expected[CTL].update(robot_description_file="",
                         control_params_file=str(ROOT / "params" / "control.yaml"))
    expected[SIM].update(robot_description_file="",
                         sim_params_file=str(ROOT / "params" / "sim.yaml"))
    for node, values in expected.items():
        assert_params(param_client(f"/{node}"), values, node)
    # And they run the loop together.
    efforts = peer.wait_for_messages(Float64MultiArray, "/joint_effort", n=3, qos=BEST_EFFORT)
    assert all(len(m.data) == 6 and all_finite(m.data) for m in efforts)
    assert ctl.running() and sim.running()
