"""A real robot's model over DDS: Baxter's two 7-joint arms (preset `baxter`), and the
simulator's live wrench (`~/apply_wrench`, `~/clear_wrenches`), with rclpy as the peer.

Both nodes take the robot, its initial positions and the scripted wrench from the preset
(`-p scenario:=baxter`); nothing in the code names Baxter. The estimate
(`/<arm>_arm/reaction_wrench`) and the simulator's ground truth (`/sim/<arm>_arm/contact_wrench`)
are both the wrench on the hand at the tip link's origin, in the tip link's frame, so they are
compared sample by sample by stamp.

Build first: cargo build --release --bins.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from test_nodes_interop import CTL, CTL_EXE, SIM, SIM_EXE, secs, start_node, wait_for_log

DEEP = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
BAXTER = ("--ros-args", "-p", "scenario:=baxter")
# The preset's wrench on the left hand: |F| = sqrt(4^2 + 10^2) N from 2.5 s, ramp 0.3 s, held
# 2 s, released by 4.8 s.
PEAK_N = math.hypot(4.0, 10.0)


def force(m) -> tuple[float, float, float]:
    f = m.wrench.force
    return (f.x, f.y, f.z)


def norm(v) -> float:
    return math.sqrt(sum(x * x for x in v))


def by_stamp(msgs) -> dict[float, WrenchStamped]:
    return {round(secs(m.header.stamp), 6): m for m in msgs}


def start_pair(spawn_rust, peer, sim_extra=()):
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, *BAXTER)
    peer.spin_for(0.5)
    sim = start_node(spawn_rust, peer, SIM_EXE, SIM, *BAXTER, "-p", "noise:=false", *sim_extra)
    return ctl, sim


def test_baxter_over_dds_estimates_the_wrench_on_its_hand(spawn_rust, peer):
    est = peer.collect(WrenchStamped, "/left_arm/reaction_wrench", DEEP)
    true = peer.collect(WrenchStamped, "/sim/left_arm/contact_wrench", DEEP)
    est_r = peer.collect(WrenchStamped, "/right_arm/reaction_wrench", DEEP)
    states = peer.collect(JointState, "/joint_states", 10)
    start_pair(spawn_rust, peer)
    peer.spin_until(lambda: est and secs(est[-1].header.stamp) > 5.5, 40.0,
                    "5.5 s of the Baxter case over DDS")
    assert est[0].header.frame_id == "left_gripper" and true[0].header.frame_id == "left_gripper"
    # joint_states: the 14 arm joints, then the locked ones at their positions (fingers closed,
    # the mimic followers with their leaders, the head), as Baxter reports its grippers.
    names = list(states[-1].name)
    assert len(names) == 14 + 5 and names[:2] == ["left_s0", "left_s1"], names
    locked = dict(zip(names[14:], states[-1].position[14:]))
    assert set(locked) == {"head_pan", "l_gripper_l_finger_joint", "l_gripper_r_finger_joint",
                           "r_gripper_l_finger_joint", "r_gripper_r_finger_joint"}, locked
    assert all(v == 0.0 for v in locked.values()), locked
    t_true = by_stamp(true)
    pairs = [(secs(m.header.stamp), force(m), force(t_true[k]))
             for k, m in by_stamp(est).items() if k in t_true]
    assert len(pairs) > 2000, len(pairs)
    # Held (3.0-4.4 s, past the ramp and the observer's lag): the estimate follows the truth.
    held = [(t, e, g) for t, e, g in pairs if 3.0 <= t <= 4.4]
    assert len(held) > 500, len(held)
    rms = math.sqrt(sum(norm([a - b for a, b in zip(e, g)]) ** 2 for _, e, g in held) / len(held))
    assert all(abs(norm(g) - PEAK_N) < 1e-6 for _, _, g in held), "truth is the preset's wrench"
    print(f"Baxter over DDS: force RMS error {rms:.4f} N while held ({PEAK_N:.2f} N applied), "
          f"{len(pairs)} pairs")
    assert rms < 0.05 * PEAK_N, f"force RMS error {rms:.3f} N while held ({PEAK_N:.2f} N applied)"
    # Free motion (1.0-2.4 s, and the right arm throughout): no false force beyond 2 % of it.
    free = [norm(e) for t, e, _ in pairs if 1.0 <= t <= 2.4]
    print(f"free motion: left up to {max(free):.4f} N")
    assert free and max(free) < 0.02 * PEAK_N, f"free-motion estimate up to {max(free):.3f} N"
    right = [norm(force(m)) for m in est_r if 1.0 <= secs(m.header.stamp) <= 5.5]
    assert right and max(right) < 0.02 * PEAK_N, f"right arm: up to {max(right):.3f} N"


def test_live_wrench_is_applied_estimated_and_released(spawn_rust, peer):
    est = peer.collect(WrenchStamped, "/right_arm/reaction_wrench", DEEP)
    true = peer.collect(WrenchStamped, "/sim/right_arm/contact_wrench", DEEP)
    _, sim = start_pair(spawn_rust, peer)
    pub = peer.node.create_publisher(WrenchStamped, "/dual_arm_sim/apply_wrench", 10)
    peer.spin_until(lambda: est and secs(est[-1].header.stamp) > 1.0, 20.0, "1 s of the loop")
    # A link the robot does not have is refused with its name; nothing is applied.
    bad = WrenchStamped()
    bad.header.frame_id = "no_such_link"
    bad.wrench.force.z = -5.0
    pub.publish(bad)
    wait_for_log(sim, "no link 'no_such_link'", timeout=10.0, peer=peer)
    w = WrenchStamped()
    w.header.frame_id = "right_gripper"
    w.wrench.force.z = -8.0
    w.wrench.torque.x = 0.3
    pub.publish(w)
    wait_for_log(sim, "on 'right_gripper'", timeout=10.0, peer=peer)
    n0 = len(true)
    # The truth reaches it (in the link frame it was given in) after the 0.1 s ramp.
    peer.spin_until(lambda: any(abs(m.wrench.force.z + 8.0) < 1e-9 for m in true[n0:]), 10.0,
                    "the applied wrench in the ground truth")
    t_on = next(secs(m.header.stamp) for m in true[n0:] if abs(m.wrench.force.z + 8.0) < 1e-9)
    peer.spin_until(lambda: secs(est[-1].header.stamp) > t_on + 0.5, 10.0, "0.5 s under load")
    late = [m for m in est if t_on + 0.2 <= secs(m.header.stamp) <= t_on + 0.5]
    assert late
    for m in late:
        assert abs(m.wrench.force.z + 8.0) < 0.4 and abs(m.wrench.torque.x - 0.3) < 0.1, m.wrench
    # Released over the ramp by ~/clear_wrenches.
    r = peer.call(Trigger, "/dual_arm_sim/clear_wrenches", Trigger.Request())
    assert r.success, r.message
    n1 = len(true)
    peer.spin_until(lambda: any(norm(force(m)) == 0.0 for m in true[n1:]), 10.0,
                    "the wrench released in the ground truth")
    t_off = next(secs(m.header.stamp) for m in true[n1:] if norm(force(m)) == 0.0)
    peer.spin_until(lambda: secs(est[-1].header.stamp) > t_off + 0.3, 10.0, "0.3 s after")
    after = [norm(force(m)) for m in est if t_off + 0.1 <= secs(m.header.stamp) <= t_off + 0.3]
    assert after and max(after) < 0.2, f"estimate after release up to {max(after):.3f} N"
