"""The tare and the compensation file over DDS, called by an rclpy peer: the simulator's plant
carries what the controller's model lacks (params/plants/plant_error.yaml: 0.1 kg at each hand,
link 3 10 % heavier, joint friction), so at rest after case I's rise the estimate shows a false
force. `~/tare` is refused while the arms move, with the reason; at rest it zeroes the force;
`~/clear_tare` brings it back; `compensation_file` (the friction and payload that `smcspo
identify` fits) set live removes it without a tare.

Build first: cargo build --release --bins.
"""

from __future__ import annotations

import math

from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from std_srvs.srv import Trigger

from test_nodes_interop import CTL, ROOT, secs, start_nodes  # noqa: F401 (fixture)

RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
ARMS = ("left", "right")


def follow_wrenches(peer):
    """{arm: [(stamp_s, |F|)]} from each arm's reaction_wrench."""
    got = {a: [] for a in ARMS}
    for a in ARMS:
        def cb(m, a=a):
            f = m.wrench.force
            got[a].append((secs(m.header.stamp), math.sqrt(f.x ** 2 + f.y ** 2 + f.z ** 2)))
        peer.node.create_subscription(WrenchStamped, f"/{a}_arm/reaction_wrench", cb, RELIABLE)
    return got


def peak_after(got, t0: float) -> float:
    return max(f for a in ARMS for (t, f) in got[a] if t >= t0)


def spin_until_stamp(peer, got, t: float, what: str):
    peer.spin_until(lambda: all(got[a] and got[a][-1][0] >= t for a in ARMS), 30.0, what)


def test_tare_at_rest_zeroes_the_false_force_and_is_refused_while_moving(start_nodes, peer,
                                                                         tmp_path):
    got = follow_wrenches(peer)
    start_nodes(ctl_args=("--ros-args", "-p", "scenario:=I"),
                sim_args=("--ros-args", "-p", "scenario:=I", "-p", "noise:=false",
                          "-p", f"sim_params_file:={ROOT / 'params/plants/plant_error.yaml'}"))
    # During the rise (it starts at t = 0): refused, naming the joint and its speed.
    spin_until_stamp(peer, got, 1.0, "estimates during the rise")
    r = peer.call(Trigger, f"/{CTL}/tare", Trigger.Request())
    assert not r.success and "the arm is moving: joint '" in r.message, r
    # The plant, slowed by its friction, still creeps at 7 mrad/s at 9 s (a tare taken then
    # drifts away at 0.15 N/s as the payload's gravity turns in the tip frame:
    # docs/compensation.md): refused too, though a mean speed over 0.2 s would let it by.
    spin_until_stamp(peer, got, 9.0, "estimates while creeping")
    r = peer.call(Trigger, f"/{CTL}/tare", Trigger.Request())
    assert not r.success and "the arm is moving: joint '" in r.message, r
    # At rest by 11.5 s (1.3 mrad/s): the unmodelled payload reads as a force.
    spin_until_stamp(peer, got, 11.5, "estimates at rest")
    before = peak_after(got, 11.0)
    assert before > 0.5, before
    r = peer.call(Trigger, f"/{CTL}/tare", Trigger.Request())
    assert r.success and r.message.startswith("tared: offsets ["), r
    t_tare = max(got[a][-1][0] for a in ARMS)
    spin_until_stamp(peer, got, t_tare + 0.5, "estimates after the tare")
    after = peak_after(got, t_tare + 0.05)
    print(f"tare over DDS: peak force {before:.4f} N before, {after:.4f} N after")
    assert after <= 0.1, (before, after)
    # Cleared: the false force is back.
    r = peer.call(Trigger, f"/{CTL}/clear_tare", Trigger.Request())
    assert r.success, r
    t_clear = max(got[a][-1][0] for a in ARMS)
    spin_until_stamp(peer, got, t_clear + 0.5, "estimates after clear_tare")
    assert peak_after(got, t_clear + 0.05) > 0.5 * before

    # The compensation file, live: the fitted payload and friction remove it without a tare
    # (here the plant's own values, as `smcspo identify` finds them to 1 %).
    comp = tmp_path / "compensation.yaml"
    comp.write_text(
        "control:\n"
        "  friction: {viscous: 0.05, coulomb: 0.1, velocity_scale: 0.05}\n"
        "  payload:\n"
        "    - {link: left_ee, mass: 0.1343, com: [-0.0195, 0, -0.0024],"
        " inertia: [4.2e-4, 0, 0, 8.4e-4, 0, 4.2e-4]}\n"
        "    - {link: right_ee, mass: 0.1343, com: [-0.0195, 0, -0.0024],"
        " inertia: [4.2e-4, 0, 0, 8.4e-4, 0, 4.2e-4]}\n")
    bad = Parameter(name="compensation_file",
                    value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                         string_value=str(tmp_path / "missing.yaml")))
    res = peer.call(SetParameters, f"/{CTL}/set_parameters",
                    SetParameters.Request(parameters=[bad])).results[0]
    assert not res.successful and "missing.yaml" in res.reason, res
    good = Parameter(name="compensation_file",
                     value=ParameterValue(type=ParameterType.PARAMETER_STRING,
                                          string_value=str(comp)))
    res = peer.call(SetParameters, f"/{CTL}/set_parameters",
                    SetParameters.Request(parameters=[good])).results[0]
    assert res.successful, res
    t_comp = max(got[a][-1][0] for a in ARMS)
    spin_until_stamp(peer, got, t_comp + 1.0, "estimates after the compensation file")
    assert peak_after(got, t_comp + 0.5) < 0.2 * before, (before, peak_after(got, t_comp + 0.5))
