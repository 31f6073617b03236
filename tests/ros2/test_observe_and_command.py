"""Commanding the controller and using it beside another controller, with rclpy as the peer.

- `~/joint_trajectory` (trajectory_msgs/JointTrajectory, as the joint trajectory controller
  takes it): a trajectory sent by rclpy is followed (the tracking error it reaches is measured);
  a refused one leaves the motion in progress unchanged.
- `mode:=observe` on the simulator's own controller (`plant_controller:=pd_gravity`): no
  command from us, the wrench estimated from `joint_states` positions and efforts, compared to
  the simulator's ground truth.
- `mode:=observe` with rclpy publishing `joint_states` (no simulator of ours): the estimates come
  out, finite, at the input's rate, and equal the external torque the efforts imply; without
  efforts, one warning naming the field and nothing published.

Build first: cargo build --release --bins.
"""

from __future__ import annotations

import math
import re
import time

from geometry_msgs.msg import WrenchStamped
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from conftest import ROOT
from test_nodes_interop import (CTL, CTL_EXE, HOME, JOINTS, SIM, SIM_EXE, all_finite,
                                model_gravity, secs, start_node, wait_for_log)

DEEP = QoSProfile(depth=20000, reliability=ReliabilityPolicy.RELIABLE)
# The paper's arm with no configured motion: every joint holds where it is found.
HOLD = ("--ros-args", "-p", "scenario:=hold", "-p", f"robot_description_file:={ROOT / 'urdf' / 'dual_arm.urdf'}",
        "-p", "arms:=[left:left_ee,right:right_ee]")


def point(t: float, positions, velocities=()) -> JointTrajectoryPoint:
    p = JointTrajectoryPoint()
    p.positions = [float(x) for x in positions]
    p.velocities = [float(x) for x in velocities]
    p.time_from_start.sec = int(t)
    p.time_from_start.nanosec = int(round((t - int(t)) * 1e9))
    return p


def trajectory(names, points) -> JointTrajectory:
    m = JointTrajectory()
    m.joint_names = list(names)
    m.points = list(points)
    return m


def accepted_at(proc, n: int) -> float:
    """The takeover time of the n-th accepted trajectory, from the controller's log."""
    times = re.findall(r"joint_trajectory accepted: .* from t = ([0-9.]+) s", proc.stderr())
    return float(times[n])


def test_a_trajectory_from_rclpy_is_followed_and_a_bad_one_changes_nothing(spawn_rust, peer):
    desired = peer.collect(JointState, "/desired_joint_states", DEEP)
    states = peer.collect(JointState, "/joint_states", DEEP)
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, *HOLD)
    peer.spin_for(0.5)
    start_node(spawn_rust, peer, SIM_EXE, SIM, *HOLD)
    pub = peer.node.create_publisher(JointTrajectory, f"/{CTL}/joint_trajectory", 10)
    peer.spin_until(lambda: desired and secs(desired[-1].header.stamp) > 1.0, 20.0,
                    "1 s of the loop")
    i1, i2 = JOINTS.index("left_joint_1"), JOINTS.index("left_joint_2")
    # Names in another order than the model's; positions only, then a last point at rest.
    pub.publish(trajectory(["left_joint_2", "left_joint_1"],
                           [point(1.0, [0.3, -0.2]), point(2.0, [0.5, -0.4], [0.0, 0.0])]))
    wait_for_log(ctl, "joint_trajectory accepted", timeout=10.0, peer=peer)
    t0 = accepted_at(ctl, 0)
    peer.spin_until(lambda: secs(states[-1].header.stamp) > t0 + 3.0, 20.0, "the trajectory's end")
    q_at = {round(secs(m.header.stamp), 6): m.position for m in states}
    during = [(secs(d.header.stamp), d.position, q_at[k]) for d in desired
              if t0 <= (k := round(secs(d.header.stamp), 6)) <= t0 + 2.0 and k in q_at]
    assert len(during) > 1000, len(during)
    rms = math.sqrt(sum((d[j] - q[j]) ** 2 for _, d, q in during for j in (i1, i2))
                    / (2 * len(during)))
    end = [q for t, q in ((secs(m.header.stamp), m.position) for m in states)
           if t0 + 2.5 <= t <= t0 + 3.0]
    final = max(max(abs(q[i1] + 0.4), abs(q[i2] - 0.5)) for q in end)
    print(f"trajectory over DDS: tracking RMS {rms * 1e3:.2f} mrad while moving, "
          f"final error {final * 1e3:.3f} mrad ({len(during)} samples)")
    assert rms < 0.01, f"tracking RMS {rms:.4f} rad"
    assert final < 1e-3, f"final error {final:.5f} rad"
    # The right arm, not named, held still meanwhile.
    right = JOINTS.index("right_joint_1")
    assert max(abs(d[right] - during[0][1][right]) for _, d, _ in during) == 0.0

    # A slow move; bad trajectories sent during it are refused, each with its reason, and the
    # move goes on as if they had not been sent.
    pub.publish(trajectory(["left_joint_1"], [point(3.0, [0.2])]))
    peer.spin_until(lambda: len(re.findall("joint_trajectory accepted", ctl.stderr())) >= 2, 10.0,
                    "the second trajectory accepted")
    t1 = accepted_at(ctl, 1)
    bad = [
        (trajectory(["left_joint_9"], [point(1.0, [0.0])]), "joint 'left_joint_9' is not a joint"),
        (trajectory(["left_joint_1"], [point(1.0, [4.0])]), "beyond its limits"),
        (trajectory(["left_joint_1"], [point(1.0, [0.0]), point(0.5, [0.1])]),
         "does not come after"),
        (trajectory(["left_joint_1"], [point(1.0, [float("nan")])]), "is not finite"),
    ]
    for msg, reason in bad:
        pub.publish(msg)
        wait_for_log(ctl, reason, timeout=10.0, peer=peer)
    peer.spin_until(lambda: secs(desired[-1].header.stamp) > t1 + 3.5, 20.0, "the move's end")
    q_start = -0.4
    line = [(secs(d.header.stamp) - t1, d.position[i1]) for d in desired
            if t1 <= secs(d.header.stamp) <= t1 + 3.5]
    worst = max(abs(q - (q_start + (0.2 - q_start) * min(s / 3.0, 1.0))) for s, q in line)
    print(f"refused trajectories: the move in progress off its line by {worst:.2e} rad")
    assert worst < 1e-9, f"the move in progress changed: {worst} rad off"
    assert "the motion in progress goes on" in ctl.stderr()


def test_observe_mode_on_the_simulators_own_controller(spawn_rust, peer):
    est = peer.collect(WrenchStamped, "/left_arm/reaction_wrench", DEEP)
    true = peer.collect(WrenchStamped, "/sim/left_arm/contact_wrench", DEEP)
    states = peer.collect(JointState, "/joint_states", DEEP)
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, "--ros-args", "-p", "scenario:=IV",
                     "-p", "mode:=observe")
    peer.spin_for(0.5)
    sim = start_node(spawn_rust, peer, SIM_EXE, SIM, "--ros-args", "-p", "scenario:=IV",
                     "-p", "noise:=false",
                     "-p", "plant_controller:=pd_gravity")
    assert "observe mode" in ctl.stderr()
    peer.spin_until(lambda: est and secs(est[-1].header.stamp) > 7.0, 40.0, "7 s of case IV")
    # Nothing of ours commands: no joint_effort publisher in the graph.
    assert peer.node.count_publishers("/joint_effort") == 0
    assert all("effort" not in t for t, _ in peer.node.get_publisher_names_and_types_by_node(
        CTL, "/")), "the controller publishes no command"
    # An estimate per joint_states (those of the window that arrived).
    window = [m for m in states if 2.0 <= secs(m.header.stamp) <= 6.0]
    n_est = len([m for m in est if 2.0 <= secs(m.header.stamp) <= 6.0])
    assert n_est >= 0.95 * len(window), (n_est, len(window))
    t_true = {round(secs(m.header.stamp), 6): m.wrench.force for m in true}
    pairs = [(m.wrench.force, t_true[k]) for m in est
             if 5.5 <= (k := round(secs(m.header.stamp), 6)) <= 7.0 and k in t_true]
    assert len(pairs) > 500, len(pairs)
    err = math.sqrt(sum((e.x - g.x) ** 2 + (e.z - g.z) ** 2 for e, g in pairs) / len(pairs))
    peak = max(math.hypot(g.x, g.z) for _, g in pairs)
    print(f"observe over DDS (case IV, PD + gravity robot): force RMS error {err:.4f} N, "
          f"peak {peak:.3f} N, NRMSE {err / peak:.4f}")
    assert peak > 0.5, f"case IV's contact reaches {peak:.3f} N"
    assert err < 0.05 * peak
    # The robot's own controller takes a trajectory on its own topic (the simulator's); ours
    # goes on watching, the estimate still the truth (sent once case IV's contact is over).
    pub = peer.node.create_publisher(JointTrajectory, f"/{SIM}/joint_trajectory", 10)
    peer.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, "the simulator to match")
    peer.spin_until(lambda: secs(est[-1].header.stamp) > 8.5, 20.0, "the contact released")
    pub.publish(trajectory(["left_joint_3"], [point(1.0, [-0.6], [0.0])]))
    wait_for_log(sim, "joint_trajectory accepted", timeout=10.0, peer=peer)
    t_sent = secs(states[-1].header.stamp)
    peer.spin_until(lambda: secs(states[-1].header.stamp) > t_sent + 2.5, 20.0, "the move")
    j3 = JOINTS.index("left_joint_3")
    final = [m.position[j3] for m in states if secs(m.header.stamp) > t_sent + 2.0]
    t_true = {round(secs(m.header.stamp), 6): m.wrench.force for m in true}
    off = [math.hypot(m.wrench.force.x - g.x, m.wrench.force.z - g.z) for m in est
           if t_sent <= secs(m.header.stamp) <= t_sent + 2.5
           and (g := t_true.get(round(secs(m.header.stamp), 6))) is not None]
    print(f"the robot's own trajectory: left_joint_3 at {final[-1]:.4f} rad (target -0.6), "
          f"estimate off the truth meanwhile by up to {max(off):.4f} N")
    assert abs(final[-1] + 0.6) < 5e-3
    assert len(off) > 1000 and max(off) < 0.02 * peak
    assert sim.running() and ctl.running()


def test_observe_mode_with_an_rclpy_robot(spawn_rust, peer):
    """rclpy is the robot: it holds the arms at HOME and reports efforts = g(q) − τ_ext, the
    torque a static arm's own controller applies while the environment pushes with τ_ext."""
    wrench = peer.collect(WrenchStamped, "/left_arm/reaction_wrench", DEEP)
    ext = peer.collect(JointState, "/external_torque", DEEP)
    # The peer's sends may stall on a loaded machine: a silence is not what is tested here.
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, *HOLD, "-p", "mode:=observe",
                     "-p", "state_timeout:=2.0")
    pub = peer.node.create_publisher(JointState, "/joint_states", 50)
    peer.spin_until(lambda: pub.get_subscription_count() >= 1, 10.0, "the controller to match")
    g = model_gravity(HOME)
    tau_ext = [0.05, -0.03, 0.02, 0.0, 0.0, 0.0]
    period = 0.005  # 200 Hz
    now = peer.node.get_clock().now().nanoseconds * 1e-9
    k = 0

    def send(with_effort: bool, seconds: float):
        nonlocal k
        end = k + int(seconds / period)
        next_send = time.monotonic()
        while k < end:
            m = JointState()
            t = now + k * period
            m.header.stamp.sec, m.header.stamp.nanosec = int(t), int((t % 1.0) * 1e9)
            m.name = JOINTS
            m.position = HOME
            m.velocity = [0.0] * 6
            if with_effort:
                m.effort = [gi - ti for gi, ti in zip(g, tau_ext)]
            pub.publish(m)
            k += 1
            while True:  # take what arrived, then wait for the next period
                peer.executor.spin_once(timeout_sec=0.0)
                next_send += period
                delay = next_send - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                break

    send(True, 3.0)
    peer.spin_for(0.5)
    late = [m for m in ext if secs(m.header.stamp) >= now + 2.0]
    assert late, "estimates from the rclpy robot"
    assert all(all_finite(m.effort) for m in ext)
    worst = max(abs(e - t) for m in late for e, t in zip(m.effort, tau_ext))
    # At the input's rate: one estimate per message once valid (sent 1-3 s: 400).
    n = len([m for m in wrench if now + 1.0 <= secs(m.header.stamp) < now + 3.0 - 1e-9])
    print(f"observe with an rclpy robot: {n} wrenches for 400 joint_states in 2 s, "
          f"torque error up to {worst:.2e} N m")
    assert n >= 380, n
    assert worst < 1e-3, f"external torque off by {worst} N m"
    # Without efforts: one warning naming the field, nothing published.
    peer.spin_for(0.3)
    n_before = len(wrench)
    t_start = time.monotonic()
    send(False, 1.0)
    peer.spin_for(0.3)
    elapsed = time.monotonic() - t_start
    assert len(wrench) == n_before, "nothing is published from joint_states without efforts"
    err = ctl.stderr()
    assert "field 'effort'" in err
    warnings = err.count("field 'effort'")
    assert warnings <= 1 + elapsed / 2.0, f"rate-limited (one per 2 s): {warnings} in {elapsed:.1f} s"
