"""Interop of the smcspo::ros layer (examples/ros_probe.rs) with rclpy / Fast DDS.

Written against a generic "Rust node under test" so the same checks can be
pointed at the controller and simulator nodes later.
"""

import os
import signal
import socket
import time

from pathlib import Path

import pytest
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Log, ParameterType
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger


PROBE = "ros_probe"
BEST_EFFORT = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)

EXPECTED_TOPICS = {
    "/wrench": "geometry_msgs/msg/WrenchStamped",
    "/effort": "std_msgs/msg/Float64MultiArray",
    "/joint_states_out": "sensor_msgs/msg/JointState",
    "/echo": "sensor_msgs/msg/JointState",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/clock": "rosgraph_msgs/msg/Clock",
}


@pytest.fixture
def probe(spawn_rust, peer):
    p = spawn_rust(PROBE, example=True)
    peer.wait_for_node(PROBE)
    return p


def test_node_appears_in_graph(probe, peer):
    assert peer.has_node(PROBE, "/")
    assert probe.running()


def test_topics_have_ros_types(probe, peer):
    for topic, type_name in EXPECTED_TOPICS.items():
        peer.wait_for_topic(topic, type_name)
    pubs = dict(peer.node.get_publisher_names_and_types_by_node(PROBE, "/"))
    for topic in ("/wrench", "/effort", "/joint_states_out", "/echo", "/clock"):
        assert EXPECTED_TOPICS[topic] in pubs.get(topic, []), (topic, pubs)
    subs = dict(peer.node.get_subscriber_names_and_types_by_node(PROBE, "/"))
    assert "sensor_msgs/msg/JointState" in subs.get("/joint_states", []), subs


def test_messages_decode(probe, peer):
    (w,) = peer.wait_for_messages(WrenchStamped, "/wrench")[:1]
    assert w.header.frame_id == "probe_frame"
    assert (w.wrench.force.x, w.wrench.force.y, w.wrench.force.z) == (1.0, 2.0, 3.0)
    assert (w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z) == (-1.0, 0.0, 1.0)
    assert abs(w.header.stamp.sec - time.time()) < 60

    (e,) = peer.wait_for_messages(Float64MultiArray, "/effort")[:1]
    assert list(e.data) == [0.5, -1.5, 2.5]
    assert list(e.layout.dim) == [] and e.layout.data_offset == 0

    # A best-effort subscriber (sensor-data style) also matches.
    (js,) = peer.wait_for_messages(JointState, "/joint_states_out", qos=BEST_EFFORT)[:1]
    assert list(js.name) == ["j1", "j2", "j3"]
    assert list(js.position) == [0.0, 1.0, 2.0]
    assert list(js.velocity) == [] and list(js.effort) == []

    clocks = peer.wait_for_messages(Clock, "/clock", n=3)
    t = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clocks]
    assert all(b > a for a, b in zip(t, t[1:])), t


def test_probe_receives_and_echoes(probe, peer):
    pub = peer.node.create_publisher(JointState, "/joint_states", 10)
    echoes = peer.collect(JointState, "/echo")
    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 42, 123
    msg.header.frame_id = "world"
    msg.name = ["a", "b"]
    msg.position = [1.5, -2.0]
    msg.velocity = [0.1, 0.2]

    def sent_and_echoed():
        if pub.get_subscription_count() > 0:
            pub.publish(msg)
        return [m for m in echoes if m.header.stamp.sec == 42]

    (echo,) = peer.spin_until(sent_and_echoed, 15.0, "echo of a published JointState")[:1]
    assert echo.header.stamp.nanosec == 123 and echo.header.frame_id == "world"
    assert list(echo.name) == ["a", "b"]
    assert list(echo.position) == [1.5, -2.0]
    assert list(echo.velocity) == pytest.approx([0.1, 0.2])
    assert list(echo.effort) == [1.5, -2.0]  # position * gain(1.0)


def test_parameters_list_get_set(probe, peer, param_client):
    params = param_client(f"/{PROBE}")
    names = params.list()
    for n in ("rate_hz", "gain", "frame_id", "joints", "label", "use_sim_time"):
        assert n in names, names
    assert params.get("gain", "frame_id", "joints", "use_sim_time") == [
        1.0, "probe_frame", ["j1", "j2", "j3"], False]
    assert params.get_types("gain", "joints", "nope") == [
        ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING_ARRAY,
        ParameterType.PARAMETER_NOT_SET]

    r = params.set("gain", 2.0)
    assert r.successful, r.reason
    assert params.get("gain") == [2.0]
    # The node acts on the live change.
    peer.wait_for_messages(WrenchStamped, "/wrench", pred=lambda w: w.wrench.force.x == 2.0)

    refused = {
        "label": "x",          # read-only
        "frame_id": "other",   # startup-only
        "rate_hz": 5000.0,     # out of range
        "nope": 1,             # undeclared
    }
    for name, value in refused.items():
        r = params.set(name, value)
        assert not r.successful and r.reason, (name, r)
        assert name in r.reason, r.reason
    r = params.set("gain", "fast")  # wrong type
    assert not r.successful and "type" in r.reason.lower(), r.reason
    assert params.get("gain", "label") == [2.0, "probe"]


def test_startup_args_params_file_and_remaps(spawn_rust, peer, param_client, tmp_path):
    f = tmp_path / "probe.yaml"
    f.write_text(
        "/**:\n  ros__parameters:\n    use_sim_time: false\n    sim_only: 1\n"
        "/t/probe2:\n  ros__parameters:\n    frame_id: from_file\n    gain: 5.0\n"
    )
    spawn_rust(PROBE, "--ros-args", "-r", "__node:=probe2", "-r", "__ns:=/t",
               "--params-file", str(f), "-p", "gain:=3", "-r", "wrench:=/remapped/w",
               "--log-level", "debug", example=True)
    peer.wait_for_node("probe2", "/t")
    peer.wait_for_topic("/remapped/w", "geometry_msgs/msg/WrenchStamped")
    peer.wait_for_topic("/t/effort", "std_msgs/msg/Float64MultiArray")
    params = param_client("/t/probe2")
    assert params.get("gain", "frame_id") == [3.0, "from_file"]  # -p beats the file
    (w,) = peer.wait_for_messages(WrenchStamped, "/remapped/w")[:1]
    assert w.header.frame_id == "from_file" and w.wrench.force.x == 3.0


@pytest.mark.parametrize("args,needle", [
    (["--ros-args", "-p", "gian:=1.0"], "gian"),
    (["--ros-args", "-p", "rate_hz:=fast"], "rate_hz"),
    (["--ros-args", "--bogus"], "--bogus"),
    (["--ros-args", "--params-file", "/nonexistent.yaml"], "/nonexistent.yaml"),
])
def test_bad_arguments_exit_with_named_error(spawn_rust, args, needle):
    p = spawn_rust(PROBE, *args, example=True)
    code = p.wait_exit(timeout=20)
    assert code == 2, (code, p.stderr())
    assert needle in p.stderr(), p.stderr()


def test_bad_domain_id_is_a_clear_error(spawn_rust, ros_env):
    env = dict(ros_env, ROS_DOMAIN_ID="banana")
    p = spawn_rust(PROBE, example=True, env=env)
    assert p.wait_exit(timeout=20) == 2
    assert "ROS_DOMAIN_ID='banana'" in p.stderr(), p.stderr()


def test_trigger_service(probe, peer):
    r = peer.call(Trigger, f"/{PROBE}/trigger", Trigger.Request())
    assert r.success and r.message.startswith("ticks="), r


def test_rosout(probe, peer, param_client):
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    logs = peer.collect(Log, "/rosout", qos)
    peer.spin_for(1.0)
    assert param_client(f"/{PROBE}").set("gain", 1.5).successful
    peer.spin_until(lambda: [m for m in logs if m.name == PROBE and "gain=1.5" in m.msg],
                    10.0, "rosout record of the parameter change")


def test_clean_shutdown_leaves_graph(probe, peer):
    t0 = time.monotonic()
    probe.proc.send_signal(signal.SIGINT)
    assert probe.wait_exit(timeout=10) == 0, probe.stderr()
    peer.wait_for_node_gone(PROBE, "/", timeout=10)
    assert time.monotonic() - t0 < 10


def test_sigterm_also_exits_zero(probe):
    probe.proc.send_signal(signal.SIGTERM)
    assert probe.wait_exit(timeout=10) == 0, probe.stderr()


def rtps_multicast_devices() -> set[str]:
    """Devices on which some socket of this host has joined RTPS's discovery multicast group
    239.255.0.1 (/proc/net/igmp: groups in hex, in the host's byte order)."""
    group = socket.inet_aton("239.255.0.1")[::-1].hex().upper()
    devices, device = set(), None
    for line in Path("/proc/net/igmp").read_text().splitlines()[1:]:
        if not line.startswith("\t"):
            device = line.split()[1]
        elif line.split()[0] == group:
            devices.add(device)
    return devices


def udp_bindings(pid: int) -> set[str]:
    """The local IPv4 addresses the UDP sockets of process `pid` are bound to."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            link = os.readlink(fd)
        except OSError:
            continue
        if link.startswith("socket:["):
            inodes.add(link[8:-1])
    out = set()
    for line in Path("/proc/net/udp").read_text().splitlines()[1:]:
        c = line.split()
        if c[9] in inodes:
            out.add(socket.inet_ntoa(bytes.fromhex(c[1].split(":")[0])[::-1]))
    return out


def test_traffic_stays_on_loopback(probe, peer):
    """With the discovery range LOCALHOST our participant stays off the other NICs: while both
    stacks exchange data it has joined the RTPS discovery group on no device but loopback
    (`lo` has no multicast: on none at all), and none of its sockets is bound to a non-loopback
    address; the locators it announces are then the loopback ones only. (Judged on this host's
    own tables, not by counting packets on the NICs, which other processes send too.)"""
    got = peer.wait_for_messages(WrenchStamped, "/wrench", n=20, timeout=15)
    assert len(got) >= 20
    assert rtps_multicast_devices() <= {"lo"}, rtps_multicast_devices()
    bound = udp_bindings(probe.pid)
    assert bound and bound <= {"0.0.0.0", "127.0.0.1"}, bound


def test_two_probes_on_one_domain_see_each_other(spawn_rust, peer):
    """Two RustDDS nodes plus rclpy on one domain, all on loopback.

    Started one after the other: with both RustDDS participants starting in
    the same instant, Fast DDS intermittently (~2 runs in 10) never lists them
    (see the report / open issue); staggered starts were 12/12 reliable.
    """
    spawn_rust(PROBE, "--ros-args", "-r", "__node:=a", "-r", "joint_states:=/x", example=True)
    peer.wait_for_node("a")
    spawn_rust(PROBE, "--ros-args", "-r", "__node:=b", "-r", "echo:=/unused",
               "-r", "joint_states_out:=/x", example=True)
    peer.wait_for_node("b")
    # a subscribes /x, which b publishes; a echoes on /echo.
    echoes = peer.wait_for_messages(JointState, "/echo", timeout=20)
    assert list(echoes[0].name) == ["j1", "j2", "j3"]
    assert list(echoes[0].effort) == list(echoes[0].position)
