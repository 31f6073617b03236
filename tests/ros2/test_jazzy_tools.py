"""What a ROS 2 user expects beside the estimate, with rclpy as the peer: `/diagnostics` from both
nodes (levels that change when the input goes stale), the wrench also in the base frame (checked
against Pinocchio's forward kinematics), and the outputs' QoS by parameter.

Build first: cargo build --release --bins.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState

from conftest import ROOT
from test_nodes_interop import CTL, CTL_EXE, SIM, SIM_EXE, secs, start_node

DEEP = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
LEVEL = {0: "OK", 1: "WARN", 2: "ERROR", 3: "STALE"}


def level(status) -> int:
    """DiagnosticStatus.level is a `byte`: rclpy gives it as bytes of length 1."""
    lv = status.level
    return lv if isinstance(lv, int) else lv[0]


def statuses(arrays, hardware_id: str) -> dict[str, object]:
    """The latest status of each name from `hardware_id`."""
    out = {}
    for a in arrays:
        for s in a.status:
            if s.hardware_id == hardware_id:
                out[s.name] = s
    return out


def test_diagnostics_from_both_nodes_and_their_levels(spawn_rust, peer):
    diags = peer.collect(DiagnosticArray, "/diagnostics", DEEP)
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, "--ros-args", "-p", "scenario:=IV")
    peer.spin_for(0.5)
    sim = start_node(spawn_rust, peer, SIM_EXE, SIM, "--ros-args", "-p", "scenario:=IV",
                     "-p", "noise:=false")
    peer.spin_until(lambda: statuses(diags, f"/{SIM}") and
                    statuses(diags, f"/{CTL}").get(f"{CTL}: input", None) is not None and
                    level(statuses(diags, f"/{CTL}")[f"{CTL}: input"]) == 0, 20.0,
                    "diagnostics of both nodes, the controller's input OK")
    peer.spin_for(1.5)
    c = statuses(diags, f"/{CTL}")
    s = statuses(diags, f"/{SIM}")
    print({k: (LEVEL[level(v)], v.message) for k, v in {**c, **s}.items()})
    assert set(c) >= {f"{CTL}: input", f"{CTL}: estimator", f"{CTL}: cycle", f"{CTL}: command",
                      f"{CTL}: left_arm wrench", f"{CTL}: right_arm wrench"}, set(c)
    assert level(c[f"{CTL}: estimator"]) == 0
    rate = float(dict((kv.key, kv.value) for kv in c[f"{CTL}: input"].values)["rate_hz"])
    assert 800 < rate < 1200, rate
    cond = dict((kv.key, kv.value) for kv in c[f"{CTL}: left_arm wrench"].values)
    assert float(cond["jacobian_condition"]) >= 1.0
    loop = s[f"{SIM}: loop"]
    # OK, or WARN when a loaded machine misses over 1 % of the cycles (its message says so).
    loop_values = dict((kv.key, kv.value) for kv in loop.values)
    assert level(loop) in (0, 1) and float(loop_values["real_time_factor"]) > 0.5, loop.message
    # The simulator stops: the controller's input goes stale, its diagnostics say so.
    sim.stop()
    n = len(diags)
    peer.spin_until(lambda: any(st.name == f"{CTL}: input" and level(st) == 2
                                for a in diags[n:] for st in a.status), 10.0,
                    "the controller's input reported stale (ERROR)")
    c = statuses(diags, f"/{CTL}")
    assert "no valid joint_states" in c[f"{CTL}: input"].message
    assert level(c[f"{CTL}: estimator"]) == 3
    assert ctl.running()


def test_the_base_frame_wrench_is_the_end_effector_one_rotated_by_the_kinematics(spawn_rust, peer):
    ee = peer.collect(WrenchStamped, "/left_arm/reaction_wrench", DEEP)
    base = peer.collect(WrenchStamped, "/left_arm/reaction_wrench_in_base", DEEP)
    est = peer.collect(JointState, f"/{CTL}/estimated_joint_states", DEEP)
    start_node(spawn_rust, peer, CTL_EXE, CTL, "--ros-args", "-p", "scenario:=IV")
    peer.spin_for(0.5)
    start_node(spawn_rust, peer, SIM_EXE, SIM, "--ros-args", "-p", "scenario:=IV")
    peer.spin_until(lambda: base and secs(base[-1].header.stamp) > 6.5, 30.0, "6.5 s of case IV")
    assert base[0].header.frame_id == "world" and ee[0].header.frame_id == "left_ee"
    model = pin.buildModelFromUrdf(str(ROOT / "urdf" / "dual_arm.urdf"))
    data = model.createData()
    frame = model.getFrameId("left_ee")
    q_hat = {round(secs(m.header.stamp), 6): dict(zip(m.name, m.position)) for m in est}
    e_at = {round(secs(m.header.stamp), 6): m.wrench for m in ee}
    worst, n, peak = 0.0, 0, 0.0
    for m in base:
        k = round(secs(m.header.stamp), 6)
        if k not in q_hat or k not in e_at:
            continue
        q = pin.neutral(model)
        for j in range(1, model.njoints):
            q[model.joints[j].idx_q] = q_hat[k][model.names[j]]
        pin.framesForwardKinematics(model, data, q)
        r = data.oMf[frame].rotation
        w = e_at[k]
        f = r @ np.array([w.force.x, w.force.y, w.force.z])
        t = r @ np.array([w.torque.x, w.torque.y, w.torque.z])
        b = m.wrench
        worst = max(worst, float(np.abs(f - [b.force.x, b.force.y, b.force.z]).max()),
                    float(np.abs(t - [b.torque.x, b.torque.y, b.torque.z]).max()))
        peak = max(peak, math.hypot(b.force.x, b.force.z))
        n += 1
    print(f"base frame vs R(q̂) · end-effector frame (Pinocchio FK): {n} pairs, worst {worst:.2e} "
          f"(forces up to {peak:.2f} N)")
    assert n > 3000 and peak > 0.5
    assert worst < 1e-9


def test_outputs_qos_by_parameter(spawn_rust, peer):
    # Best effort: what best-effort readers get, and reliable readers (echo's default) do not.
    be_reader = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)
    rel_reader = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    got_be = peer.collect(JointState, "/joint_states", be_reader)
    got_rel = peer.collect(JointState, "/joint_states", rel_reader)
    sim = start_node(spawn_rust, peer, SIM_EXE, SIM, "--ros-args", "-p", "scenario:=IV",
                     "-p", "qos_reliability:=best_effort")
    peer.spin_until(lambda: len(got_be) > 20, 10.0, "joint_states on a best-effort reader")
    peer.spin_for(0.5)
    assert not got_rel, "a best-effort writer serves no reliable reader"
    info = peer.node.get_publishers_info_by_topic("/joint_states")
    assert [i.qos_profile.reliability for i in info] == [ReliabilityPolicy.BEST_EFFORT]
    sim.stop()
    # Transient local: a reader that joins late gets what was published before it joined.
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, "--ros-args", "-p", "scenario:=hold",
                     "-p", f"robot_description_file:={ROOT / 'urdf' / 'dual_arm.urdf'}",
                     "-p", "arms:=[left:left_ee,right:right_ee]",
                     "-p", "qos_durability:=transient_local", "-p", "qos_depth:=3")
    pub = peer.node.create_publisher(JointState, "/joint_states", 10)
    peer.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, "the controller to match")
    joints = [f"{a}_joint_{i}" for a in ("left", "right") for i in (1, 2, 3)]
    for k in range(10):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = 100, k * 1_000_000
        m.name = joints
        m.position = [0.0] * 6
        pub.publish(m)
        peer.spin_for(0.02)
    peer.spin_for(0.5)
    late = peer.collect(JointState, "/desired_joint_states",
                        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                   durability=DurabilityPolicy.TRANSIENT_LOCAL))
    # Discovery and the history's delivery take longer on a loaded machine (CI builds the
    # colcon workspace meanwhile): wait for them, then a little more for the rest.
    peer.spin_until(lambda: len(late) >= 3, 15.0, "the late reader's transient-local history")
    peer.spin_for(0.5)
    stamps = [m.header.stamp.nanosec // 1_000_000 for m in late]
    print(f"late transient-local reader got stamps {stamps}")
    # RustDDS 0.15 serves a late joiner the writer's retained history, not only its last
    # qos_depth samples (docs/ros_tools.md): all ten here, in order.
    assert len(stamps) >= 3 and stamps[-3:] == [7, 8, 9], stamps
    assert ctl.running()
