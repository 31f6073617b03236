"""`smcspo_monitor --record FILE.mcap` beside both nodes, the file read by two independent
readers from PyPI (`mcap` + `mcap-ros2-support`, `rosbags`): every message decodes, and nothing
is lost.

How "nothing lost" is judged: an rclpy subscriber (reliable, keep-last 5000, raw bytes) on the
same topics is the reference. Over the span the recording covers on a topic (its first to last
stamp; for `/joint_effort`, which has no stamp, its first to last message), the recording holds
exactly the messages rclpy received, in the same order, and each payload is the bytes rclpy
got off the wire (up to the RTPS padding after the CDR body). rclpy's own stamps are checked
gap-free on the simulator's period first, so that a loss on rclpy's side cannot hide one on the
monitor's.

Build first: cargo build --release --bins.
"""

from __future__ import annotations

import json
import time
from collections import defaultdict

from geometry_msgs.msg import WrenchStamped
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from test_nodes_interop import start_nodes, wait_for_log  # noqa: F401 (fixture)

ARMS = ("left", "right")
TOPICS = {
    "/joint_states": JointState,
    "/joint_effort": Float64MultiArray,
    "/desired_joint_states": JointState,
    "/smcspo_controller/estimated_joint_states": JointState,
    "/external_torque": JointState,
    "/clock": Clock,
    "/sim/true_joint_states": JointState,
    "/sim/external_torque": JointState,
    **{f"/{a}_arm/reaction_wrench": WrenchStamped for a in ARMS},
    **{f"/sim/{a}_arm/contact_wrench": WrenchStamped for a in ARMS},
}
RATE_HZ = 500.0
PERIOD_NS = round(1e9 / RATE_HZ)


def stamp_of(topic: str, msg) -> int | None:
    if topic == "/clock":
        return msg.clock.sec * 10**9 + msg.clock.nanosec
    if hasattr(msg, "header"):
        return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    return None


def same_payload(ours: bytes, wire: bytes) -> bool:
    """Our payload is the wire's, up to zero padding after the CDR body."""
    return wire[:len(ours)] == ours and set(wire[len(ours):]) <= {0} and len(wire) - len(ours) < 4


def test_the_monitors_recording_decodes_and_loses_nothing(start_nodes, spawn_rust, peer,
                                                          tmp_path):
    qos = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
    wire: dict[str, list[bytes]] = {t: [] for t in TOPICS}
    for topic, ty in TOPICS.items():
        peer.node.create_subscription(ty, topic, wire[topic].append, qos, raw=True)
    path = tmp_path / "pair.mcap"
    # 5 s of sim time: rclpy may match the nodes over a second late on a loaded machine (CI:
    # its first joint_states at 1.08 s), and the span both saw must still exceed 2 s.
    mon = spawn_rust("smcspo_monitor", "--duration", "5.0", "--runs", "1", "--noise", "off",
                     "--quiet", "--record", str(path))
    peer.spin_for(0.5)
    start_nodes(sim_args=("--ros-args", "-p", "noise:=false", "-p", f"rate_hz:={RATE_HZ}"))
    peer.spin_until(lambda: not mon.running(), 90.0, "the monitor to finish its run")
    assert mon.returncode is None or mon.wait_exit(5.0) == 0, mon.stderr()
    peer.spin_for(0.5)
    metrics = [json.loads(ln) for ln in mon.stdout().splitlines() if ln.startswith("{")]
    assert len(metrics) == 1 and "error" not in metrics[0], mon.stdout()
    line = [ln for ln in mon.stderr().splitlines() if "recorded" in ln]
    assert line and str(path) in line[-1], mon.stderr()[-2000:]
    said = json.loads(line[-1].split(": ", 2)[2])

    # mcap + mcap-ros2-support: every message decodes with the file's own definitions.
    rec: dict[str, list] = defaultdict(list)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, m in reader.iter_decoded_messages(log_time_order=False):
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            s = stamp_of(channel.topic, m)
            if s is not None and channel.topic != "/clock":
                assert message.publish_time == s, channel.topic
            rec[channel.topic].append((message.log_time, s, bytes(message.data)))
    assert set(rec) == set(TOPICS), sorted(rec)
    assert {t: len(v) for t, v in rec.items()} == said

    # rosbags, the Jazzy types: every message decodes, the same counts.
    store = get_typestore(Stores.ROS2_JAZZY)
    n = defaultdict(int)
    with Reader(path) as r:
        for c, log, raw in r.messages():
            store.deserialize_cdr(raw, c.msgtype)
            n[c.topic] += 1
    assert dict(n) == said

    report = {}
    for topic, ty in TOPICS.items():
        ours = rec[topic]
        theirs = [(stamp_of(topic, deserialize_message(b, ty)), b) for b in wire[topic]]
        assert len(ours) > 100 and theirs, (topic, len(ours), len(theirs))
        # Receive times are wall clock, increasing within a topic.
        logs = [x[0] for x in ours]
        assert logs == sorted(logs) and logs[0] > 1.6e18, topic
        if topic == "/joint_effort":
            # No stamp: the recorded sequence is a contiguous run of what rclpy received.
            first = next(i for i, (_, b) in enumerate(theirs) if same_payload(ours[0][2], b))
            window = theirs[first:first + len(ours)]
            assert len(window) == len(ours), topic
            bad = [i for i, ((_, _, a), (_, b)) in enumerate(zip(ours, window))
                   if not same_payload(a, b)]
            assert not bad, (topic, bad[:5])
            report[topic] = dict(recorded=len(ours), rclpy_same_run=len(window), lost=0)
            continue
        stamps = [s for s, _ in theirs]
        # The span both saw (rclpy may match the nodes later than the monitor, and goes on
        # after it).
        lo, hi = max(ours[0][1], stamps[0]), min(ours[-1][1], stamps[-1])
        assert hi - lo > 2e9, (topic, lo, hi)
        ref = [(s, b) for s, b in theirs if lo <= s <= hi]
        mine = [(s, b) for _, s, b in ours if lo <= s <= hi]
        # The reference itself is whole: one message per simulator period.
        gaps = [(a, b) for a, b in zip(stamps, stamps[1:]) if lo <= a < hi and b - a != PERIOD_NS]
        assert not gaps, (topic, gaps[:5])
        assert [s for s, _ in mine] == [s for s, _ in ref], (topic, len(mine), len(ref))
        bad = [i for i, ((_, a), (_, b)) in enumerate(zip(mine, ref)) if not same_payload(a, b)]
        assert not bad, (topic, bad[:5])
        report[topic] = dict(recorded=len(ours), span_s=(hi - lo) / 1e9, in_span=len(mine),
                             rclpy_in_span=len(ref), lost=len(ref) - len(mine))
    print("per topic:", json.dumps(report, indent=1))
