"""The offline tool's run.mcap read by two independent readers from PyPI: `mcap` with
`mcap-ros2-support` (decodes with the schema's own definition text) and `rosbags` (decodes with
its built-in ROS 2 Jazzy types, and again with types parsed from the file's definitions).

Every message decodes; each topic has one message per CSV row, the estimates one per row after
the controller's warm-up (the node withholds them until its estimate is valid: `warmup_s`,
0.1 s); stamps, log and publish times are the row's t; the fields are the CSV's columns; the
schemas are rosbag2's (the installed Jazzy .msg files, nested types after the separator).

Build first: cargo build --release --bin smcspo.
"""

from __future__ import annotations

import csv
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

SEP = "=" * 80
ARMS = {"left": "left_ee", "right": "right_ee"}
TOPICS = {
    "/joint_states": "sensor_msgs/msg/JointState",
    "/joint_effort": "std_msgs/msg/Float64MultiArray",
    "/desired_joint_states": "sensor_msgs/msg/JointState",
    "/smcspo_controller/estimated_joint_states": "sensor_msgs/msg/JointState",
    "/external_torque": "sensor_msgs/msg/JointState",
    "/clock": "rosgraph_msgs/msg/Clock",
    "/sim/true_joint_states": "sensor_msgs/msg/JointState",
    "/sim/external_torque": "sensor_msgs/msg/JointState",
    **{f"/{a}_arm/reaction_wrench": "geometry_msgs/msg/WrenchStamped" for a in ARMS},
    **{f"/sim/{a}_arm/contact_wrench": "geometry_msgs/msg/WrenchStamped" for a in ARMS},
}

# Withheld by the controller node while its estimate is not valid.
ESTIMATES = {"/external_torque", *(f"/{a}_arm/reaction_wrench" for a in ARMS)}
WARMUP_S = 0.1


def first_row(topic: str, ts: list[float]) -> int:
    """The row of a topic's first message."""
    if topic not in ESTIMATES:
        return 0
    return next(i for i, t in enumerate(ts) if t >= WARMUP_S - 1e-9)


def venv_share() -> Path:
    """The installed ROS 2 Jazzy packages' share directory (the test venv's)."""
    return Path(sys.prefix) / "share"


def rosbag2_definition(ros_type: str) -> str:
    """The full text rosbag2 writes for a type, rebuilt from the installed .msg files."""
    primitives = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
                  "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"}
    seen: set[str] = set()

    def text(ty: str) -> str:
        pkg, name = ty.split("/")
        return (venv_share() / pkg / "msg" / f"{name}.msg").read_text()

    def deps(t: str, pkg: str) -> list[str]:
        out = set()
        for line in t.splitlines():
            line = line.split("#")[0].strip()
            if not line:
                continue
            word = line.split()[0].split("[")[0].split("<")[0]
            if word not in primitives:
                out.add(word if "/" in word else f"{pkg}/{word}")
        return sorted(out)

    def full(ty: str) -> str:
        t = text(ty)
        res = t
        for d in deps(t, ty.split("/")[0]):
            if d not in seen:
                seen.add(d)
                res += f"\n{SEP}\nMSG: {d}\n" + full(d)
        return res

    pkg, _, name = ros_type.split("/")
    return full(f"{pkg}/{name}")


@pytest.fixture(scope="module")
def offline_run(binary, tmp_path_factory):
    out = tmp_path_factory.mktemp("iv")
    subprocess.run([str(binary), "scenario", "IV", "--noise", "off", "--out", str(out), "--json"],
                   check=True, capture_output=True, timeout=300)
    with open(out / "run.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) > 1000
    return out / "run.mcap", rows


def stamp_ns(t: float) -> int:
    return round(t * 1e9)


def test_schemas_and_channels_are_rosbag2s(offline_run):
    path, _ = offline_run
    with open(path, "rb") as f:
        r = make_reader(f)
        assert r.get_header().profile == "ros2"
        summary = r.get_summary()
    channels = {c.topic: c for c in summary.channels.values()}
    assert set(channels) == set(TOPICS), sorted(channels)
    names = sorted(s.name for s in summary.schemas.values())
    assert names == sorted(set(TOPICS.values())), "one schema per type"
    for topic, ch in channels.items():
        schema = summary.schemas[ch.schema_id]
        assert schema.name == TOPICS[topic]
        assert schema.encoding == "ros2msg" and ch.message_encoding == "cdr"
        assert schema.data.decode() == rosbag2_definition(schema.name), schema.name
        assert "reliability: reliable" in ch.metadata["offered_qos_profiles"]


def test_both_readers_decode_every_message_one_per_row_with_the_rows_stamps(offline_run):
    path, rows = offline_run
    n = len(rows)
    ts = [float(r["t_s"]) for r in rows]
    # mcap + mcap-ros2-support: decoded with the file's own definitions.
    got: dict[str, list] = defaultdict(list)
    with open(path, "rb") as f:
        for schema, channel, message, ros_msg in make_reader(
                f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=False):
            got[channel.topic].append((message.log_time, message.publish_time, ros_msg))
    want_counts = {t: n - first_row(t, ts) for t in TOPICS}
    assert want_counts["/external_torque"] == n - 100, "case IV's first 0.1 s at 1 kHz"
    assert {t: len(v) for t, v in got.items()} == want_counts
    for topic, msgs in got.items():
        i0 = first_row(topic, ts)
        for k, (log, pub, m) in enumerate(msgs):
            i = i0 + k
            want = stamp_ns(ts[i])
            assert log == want, (topic, i)
            if hasattr(m, "header"):
                s = m.header.stamp
                assert s.sec * 10**9 + s.nanosec == want == pub, (topic, i)
            elif topic == "/clock":
                assert m.clock.sec * 10**9 + m.clock.nanosec == want
    # Fields against the CSV's columns (a few rows across the run).
    joints = [f"{a}_joint_{i}" for a in ARMS for i in (1, 2, 3)]
    i0 = first_row("/external_torque", ts)
    for i in (0, 1, i0, n // 2, n - 1):
        row = rows[i]
        col = lambda suffix: [float(row[f"{j}_{suffix}"]) for j in joints]  # noqa: E731
        js = got["/joint_states"][i][2]
        assert list(js.name)[:6] == joints
        assert list(js.position)[:6] == col("meas_rad")
        assert list(js.velocity)[:6] == col("true_vel_rad_s")
        # The effort applied over the step that ended at t: the previous row's command.
        prev = [0.0] * 6 if i == 0 else [float(rows[i - 1][f"{j}_effort_nm"]) for j in joints]
        assert list(js.effort)[:6] == prev
        assert list(got["/sim/true_joint_states"][i][2].effort) == prev
        assert list(got["/joint_effort"][i][2].data) == col("effort_nm")
        assert list(got["/desired_joint_states"][i][2].position) == col("ref_rad")
        assert list(got["/smcspo_controller/estimated_joint_states"][i][2].velocity) == \
            col("est_vel_rad_s")
        if i >= i0:
            assert list(got["/external_torque"][i - i0][2].effort) == col("tau_ext_est_nm")
        assert list(got["/sim/true_joint_states"][i][2].position) == col("true_rad")
        assert list(got["/sim/external_torque"][i][2].effort) == col("tau_ext_true_nm")
        for a, tip in ARMS.items():
            for topic, kind in ((f"/{a}_arm/reaction_wrench", "est"),
                                (f"/sim/{a}_arm/contact_wrench", "true")):
                if topic in ESTIMATES and i < i0:
                    continue
                w = got[topic][i - first_row(topic, ts)][2]
                assert w.header.frame_id == tip, topic
                assert [w.wrench.force.x, w.wrench.force.y, w.wrench.force.z] == \
                    [float(row[f"{a}_force_{x}_{kind}_n"]) for x in "xyz"]
                assert [w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z] == \
                    [float(row[f"{a}_torque_{x}_{kind}_nm"]) for x in "xyz"]

    # rosbags: the bare .mcap, decoded with its Jazzy types and with the file's definitions.
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    own = get_typestore(Stores.EMPTY)
    counts: dict[str, int] = defaultdict(int)
    with Reader(path) as reader:
        for c in reader.connections:
            assert c.msgdef.data == rosbag2_definition(c.msgtype)
            own.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        assert {c.topic: c.msgcount for c in reader.connections} == want_counts
        for c, log, raw in reader.messages():
            a = jazzy.deserialize_cdr(raw, c.msgtype)
            b = own.deserialize_cdr(raw, c.msgtype)
            k = counts[c.topic]
            assert log == stamp_ns(ts[first_row(c.topic, ts) + k]), (c.topic, k)
            if hasattr(a, "header"):
                assert a.header.stamp.sec * 10**9 + a.header.stamp.nanosec == log
                assert b.header.frame_id == a.header.frame_id
            counts[c.topic] += 1
    assert dict(counts) == want_counts
