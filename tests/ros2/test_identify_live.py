"""Identification on a live robot over DDS, the way a user does it on hardware: `smcspo identify
--write-excitation` gives the excitation as a JointTrajectory; it is published to the robot's
trajectory controller (here our controller node, driving the simulator on
params/plants/plant_error.yaml: known friction, payload and link-3 error, in real time);
`/joint_states` is recorded as `ros2 bag record -s mcap` does (rclpy's serialized messages,
written by `rosbags`); `smcspo identify --bag` fits the bag.

Build first: cargo build --release --bins.
"""

from __future__ import annotations

import re
import subprocess
import time

import yaml
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from conftest import ROOT, rust_binary
from test_nodes_interop import CTL, CTL_EXE, SIM, SIM_EXE, secs, start_node

URDF = ("--urdf", str(ROOT / "urdf" / "dual_arm.urdf"), "--arms", "left:left_ee,right:right_ee")
# The paper's arm with no configured motion: every joint holds where it is found.
HOLD = ("--ros-args", "-p", "scenario:=hold", "-p",
        f"robot_description_file:={ROOT / 'urdf' / 'dual_arm.urdf'}",
        "-p", "arms:=[left:left_ee,right:right_ee]")
DEEP = QoSProfile(depth=50000, reliability=ReliabilityPolicy.RELIABLE)
EXCITATION_S, LEAD_S = 10.0, 2.0


def smcspo(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(rust_binary("smcspo")), *args], capture_output=True, text=True,
                          timeout=300, check=True, cwd=ROOT)


def from_yaml(doc: dict) -> JointTrajectory:
    """A JointTrajectory from its YAML form, field by field (what `ros2 topic pub` does)."""
    m = JointTrajectory()
    m.joint_names = list(doc["joint_names"])
    for p in doc["points"]:
        pt = JointTrajectoryPoint()
        pt.positions = [float(x) for x in p["positions"]]
        pt.velocities = [float(x) for x in p["velocities"]]
        pt.accelerations = [float(x) for x in p["accelerations"]]
        pt.time_from_start.sec = p["time_from_start"]["sec"]
        pt.time_from_start.nanosec = p["time_from_start"]["nanosec"]
        m.points.append(pt)
    return m


def test_excite_record_and_fit_a_robot_over_dds(spawn_rust, peer, tmp_path):
    traj_file = tmp_path / "excitation.yaml"
    smcspo("identify", "--scenario", "hold", *URDF, "--duration", str(EXCITATION_S),
           "--lead", str(LEAD_S), "--write-excitation", str(traj_file))
    traj = from_yaml(yaml.safe_load(traj_file.read_text()))

    recorded: list[tuple[int, bytes]] = []
    peer.node.create_subscription(JointState, "/joint_states",
                                  lambda b: recorded.append((time.time_ns(), b)), DEEP, raw=True)
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, *HOLD)
    peer.spin_for(0.5)
    start_node(spawn_rust, peer, SIM_EXE, SIM, *HOLD, "-p", "noise:=false",
               "-p", f"sim_params_file:={ROOT / 'params/plants/plant_error.yaml'}")
    peer.spin_until(lambda: len(recorded) > 500, 20.0, "0.5 s of joint_states")
    pub = peer.node.create_publisher(JointTrajectory, f"/{CTL}/joint_trajectory", 10)
    peer.spin_until(lambda: pub.get_subscription_count() > 0, 10.0, "the controller's trajectory topic")
    # A volatile message sent just as the topic matches can be missed (the reader may match
    # the writer after the writer matched it): sent again each second until the controller says
    # it took it, as a user would who sees no motion.
    accepted = re.compile(r"joint_trajectory accepted: .* from t = ([0-9.]+) s")
    for _ in range(10):
        pub.publish(traj)
        deadline = time.monotonic() + 1.0
        while time.monotonic() < deadline and not accepted.search(ctl.stderr()):
            peer.spin_for(0.05)
        if accepted.search(ctl.stderr()):
            break
    found = accepted.findall(ctl.stderr())
    assert len(found) == 1, ctl.stderr()[-2000:]
    t_start = float(found[0])
    stamp = lambda b: secs(deserialize_message(b, JointState).header.stamp)  # noqa: E731
    peer.spin_until(lambda: stamp(recorded[-1][1]) > t_start + LEAD_S + EXCITATION_S + 0.5,
                    EXCITATION_S + LEAD_S + 30.0, "the excitation's end")

    bag = tmp_path / "excite"
    store = get_typestore(Stores.ROS2_JAZZY)
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        for ns, raw in recorded:
            w.write(c, ns, raw)
    out = tmp_path / "fit.yaml"
    r = smcspo("identify", "--scenario", "hold", *URDF, "--bag", str(bag), "--out", str(out))
    print(r.stderr[-1500:])
    fit = yaml.safe_load(out.read_text())["control"]
    print("live fit:", fit["friction"]["viscous"], fit["friction"]["coulomb"],
          [p["mass"] for p in fit["payload"]], f"{len(recorded)} messages")
    # The plant's: b = 0.05 N m s/rad, c = 0.1 N m; 0.1 kg at each tip plus link 3's 10 % that
    # the payload absorbs (0.134 kg offline: docs/compensation.md).
    assert all(abs(x - 0.05) < 0.0025 for x in fit["friction"]["viscous"]), fit["friction"]
    assert all(abs(x - 0.1) < 0.005 for x in fit["friction"]["coulomb"]), fit["friction"]
    assert all(abs(p["mass"] - 0.134) < 0.007 for p in fit["payload"]), fit["payload"]
