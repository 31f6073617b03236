"""`smcspo identify --bag`: friction and payload fitted from a robot's `joint_states` recorded in
a rosbag2 MCAP bag, the bag written by independent writers (`rosbags`; foxglove's `mcap_ros2`
in zstd and lz4 chunks, as `ros2 bag record -s mcap` compresses) as a robot driver's recording
would look: epoch stamps with jitter, the joints in the driver's order among others (a
gripper), the effort that acted up to each stamp, another topic beside it.

The data are the simulator's: `smcspo identify --write-csv` saves the excitation it fits
(params/plants/plant_error.yaml: known friction and payload), and the fit from the bag must
agree with the fit from the simulator's own recording.

Build first: cargo build --release --bin smcspo.
"""

from __future__ import annotations

import csv
import random
import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.writer import CompressionType
from mcap_ros2.writer import Writer as McapRos2Writer
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from test_mcap_offline import rosbag2_definition

ROOT = Path(__file__).resolve().parents[2]
EPOCH_S = 1_765_000_000.0
TYPES = get_typestore(Stores.ROS2_JAZZY)
JointState = TYPES.types["sensor_msgs/msg/JointState"]
Header = TYPES.types["std_msgs/msg/Header"]
Time = TYPES.types["builtin_interfaces/msg/Time"]
String = TYPES.types["std_msgs/msg/String"]


def identify(binary: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run([str(binary), "identify", "--scenario", "I", *args],
                          capture_output=True, text=True, timeout=300, check=check)


@pytest.fixture(scope="module")
def excitation(binary, tmp_path_factory):
    """The simulator's excitation of plant_error and the fit from it."""
    d = tmp_path_factory.mktemp("ident")
    identify(binary, "--params", str(ROOT / "params/plants/plant_error.yaml"), "--noise", "off",
             "--out", str(d / "ref.yaml"), "--write-csv", str(d / "rec.csv"))
    with open(d / "rec.csv") as f:
        rows = list(csv.DictReader(f))
    return rows, yaml.safe_load((d / "ref.yaml").read_text())["control"]


def joints_of(rows) -> list[str]:
    return [c[: -len("_meas_rad")] for c in rows[0] if c.endswith("_meas_rad")]


def driver_reports(rows, *, drop: str | None = None, jitter_s: float = 1e-4):
    """A driver's recording of the run in `rows` (1 kHz): a state read every 1 ms ± `jitter_s`,
    stamped then (ns since the epoch), the joints in the driver's order and a gripper's, the
    positions then (interpolated between the rows), the effort that acted up to it (the
    command of the row before)."""
    rng = random.Random(7)
    order = [j for j in joints_of(rows) if j != drop]
    rng.shuffle(order)
    names = order + ["gripper_finger_joint"]
    ts = [float(r["t_s"]) for r in rows]
    for k in range(1, len(rows) - 1):
        s = ts[k] + rng.uniform(-jitter_s, jitter_s)
        i = k if s > ts[k] else k - 1  # ts[i] < s <= ts[i + 1]
        a = (s - ts[i]) / (ts[i + 1] - ts[i])
        pos = [(1 - a) * float(rows[i][f"{j}_meas_rad"]) + a * float(rows[i + 1][f"{j}_meas_rad"])
               for j in order] + [0.01]
        eff = [float(rows[i][f"{j}_effort_nm"]) for j in order] + [0.0]
        t = EPOCH_S + s
        sec = int(t)
        yield k, sec, int(round((t - sec) * 1e9)), names, pos, eff


def write_bag(path: Path, rows, *, effort: bool = True, drop: str | None = None,
              topic: str = "/joint_states"):
    """The driver's recording as a rosbag2 bag directory, written by `rosbags` (uncompressed
    MCAP), with another topic beside it."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        js = w.add_connection(topic, JointState.__msgtype__, typestore=TYPES)
        other = w.add_connection("/chatter", String.__msgtype__, typestore=TYPES)
        for k, sec, nsec, names, pos, eff in driver_reports(rows, drop=drop):
            msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=""),
                             name=names, position=np.array(pos),
                             velocity=np.array([], dtype=np.float64),
                             effort=np.array(eff if effort else [], dtype=np.float64))
            ns = sec * 10**9 + nsec
            w.write(js, ns, TYPES.serialize_cdr(msg, JointState.__msgtype__))
            if k % 100 == 0:
                w.write(other, ns, TYPES.serialize_cdr(String(data="hello"),
                                                       String.__msgtype__))


def write_compressed_mcap(path: Path, rows, compression: CompressionType):
    """The same recording as one .mcap file in compressed chunks, written by foxglove's
    `mcap_ros2` (as libmcap, which `ros2 bag record -s mcap` uses, compresses by default)."""
    with open(path, "wb") as f:
        w = McapRos2Writer(f, compression=compression)
        schema = w.register_msgdef("sensor_msgs/msg/JointState",
                                   rosbag2_definition("sensor_msgs/msg/JointState"))
        for _, sec, nsec, names, pos, eff in driver_reports(rows):
            msg = {"header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": ""},
                   "name": names, "position": pos, "velocity": [], "effort": eff}
            w.write_message("/joint_states", schema, msg, log_time=sec * 10**9 + nsec)
        w.finish()


def test_a_drivers_bag_gives_the_simulators_fit(binary, excitation, tmp_path):
    rows, ref = excitation
    bag = tmp_path / "bag"
    write_bag(bag, rows)
    out = tmp_path / "fit.yaml"
    r = identify(binary, "--bag", str(bag), "--out", str(out))
    assert "messages on '/joint_states' from 1 file(s)" in r.stderr, r.stderr
    fit = yaml.safe_load(out.read_text())["control"]
    for key in ("viscous", "coulomb"):
        for a, b in zip(fit["friction"][key], ref["friction"][key]):
            assert abs(a - b) <= 0.02 * abs(b), (key, fit["friction"][key], ref["friction"][key])
    for a, b in zip(fit["payload"], ref["payload"]):
        assert a["link"] == b["link"]
        assert abs(a["mass"] - b["mass"]) <= 0.02 * b["mass"], (a, b)
    # The plant's own values (docs/compensation.md: 0.05, 0.1, 0.1 kg plus link 3's error).
    assert all(abs(x - 0.05) < 0.002 for x in fit["friction"]["viscous"]), fit["friction"]
    assert all(abs(x - 0.1) < 0.003 for x in fit["friction"]["coulomb"]), fit["friction"]
    print("bag fit:", fit["friction"]["viscous"], fit["friction"]["coulomb"],
          [p["mass"] for p in fit["payload"]])


@pytest.mark.parametrize("compression", [CompressionType.ZSTD, CompressionType.LZ4])
def test_compressed_chunks_as_ros2_bag_record_writes_them(binary, excitation, tmp_path,
                                                          compression):
    rows, ref = excitation
    path = tmp_path / "excite_0.mcap"
    write_compressed_mcap(path, rows, compression)
    out = tmp_path / "fit.yaml"
    identify(binary, "--bag", str(path), "--out", str(out))
    fit = yaml.safe_load(out.read_text())["control"]
    for a, b in zip(fit["payload"], ref["payload"]):
        assert abs(a["mass"] - b["mass"]) <= 0.02 * b["mass"], (a, b)
    assert all(abs(x - 0.05) < 0.002 for x in fit["friction"]["viscous"]), fit["friction"]


def test_bags_that_cannot_be_fitted_are_refused_naming_why(binary, excitation, tmp_path):
    rows, _ = excitation
    rows = rows[:3000]
    cases = [
        ("topic", dict(topic="/robot/joint_states"),
         "no message on '/joint_states' (topics: /chatter, /robot/joint_states)"),
        ("effort", dict(effort=False), "needs the torque applied"),
        ("joint", dict(drop="right_joint_2"), "'right_joint_2' is missing"),
    ]
    for name, kw, want in cases:
        bag = tmp_path / name
        write_bag(bag, rows, **kw)
        r = identify(binary, "--bag", str(bag), check=False)
        assert r.returncode != 0 and want in r.stderr, (name, r.stderr)
    r = identify(binary, "--bag", str(tmp_path / "missing"), check=False)
    assert r.returncode != 0 and "missing" in r.stderr, r.stderr
