"""Contact and collision detection over DDS, seen by an rclpy subscriber: the collision of
case III raises both arms' `collision_detected` (and `contact_detected`), with the event in the
controller's log and the hold reaction latched (`~/clear_collision` refused while the
collision is still detected); a few seconds of free motion (case I) with the paper's noise
raise nothing. The 10-minute free-motion run is launch_scripts/detect_soak.sh
(docs/detection.md).

Build first: cargo build --release --bins.
"""

from __future__ import annotations

from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from test_nodes_interop import CTL, start_nodes, wait_for_log  # noqa: F401 (fixture)

RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
TOPICS = [f"/{arm}_arm/{level}_detected" for arm in ("left", "right")
          for level in ("contact", "collision")]


def collect_levels(peer) -> dict[str, list[bool]]:
    got = {t: [] for t in TOPICS}
    for t in TOPICS:
        peer.node.create_subscription(Bool, t, lambda m, t=t: got[t].append(m.data), RELIABLE)
    return got


def test_case_iii_collision_raises_both_arms_and_holds(start_nodes, peer):
    got = collect_levels(peer)
    ctl, _ = start_nodes(
        ctl_args=("--ros-args", "-p", "scenario:=III", "-p", "collision_reaction:=hold"),
        sim_args=("--ros-args", "-p", "scenario:=III"))
    # The state is repeated at 10 Hz: false on every topic before the contact (about 5.4 s).
    peer.spin_until(lambda: all(len(v) >= 5 for v in got.values()), 10.0, "the level topics")
    assert not any(x for v in got.values() for x in v[:5]), got
    # The pads touch at about 5.4 s of sim time; the collision is raised some 0.5 s later.
    peer.spin_until(lambda: all(True in got[f"/{a}_arm/collision_detected"]
                                for a in ("left", "right")), 20.0, "collision on both arms")
    assert True in got["/left_arm/contact_detected"] and True in got["/right_arm/contact_detected"]
    err = wait_for_log(ctl, "collision detected on arm 'right'", peer=peer)
    assert "collision detected on arm 'left'" in err, err[-3000:]
    assert "collision reaction: holding position" in err, err[-3000:]
    # Held against the other arm, the collision stays: clearing is refused with the reason.
    r = peer.call(Trigger, f"/{CTL}/clear_collision", Trigger.Request())
    assert not r.success and "still detected" in r.message, r
    # ~/reset clears the latch and the levels.
    r = peer.call(Trigger, f"/{CTL}/reset", Trigger.Request())
    assert r.success, r
    wait_for_log(ctl, "detection and any collision reaction cleared", peer=peer)


def test_free_motion_with_noise_raises_nothing(start_nodes, peer):
    got = collect_levels(peer)
    ctl, sim = start_nodes(ctl_args=("--ros-args", "-p", "scenario:=I"),
                           sim_args=("--ros-args", "-p", "scenario:=I", "-p", "noise:=true"))
    # 8 s of the motion (the rise is 95 % done by 7 s), noise on, 10 Hz repeats and any change.
    peer.spin_for(8.0)
    for t, v in got.items():
        assert len(v) >= 50, (t, len(v))
        assert not any(v), (t, v.count(True))
    assert " detected on arm " not in ctl.stderr(), ctl.stderr()[-3000:]
    assert ctl.running() and sim.running()


def test_jump_rejection_over_dds_keeps_the_noise_out_of_the_estimate(start_nodes, peer):
    """`jump_rejection:=true` on the controller, the paper's noise on the simulator, case I
    (free motion) in real time: the published external torque stays far below the paper's
    observer's spikes (1.1 N m offline; docs/noise.md), and nothing is detected."""
    from sensor_msgs.msg import JointState
    got = collect_levels(peer)
    peaks = []
    peer.node.create_subscription(
        JointState, "/external_torque",
        lambda m: peaks.append(max(abs(x) for x in m.effort)), RELIABLE)
    ctl, sim = start_nodes(
        ctl_args=("--ros-args", "-p", "scenario:=I", "-p", "jump_rejection:=true"),
        sim_args=("--ros-args", "-p", "scenario:=I", "-p", "noise:=true"))
    peer.spin_for(6.0)
    assert len(peaks) > 1000, len(peaks)
    # The first 0.5 s hold the warm-up and the first draws' settling.
    peak = max(peaks[500:])
    print(f"jump rejection over DDS, case I with noise: peak |τ̂_ext| {peak:.3f} N m")
    assert peak < 0.3, peak
    assert not any(x for v in got.values() for x in v), got
    assert ctl.running() and sim.running()
