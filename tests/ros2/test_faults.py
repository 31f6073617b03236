"""Faults at the node level, against ROS 2 Jazzy rclpy / Fast DDS: one test per row of
docs/faults.md that needs the running nodes (the rows about the equations are Rust tests).

rclpy plays the peer (the simulator for the controller, the controller for the simulator), or
both real nodes run and one of them is killed with SIGKILL and started again. Every test uses
conftest's fixtures: its own ROS_DOMAIN_ID, loopback only, processes stopped by pid.

Waits are generous (a loaded 2-core machine), checks on values are tight: where the controller
is fed from rclpy in lockstep, a run with the fault is held to the same run without it (to the
last bit where the fault must change nothing); the documented fallback values are checked
exactly (the safe command, zero effort, the held command). Exact timing (how long after the
last message the input is stale, how long a command is held) is the state machines' and is
checked with explicit time in crates/smcspo-core/tests/supervise.rs; here, where a loaded
machine can stall rclpy, only what the protocol fixes is counted: stamps, order, values.

Build first: cargo build --release --bins --examples  (SMCSPO_BIN_DIR / CARGO_TARGET_DIR are
honoured).
"""

from __future__ import annotations

import math
import random
import re
import signal
import time
from pathlib import Path

import pytest
import yaml
from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from conftest import ROOT
from test_nodes_interop import (  # noqa: F401  (start_nodes is a fixture)
    CTL,
    CTL_EXE,
    EFFORT_LIMIT,
    HOME,
    JOINTS,
    SIM,
    SIM_EXE,
    all_finite,
    model_gravity,
    secs,
    start_node,
    start_nodes,
    wait_for_log,
)

DEEP_RELIABLE = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
DEEP_BEST_EFFORT = QoSProfile(depth=5000, reliability=ReliabilityPolicy.BEST_EFFORT)
ROSOUT_QOS = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
NS = 1_000_000_000
OTHER = "other_robot_joint_1"


# --------------------------------------------------------------------------
# helpers


def set_stamp(msg, ns: int):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, NS)
    return msg


def stamp_ns(stamp) -> int:
    return stamp.sec * NS + stamp.nanosec


def joint_state(names, position, velocity=(), effort=(), ns: int = 0) -> JointState:
    m = JointState()
    m.name = list(names)
    m.position = [float(x) for x in position]
    m.velocity = [float(x) for x in velocity]
    m.effort = [float(x) for x in effort]
    return set_stamp(m, ns)


class Recorder:
    """What the controller publishes, with arrival times (time.monotonic())."""

    def __init__(self, peer):
        self.peer = peer
        self.efforts: list[tuple[float, list[float]]] = []
        self.desired: list[JointState] = []
        self.ext: list[tuple[float, JointState]] = []
        self.wrenches: list[tuple[float, WrenchStamped]] = []
        self.subs = [
            peer.node.create_subscription(
                Float64MultiArray, "/joint_effort",
                lambda m: self.efforts.append((time.monotonic(), list(m.data))), DEEP_RELIABLE),
            peer.node.create_subscription(
                JointState, "/desired_joint_states", self.desired.append, DEEP_RELIABLE),
            peer.node.create_subscription(
                JointState, "/external_torque",
                lambda m: self.ext.append((time.monotonic(), m)), DEEP_RELIABLE),
        ]
        for arm in ("left", "right"):
            self.subs.append(peer.node.create_subscription(
                WrenchStamped, f"/{arm}_arm/reaction_wrench",
                lambda m: self.wrenches.append((time.monotonic(), m)), DEEP_RELIABLE))

    def wait_matched(self):
        self.peer.spin_until(lambda: all(s.get_publisher_count() > 0 for s in self.subs), 15.0,
                             "our readers to match the controller's writers")

    def check_all_finite(self):
        """Nothing non-finite, nothing beyond the URDF's effort limits, ever."""
        for _, e in self.efforts:
            assert len(e) == 6 and all_finite(e), e
            assert all(abs(x) <= EFFORT_LIMIT + 1e-9 for x in e), e
        for _, m in self.ext:
            assert list(m.name) == JOINTS and len(m.effort) == 6 and all_finite(m.effort), m
        for _, w in self.wrenches:
            f, t = w.wrench.force, w.wrench.torque
            assert all_finite([f.x, f.y, f.z, t.x, t.y, t.z]), w


def controller_peer(peer, recorder) -> object:
    """A joint_states publisher matched with the controller's subscription."""
    pub = peer.node.create_publisher(JointState, "/joint_states", 10)
    peer.spin_until(lambda: pub.get_subscription_count() > 0, 15.0,
                    "the controller's joint_states subscription to match")
    recorder.wait_matched()
    peer.spin_for(0.2)
    return pub


LAST_SENT = [0.0]  # time.monotonic() of the last publish of send_and_wait_answer


def send_and_wait_answer(peer, pub, msg, efforts, what: str, ignore=lambda e: False):
    """Publish one joint_states and spin until one more effort arrives (lockstep); returns it.

    The controller's subscription is best-effort: a message lost on the way gets no answer, so
    it is sent once more (a repeat of a message that did arrive would be answered with the
    last command, which the callers' comparisons would catch). Efforts for which `ignore` is
    true (a safe command still on its way) are not answers.
    """
    n = len(efforts)
    for attempt in range(2):
        LAST_SENT[0] = time.monotonic()
        pub.publish(msg)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            got = [e for _, e in efforts[n:] if not ignore(e)]
            if got:
                return got[0]
            peer.executor.spin_once(timeout_sec=0.002)
    pytest.fail(f"no joint_effort in answer to {what} (sent twice, 5 s each)")


def lockstep(peer, pub, names, pos, n: int, efforts, hook=None, ignore=lambda k, e: False,
             stamp=lambda k: T0_NS + k * STEP_NS):
    """n valid joint_states (the pose, stamps stamp(k), by default T0 + k STEP) in lockstep;
    hook(k, ns, answers) after each; efforts with ignore(k, e) are not answers to message k.
    Returns the answers."""
    answers: list[list[float]] = []
    for k in range(n):
        ns = stamp(k)
        answers.append(send_and_wait_answer(peer, pub, joint_state(names, pos, ns=ns), efforts,
                                            f"valid joint_states #{k}",
                                            lambda e, k=k: ignore(k, e)))
        if k == 0:
            # A stream may start while the controller is stale (after the previous run), and
            # a tick's safe command may then come after this message went out and be taken for
            # its answer. Once the controller has the message it is fresh and sends nothing
            # more until the next one (state_timeout is longer than this wait): the answer is
            # the last effort after the send.
            peer.spin_for(0.1)
            answers[0] = [e for t, e in efforts
                          if t >= LAST_SENT[0] and not ignore(0, e)][-1]
        if hook is not None:
            hook(k, ns, answers)
    return answers


# --------------------------------------------------------------------------
# a. a malformed joint_states stream mixed with valid ones


T0_NS = 1000 * NS
STEP_NS = 4_000_000  # 250 Hz of stamps


def malformed_messages(names, pos, k_ns: int, last_ns: int):
    """(kind, message, log needle) for every way a joint_states can be wrong, in the order sent.

    Stamps are new (between the last valid one and the next) unless the stamp is the fault, so
    that only the content can make the controller refuse the message; the positions of the
    faulty messages are far from the valid ones, so that any of them taken would show.
    """
    far = [p + 0.3 for p in pos]
    i_l1 = names.index("left_joint_1")
    i_r3 = names.index("right_joint_3")

    def with_(position=None, velocity=(), effort=(), names_=None, ns=k_ns):
        return joint_state(names_ if names_ is not None else names,
                           position if position is not None else far, velocity, effort, ns)

    nan_pos = list(far)
    nan_pos[i_l1] = math.nan
    inf_pos = list(far)
    inf_pos[i_r3] = math.inf
    vel_inf = [0.0] * len(names)
    vel_inf[i_l1] = -math.inf
    eff_nan = [0.0] * len(names)
    eff_nan[i_r3] = math.nan
    missing = [n for n in names if n != "right_joint_3"]
    dup = list(names)
    dup[names.index(OTHER)] = "left_joint_2"
    return [
        ("NaN position", with_(position=nan_pos),
         "position of joint 'left_joint_1' is not finite (NaN)"),
        # One warning class with the NaN position (rate-limited together): refused all the same,
        # as the comparison of the answers shows.
        ("inf position", with_(position=inf_pos), None),
        ("-inf velocity", with_(velocity=vel_inf),
         "velocity of joint 'left_joint_1' is not finite (-inf)"),
        ("NaN effort", with_(effort=eff_nan),
         "effort of joint 'right_joint_3' is not finite (NaN)"),
        ("short position", with_(position=far[:-1]),
         f"position has {len(names) - 1} values for {len(names)} names"),
        ("long velocity", with_(velocity=[0.0] * (len(names) + 1)),
         f"velocity has {len(names) + 1} values for {len(names)} names"),
        ("short effort", with_(effort=[0.0] * 2),
         f"effort has 2 values for {len(names)} names"),
        ("missing joint", joint_state(missing, [far[names.index(n)] for n in missing], ns=k_ns),
         "joint 'right_joint_3' of the model is missing"),
        # One warning class with the missing joint.
        ("unknown joints only", joint_state([OTHER, "other_robot_joint_2"], [0.1, 0.2], ns=k_ns),
         None),
        ("duplicate name", with_(names_=dup),
         "joint 'left_joint_2' appears more than once"),
        ("empty message", joint_state([], [], ns=k_ns), "empty message (no joint names)"),
        ("old stamp", with_(ns=last_ns - 100 * STEP_NS), "is before the previous"),
        # Answered with the last command, state untouched (a source re-announcing its state).
        ("repeated stamp", with_(ns=last_ns), None),
    ]


def run_valid_stream(peer, pub, rec, names, pos, n: int, malformed: bool):
    """n valid messages in lockstep; with `malformed`, after each of them from the 5th on one
    faulty message (the kinds in turn). Returns (efforts answering the valid ones, kinds sent).
    """
    kinds: list[str] = []
    base = len(rec.efforts)

    def send_faulty(k, ns, answers):
        if not malformed or k < 5:
            return
        bad = malformed_messages(names, pos, ns + STEP_NS // 2, ns)
        kind, msg, _ = bad[(k - 5) % len(bad)]
        kinds.append(kind)
        if kind == "repeated stamp":
            again = send_and_wait_answer(peer, pub, msg, rec.efforts, kind)
            # The last command again, to the bit; nothing recomputed.
            assert again == answers[-1], (again, answers[-1])
        else:
            pub.publish(msg)

    answers = lockstep(peer, pub, names, pos, n, rec.efforts, send_faulty)
    peer.spin_for(0.3)  # anything late would show in the count
    n_repeats = kinds.count("repeated stamp")
    assert len(rec.efforts) - base == n + n_repeats, (len(rec.efforts) - base, n, n_repeats)
    return answers, kinds


def test_malformed_joint_states_change_nothing(spawn_rust, peer):
    """Every kind of malformed joint_states, mixed into a valid stream: refused whole.

    The same valid stream is sent twice, in lockstep (one message, then its answer): once
    clean, then after ~/reset with a faulty message after every valid one. The answers to the
    valid messages must be the same to the last bit (a refused message leaves the state
    untouched), the first one the model's gravity at the pose (the reference starts at the
    measurement), nothing non-finite ever published, and every kind of fault named in a
    warning, rate-limited. state_timeout is raised to its maximum, 10 s: this test is about
    content, and a stall of rclpy on a loaded machine must not make the input stale
    (test_stale_input_* is about that; a clean-clone CI run saw the ~/reset call between the two
    streams take 3.3 s, the controller go stale at 2 s and one safe command counted as an
    answer).
    """
    gravity = model_gravity(HOME)
    logs = peer.collect(Log, "/rosout", ROSOUT_QOS)
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, "--ros-args", "-p", "state_timeout:=10.0")
    rec = Recorder(peer)
    pub = controller_peer(peer, rec)

    # The model's joints shuffled, plus a joint of another robot the controller must ignore.
    names = JOINTS + [OTHER]
    random.Random(11).shuffle(names)
    pos = [dict(zip(JOINTS, HOME), **{OTHER: 0.3})[n] for n in names]

    n = 70
    clean, _ = run_valid_stream(peer, pub, rec, names, pos, n, malformed=False)
    desired_clean = [stamp_ns(d.header.stamp) for d in rec.desired]
    ext_clean = {stamp_ns(m.header.stamp): list(m.effort) for _, m in rec.ext}
    assert desired_clean == [T0_NS + k * STEP_NS for k in range(n)], desired_clean[:5]
    # At the first message the observer and the reference start at the measurement: the
    # command is the model's gravity torque there.
    assert clean[0] == pytest.approx(gravity, abs=1e-9), (clean[0], gravity)
    assert ext_clean, "no external_torque in the clean run"

    r = peer.call(Trigger, f"/{CTL}/reset", Trigger.Request())
    assert r.success, r
    wait_for_log(ctl, "reset: observers and reference start again", peer=peer)
    n_desired, n_ext = len(rec.desired), len(rec.ext)

    t_mixed = time.monotonic()
    mixed, kinds = run_valid_stream(peer, pub, rec, names, pos, n, malformed=True)
    t_mixed = time.monotonic() - t_mixed
    assert len(set(kinds)) == 13, kinds
    assert mixed == clean, next((k, a, b) for k, (a, b) in enumerate(zip(mixed, clean)) if a != b)
    assert [stamp_ns(d.header.stamp) for d in rec.desired[n_desired:]] == desired_clean
    ext_mixed = {stamp_ns(m.header.stamp): list(m.effort) for _, m in rec.ext[n_ext:]}
    assert ext_mixed == ext_clean
    rec.check_all_finite()
    valid_stamps = set(desired_clean)
    for _, w in rec.wrenches:
        assert stamp_ns(w.header.stamp) in valid_stamps, w.header.stamp
        # withheld while the observer warms up (warmup_s = 0.1 s of stamp time)
        assert stamp_ns(w.header.stamp) >= T0_NS + 100_000_000, w.header.stamp
    assert len(rec.wrenches) >= 2 * (n - 26), len(rec.wrenches)

    # Alive, and every class of fault named; rate-limited: at most one line per class and 2 s
    # (10 classes; each of the 12 kinds refused was sent 5 times).
    assert ctl.running()
    err = ctl.stderr()
    for _, _, needle in malformed_messages(names, pos, 0, 0):
        if needle is not None:
            assert needle in err, (needle, err[-3000:])
    refused = [ln for ln in err.splitlines() if "joint_states refused" in ln]
    assert len(refused) <= 10 * (1 + int(t_mixed / 2.0)), (t_mixed, "\n".join(refused))
    assert all("[WARN]" in ln for ln in refused), refused
    # The same warnings reach /rosout, at WARN, from the controller.
    peer.spin_until(lambda: any(m.name == CTL and m.level == Log.WARN
                                and "is not finite (NaN)" in m.msg for m in logs),
                    10.0, "the warning on /rosout")


# --------------------------------------------------------------------------
# b. stale input: the safe command, the wrench withheld, resume without a jump


N_STALE = 100  # valid messages per run (0.4 s of stamps)
K_STOP = 60  # the silence comes after this one (0.24 s of stamps)
SILENCE_S = 0.4


SILENCE_NS = int(SILENCE_S * NS)


def stale_stamp(live: bool):
    """Stamps of the stale runs: T0 + k STEP; a live source's clock runs on through the
    silence (SILENCE_S more after message K_STOP), a paused source's does not."""
    return lambda k: T0_NS + k * STEP_NS + (SILENCE_NS if live and k > K_STOP else 0)


def stale_run(peer, pub, names, pos, rec, silence: bool, ignore, live: bool = False):
    """The lockstep stream; with `silence`, nothing for SILENCE_S after message K_STOP, then
    the stream goes on (stamps: stale_stamp(live)). Returns (answers, wall time of the last
    message before the silence, wall time of the first after it)."""
    times = {}

    def hook(k, ns, answers):
        if k == 0:
            times["first_sent"] = LAST_SENT[0]
        if silence and k == K_STOP:
            times["sent"] = LAST_SENT[0]  # the controller took it after this
            times["stop"] = time.monotonic()
            times["stop_wall"] = time.time()
            peer.spin_for(SILENCE_S)
            times["resume"] = time.monotonic()
            times["resume_wall"] = time.time()
        if silence and k == K_STOP + 1:
            # The last tick's safe command may have come after this message went out, and been
            # taken for its answer: the answer is the last effort after the send (the
            # controller ticks no more once it has the message, and one writer keeps order).
            peer.spin_for(0.05)
            answers[-1] = [e for t, e in rec.efforts if t >= LAST_SENT[0]][-1]

    answers = lockstep(peer, pub, names, pos, N_STALE, rec.efforts, hook,
                       lambda k, e: silence and k > K_STOP + 1 and ignore(e), stale_stamp(live))
    peer.spin_for(0.2)
    stale_run.wall = (times.get("stop_wall"), times.get("resume_wall"))
    # Until the stream's first message the controller is still stale from the run before (a
    # reset does not end that; a measurement does): its safe ticks then are right.
    stale_run.first_sent = times.get("first_sent")
    return answers, times.get("sent"), times.get("stop"), times.get("resume")


def log_times(err: str, needle: str) -> list[float]:
    """Wall-clock times (the log's `[sec.nsec]`) of the stderr lines containing `needle`."""
    return [float(re.search(r"\[(\d+\.\d+)\]", ln).group(1))
            for ln in err.splitlines() if needle in ln]


def stale_setup(spawn_rust, peer, safe: str, *args: str):
    args = args + (() if safe == "gravity" else ("-p", "safe_command:=zero"))
    ctl = start_node(spawn_rust, peer, CTL_EXE, CTL, *(("--ros-args",) + args if args else ()))
    rec = Recorder(peer)
    pub = controller_peer(peer, rec)
    safe_value = model_gravity(HOME) if safe == "gravity" else [0.0] * 6

    def is_safe(e):
        return all(abs(x - s) <= 1e-9 for x, s in zip(e, safe_value))

    return ctl, rec, pub, is_safe


def reset_controller(peer, ctl):
    r = peer.call(Trigger, f"/{CTL}/reset", Trigger.Request())
    assert r.success, r
    wait_for_log(ctl, "reset: observers and reference start again", peer=peer)


@pytest.mark.parametrize("safe", ["gravity", "zero"])
def test_stale_input_gives_the_safe_command_then_resumes(spawn_rust, peer, safe):
    """joint_states stop for 0.4 s: after state_timeout (0.2 s here) the controller holds the safe
    command (`safe_command`: gravity compensation at the last position, or zero effort) every
    10 ms, publishes no wrench or external torque, and says so; when they come back control
    resumes and the estimate is withheld for warmup_s (0.1 s of stamp time).

    The same lockstep stream is sent without and (after ~/reset) with the silence. rclpy holds
    the arm still at the home pose while the reference rises: the arm is blocked, ψ̂ grows
    (0.5 N m of τ̂_ext at the stop). The stamps go on where they stopped (a paused source: the
    plant did not move and never applied the safe command), so the observers go on as if
    there had been no silence: the commands and the estimate after it are those of the run
    without it, to the bit. The live source, whose clock ran on, is
    test_stale_input_from_a_live_source_ramps_from_the_safe_command. All of it is
    deterministic (fixed stamps, the same inputs), whatever the load.
    """
    # state_timeout 0.2 s, not the default 50 ms: a stall of rclpy inside the lockstep stream
    # on a loaded machine must not make the input stale there (a tick's safe command could be
    # taken for an answer); the silence (0.4 s) is twice that.
    ctl, rec, pub, is_safe = stale_setup(spawn_rust, peer, safe, "-p", "state_timeout:=0.2")
    names, pos = JOINTS, HOME
    clean, _, _, _ = stale_run(peer, pub, names, pos, rec, False, is_safe)
    ext_clean = {stamp_ns(m.header.stamp): list(m.effort) for _, m in rec.ext}
    reset_controller(peer, ctl)
    n_eff, n_ext, n_w = len(rec.efforts), len(rec.ext), len(rec.wrenches)
    answers, t_sent, t_stop, t_resume = stale_run(peer, pub, names, pos, rec, True, is_safe)
    rec.check_all_finite()
    stamps = [T0_NS + k * STEP_NS for k in range(N_STALE)]

    # Before the silence: the same commands, and never the safe one.
    assert answers[:K_STOP + 1] == clean[:K_STOP + 1]
    # From the stream's first message on (before it the controller is rightly still stale from
    # the first run; one tick may cross that message, as lockstep() says).
    before = [(t, e) for t, e in rec.efforts[n_eff:] if stale_run.first_sent <= t <= t_stop]
    assert not any(is_safe(e) for _, e in before[1:]), "a safe command while the input was fresh"

    # The silence: the safe command, exactly, from state_timeout after the last message on,
    # every 10 ms.
    silence = [(t, e) for t, e in rec.efforts[n_eff:] if t_stop < t <= t_resume]
    first_safe = next((t for t, e in silence if is_safe(e)), None)
    assert first_safe is not None, silence[-3:]
    # (not sooner than the timeout after the last message; how much later is the supervisor's,
    # with time given explicitly: supervise.rs)
    assert t_sent + 0.2 <= first_safe < t_resume, (first_safe - t_sent, t_stop)
    held = [e for t, e in silence if t >= first_safe]
    assert len(held) >= 8 and all(is_safe(e) for e in held), (len(held), held[:3])

    # The estimate: withheld from the silence until warmup_s after the first message after it,
    # then published again, the clean run's to the bit.
    est = [(stamp_ns(m.header.stamp), list(m.effort)) for _, m in rec.ext[n_ext:]]
    est_stamps = [s for s, _ in est] + [stamp_ns(w.header.stamp) for _, w in rec.wrenches[n_w:]]
    resume_ns = stamps[K_STOP + 1]
    assert any(s <= stamps[K_STOP] for s in est_stamps), "no estimate before the silence"
    assert not [s for s in est_stamps if stamps[K_STOP] < s < resume_ns + 100_000_000]
    after = [(s, e) for s, e in est if s >= resume_ns + 100_000_000]
    assert len(after) >= 5, "no estimate after the resume"
    for s, e in after:
        assert e == ext_clean[s], (s, e, ext_clean[s])
    assert not [t for t, _ in rec.wrenches[n_w:] if t_stop + 0.1 < t < t_resume]

    # Control resumed where it stopped: every message after the silence answered with the
    # clean run's command, to the bit, from the first on (no jump, no transient).
    assert max(abs(x) for x in ext_clean[stamps[K_STOP]]) > 0.4, ext_clean[stamps[K_STOP]]
    assert answers[K_STOP + 1:] == clean[K_STOP + 1:], next(
        (k, a, b) for k, (a, b) in enumerate(zip(answers, clean)) if a != b)

    what = "gravity compensation" if safe == "gravity" else "zero effort"
    err = wait_for_log(ctl, f"no valid joint_states for 200 ms: holding the safe command ({what})")
    # The silence made the input stale once, and it came back after it. (Whether a stall of a
    # loaded machine also made it stale inside the stream does not matter to the comparison:
    # a paused source resumes with the same commands either way.)
    peer.spin_for(0.2)
    err = ctl.stderr()
    stop_wall, resume_wall = stale_run.wall
    stale_at = log_times(err, "no valid joint_states for")
    back_at = log_times(err, "joint_states are back: control resumes")
    assert [t for t in stale_at if stop_wall < t < resume_wall], (stale_at, stop_wall, resume_wall)
    assert [t for t in back_at if t > resume_wall], (back_at, resume_wall)


def control_params_with(tmp_path, **values) -> Path:
    doc = yaml.safe_load((ROOT / "params" / "control.yaml").read_text())
    doc["control"].update(values)
    f = tmp_path / "control_changed.yaml"
    f.write_text(yaml.safe_dump(doc))
    return f


def max_step(cmds) -> float:
    return max(abs(a - b) for c0, c1 in zip(cmds, cmds[1:]) for a, b in zip(c0, c1))


def test_stale_input_from_a_live_source_ramps_from_the_safe_command(spawn_rust, peer, tmp_path):
    """The silence of test_stale_input_gives_the_safe_command_then_resumes, from a source whose
    clock ran on (the stamps jump by the 0.4 s of the silence): the plant ran on the held
    gravity command, so the observers restart from the measurement (ψ̂ kept) and the command
    ramps from the held one to the control law's over resume_ramp_s (0.05 s, 12 messages).
    The first answer after the silence is the held command to the bit; from there no step is
    larger than an eighth of the jump the same restart makes without the ramp
    (resume_ramp_s: 0), and after the ramp the control law's command is what comes."""
    no_ramp = control_params_with(tmp_path, resume_ramp_s=0.0)
    runs = {}
    # state_timeout 0.2 s (the silence is 0.4 s): a stall of rclpy inside the lockstep stream
    # on a loaded machine must not make the input stale there, where a tick's safe command
    # could be taken for an answer.
    timeout = ("-p", "state_timeout:=0.2")
    for name, args in (("ramp", timeout),
                       ("no ramp", timeout + ("-p", f"control_params_file:={no_ramp}"))):
        ctl, rec, pub, is_safe = stale_setup(spawn_rust, peer, "gravity", *args)
        answers, _, _, _ = stale_run(peer, pub, JOINTS, HOME, rec, True, is_safe, live=True)
        rec.check_all_finite()
        assert "joint_states are back: control resumes" in ctl.stderr()
        runs[name] = answers
        ctl.stop()
    held = model_gravity(HOME)
    ramp, jump = runs["ramp"][K_STOP + 1:], runs["no ramp"][K_STOP + 1:]
    # Both the same before the silence.
    assert runs["ramp"][:K_STOP + 1] == runs["no ramp"][:K_STOP + 1]
    jump0 = max(abs(a - b) for a, b in zip(jump[0], held))
    assert jump0 > 1.0, (jump[0], held)
    assert ramp[0] == pytest.approx(held, abs=1e-9), (ramp[0], held)
    step = max_step(ramp)
    assert step <= jump0 / 8, (step, jump0)
    # After the ramp the law alone: both runs saturate against the blocked arm the same way.
    n_ramp = int(0.05 / (STEP_NS / NS))
    # After the ramp the control law is in command again, pushing on the blocked arm: as far
    # from the held command as half the jump the restart without the ramp made. (The two runs do
    # not converge to each other: the blocked arm does not answer, so ψ̂ keeps the difference
    # of the commands it saw; the closed loop on a real plant is tests/control_resume.rs.)
    after = max(abs(a - b) for a, b in zip(ramp[n_ramp], held))
    print(f"held -> first {max(abs(a - b) for a, b in zip(ramp[0], held)):.2e}, max step "
          f"{step:.3f} N m; without the ramp a jump of {jump0:.3f} N m; {after:.3f} N m "
          f"from the held command at the end of the ramp")
    assert after >= jump0 / 2, (after, jump0)


# --------------------------------------------------------------------------
# c, d. restarts: SIGKILL one of the two real nodes mid-run, start it again


class Arrivals:
    """Messages of one topic with arrival times."""

    def __init__(self, peer, cls, topic, qos=DEEP_BEST_EFFORT):
        self.msgs: list[tuple[float, object]] = []
        self.sub = peer.node.create_subscription(
            cls, topic, lambda m: self.msgs.append((time.monotonic(), m)), qos)

    def since(self, t0: float):
        return [m for t, m in self.msgs if t > t0]


def tracking(truth, desired):
    """[(stamp s, worst |q - q_d| rad)] over the stamps both have."""
    by_stamp = {stamp_ns(d.header.stamp): d for d in desired}
    out = []
    for m in truth:
        d = by_stamp.get(stamp_ns(m.header.stamp))
        if d is not None:
            out.append((secs(m.header.stamp),
                        max(abs(q - qd) for q, qd in zip(m.position, d.position))))
    return out


def wait_sim_time(peer, arrivals, t_after: float, sim_s: float, what: str, timeout=20.0):
    peer.spin_until(lambda: any(secs(m.header.stamp) >= sim_s for m in arrivals.since(t_after)),
                    timeout, what)


# Noise off (tight tracking checks); 250 Hz keeps rclpy's single-threaded executor up with the
# topics it records (at 1 kHz it falls behind, and arrival times stop meaning anything).
SIM_ARGS = ("--ros-args", "-p", "noise:=false", "-p", "rate_hz:=250.0")


def test_sim_killed_and_restarted_the_controller_closes_the_loop_again(start_nodes, spawn_rust,
                                                                        peer):
    """SIGKILL the simulator 0.6 s into the closed loop: the controller holds the safe command
    (the same one, finite) while it is gone; a new simulator (t = 0 again, at the home pose)
    is taken as a restarted source, and the loop closes again by itself: the controller
    answers, the simulator applies its commands, the wrench comes back after warmup_s, and the
    tracking is as good as before the kill."""
    gravity = model_gravity(HOME)
    rec = Recorder(peer)
    truth = Arrivals(peer, JointState, "/sim/true_joint_states")
    desired = Arrivals(peer, JointState, "/desired_joint_states")
    ctl, sim = start_nodes(sim_args=SIM_ARGS)
    wait_sim_time(peer, desired, 0.0, 0.6, "0.6 s of the closed loop")
    before = tracking([m for _, m in truth.msgs], [m for _, m in desired.msgs])
    assert len(before) >= 50 and max(e for _, e in before) < 1e-3, before[-3:]

    t_kill = time.monotonic()
    sim.proc.send_signal(signal.SIGKILL)
    assert sim.wait_exit(5.0) == -signal.SIGKILL
    peer.spin_for(0.6)
    t_restart = time.monotonic()
    # Gone: the safe command, every 10 ms, always the same.
    safe = [e for t, e in rec.efforts if t_kill + 0.3 < t < t_restart]
    assert len(safe) >= 10 and all(e == safe[0] for e in safe), safe[:3]
    assert all(abs(x - g) < 0.25 * abs(g) + 0.1 for x, g in zip(safe[0], gravity)), safe[0]
    assert not [w for t, w in rec.wrenches if t_kill + 0.3 < t < t_restart]

    sim2 = spawn_rust(SIM_EXE, *SIM_ARGS)
    wait_for_log(sim2, "ready on domain", timeout=15.0, peer=peer)
    # (rclpy may take a while to match the new simulator's writers: wait on what it sees of it)
    wait_sim_time(peer, truth, t_restart, 1.5, "1.5 s of the loop closed again")
    peer.spin_for(0.2)
    rec.check_all_finite()
    assert ctl.running() and sim2.running()

    # Closed again: the controller follows the new simulator's clock, its commands are applied
    # (the simulator's applied effort is the controller's command, not zero), the tracking is
    # as before, and the wrench comes back once the estimate is valid.
    new_truth = truth.since(t_restart)
    new_desired = desired.since(t_restart)
    assert min(secs(d.header.stamp) for d in new_desired) < 0.5, "the new clock not followed"
    after = tracking(new_truth, new_desired)
    assert len(after) >= 100, len(after)
    assert max(e for _, e in after) < 1e-3, max(after, key=lambda x: x[1])
    applied = [list(m.effort) for m in new_truth if secs(m.header.stamp) > 0.5]
    assert applied and all(0.5 < e[0] < 3.0 and 0.5 < e[3] < 3.0 for e in applied), applied[:3]
    answers = [e for t, e in rec.efforts if t > t_restart]
    assert len(answers) >= 200 and len({tuple(e) for e in answers}) >= 100
    wrenches = [w for t, w in rec.wrenches if t > t_restart]
    new_stamps = {stamp_ns(d.header.stamp) for d in new_desired}
    late = [w for w in wrenches if stamp_ns(w.header.stamp) in new_stamps]
    assert len(late) >= 100, len(late)
    assert all(secs(w.header.stamp) >= 0.1 - 1e-9 for w in late)


def sim_params_with_friction(tmp_path, viscous: float) -> Path:
    doc = yaml.safe_load((ROOT / "params" / "sim.yaml").read_text())
    doc["sim"]["friction"]["viscous"] = viscous
    f = tmp_path / "sim_friction.yaml"
    f.write_text(yaml.safe_dump(doc))
    return f


def test_controller_killed_the_sim_falls_to_zero_effort_then_resumes(start_nodes, spawn_rust,
                                                                      peer, tmp_path):
    """SIGKILL the controller 0.6 s into the closed loop: the simulator holds its last command
    for command_timeout (0.1 s), then applies exactly zero (the arms fall, the state stays
    finite), and says so; a new controller closes the loop again: its commands are applied and
    it brings the fallen arms back onto its reference.

    With viscous joint friction (0.1 N m s/rad) the fallen arms have swung out when the new
    controller takes them, however long it takes to start. Frictionless arms keep swinging,
    chaotically, at speeds that depend on when the new process comes up (wall-clock luck): that
    a controller catches arms moving at given speeds because its observers start at the
    measured velocity is shown with the speeds set, in
    crates/smcspo-core/tests/control_resume.rs::a_controller_started_on_a_swinging_arm_catches_it.
    At 1 kHz rclpy's executor falls behind the topics it records, so what happened when is
    read from the stamps (sim time), not from arrival times."""
    viscous = 0.1
    states = Arrivals(peer, JointState, "/joint_states")
    truth = Arrivals(peer, JointState, "/sim/true_joint_states")
    desired = Arrivals(peer, JointState, "/desired_joint_states", DEEP_RELIABLE)
    friction = sim_params_with_friction(tmp_path, viscous)
    ctl, sim = start_nodes(sim_args=("--ros-args", "-p", "noise:=false",
                                     "-p", f"sim_params_file:={friction}"))
    wait_sim_time(peer, desired, 0.0, 0.6, "0.6 s of the closed loop")
    t_kill_wall = time.time()
    ctl.proc.send_signal(signal.SIGKILL)
    assert ctl.wait_exit(5.0) == -signal.SIGKILL
    err = wait_for_log(sim, "no effort command for 100 ms: applying zero effort", peer=peer)
    # The last command's state: once rclpy has taken every desired state the dead controller
    # sent (reliable, so none is lost; rclpy may be behind on a loaded machine).
    def quiet():
        return desired.msgs and time.monotonic() - desired.msgs[-1][0] > 0.5
    peer.spin_until(quiet, 20.0, "the last desired states of the killed controller")
    t_last = max(secs(d.header.stamp) for _, d in desired.msgs)
    peer.spin_until(lambda: states.msgs and secs(states.msgs[-1][1].header.stamp) > t_last + 0.6,
                    20.0, "0.6 s of the simulator alone")

    # Zero effort soon after the kill (the log's wall clock): command_timeout after the last
    # command, which came before the kill (how long before is not known here: the exact hold
    # is test_sim_refuses_bad_effort_commands_holds_the_last_then_zero's).
    t_zero_wall = log_times(err, "no effort command for 100 ms")[0]
    assert t_zero_wall > t_kill_wall, t_zero_wall - t_kill_wall
    # The applied effort after the last command: that command, held, then zero, nothing else.
    post = [m for _, m in states.msgs if secs(m.header.stamp) > t_last + 0.0025]
    applied = [list(m.effort) for m in post]
    runs = [e for i, e in enumerate(applied) if i == 0 or e != applied[i - 1]]
    assert len(runs) in (2, 3) and runs[-1] == [0.0] * 6, runs[:4]
    assert any(x != 0.0 for x in runs[-2]), runs
    first_zero = next(secs(m.header.stamp) for m in post if list(m.effort) == [0.0] * 6)
    assert 0.0 < first_zero - t_last <= 0.11, first_zero - t_last
    # The arms fall, finite.
    for m in post:
        assert all_finite(m.position) and all_finite(m.velocity) and all_finite(m.effort), m
    assert max(abs(a - b) for a, b in zip(post[-1].position, post[0].position)) > 0.1

    peer.spin_for(0.2)
    ctl2 = start_node(spawn_rust, peer, CTL_EXE, CTL)
    t_gap = secs(states.msgs[-1][1].header.stamp)

    def new_tracking():
        return tracking([m for _, m in truth.msgs],
                        [d for _, d in desired.msgs if secs(d.header.stamp) > t_gap])

    def settled():
        # 0.3 s of stamps in a row within 1 mrad of the reference
        tr = new_tracking()
        tail = [e for t, e in tr if tr and t >= tr[-1][0] - 0.3]
        return len(tail) >= 150 and max(tail) < 1e-3

    # The arms come back at about 1 rad/s (the sliding mode's reaching phase): up to a few s.
    deadline = time.monotonic() + 20.0
    while not settled():  # checked every 0.2 s: it reads every message so far
        assert time.monotonic() < deadline, ("arms not back on the reference", new_tracking()[-1:])
        peer.spin_for(0.2)
    wait_for_log(sim, "effort commands are back", peer=peer)
    assert ctl2.running() and sim.running()
    new = new_tracking()
    assert new[0][1] > 0.3, new[0]  # the arms had fallen
    # From the first answer on, the error only shrinks (within 1 mrad over 10 ms).
    worst_rise = max(b[1] - a[1] for a, b in zip(new, new[10:]))
    assert worst_rise < 1e-3, worst_rise
    applied_new = [list(m.effort) for _, m in states.msgs
                   if secs(m.header.stamp) > new[0][0] + 0.01]
    assert all(any(x != 0.0 for x in e) for e in applied_new), "a zero effort in the new loop"
    for _, m in states.msgs:
        assert all_finite(m.position) and all_finite(m.effort), m
        assert all(abs(x) <= EFFORT_LIMIT + 1e-9 for x in m.effort), m


# --------------------------------------------------------------------------
# e. the simulator refuses bad effort commands


def test_sim_refuses_bad_effort_commands_holds_the_last_then_zero(spawn_rust, peer):
    """rclpy plays the controller: a valid command, then only commands of the wrong length or
    with NaN/inf, then a valid one again. The simulator applies exactly the valid ones: the
    first held while only bad ones come, for command_timeout (0.1 s) after it arrived, then
    zero; never any part of a bad one. It names both kinds of fault, rate-limited."""
    sim = start_node(spawn_rust, peer, SIM_EXE, SIM, *SIM_ARGS)
    states = Arrivals(peer, JointState, "/joint_states")
    pub = peer.node.create_publisher(Float64MultiArray, "/joint_effort", 10)
    peer.spin_until(lambda: pub.get_subscription_count() > 0 and states.sub.get_publisher_count(),
                    15.0, "the simulator's joint_effort subscription and joint_states writer")
    peer.spin_until(lambda: len(states.msgs) >= 5, 15.0, "the simulator's initial state")
    v = [0.5, 0.4, 0.3, -0.5, -0.4, -0.3]
    w = [1.5, 1.2, 0.25, 1.5, 1.2, 0.25]
    bad = [
        ([2.0] * 5, "effort command has 5 values, expected 6 (the `joints` order)"),
        ([2.0, math.nan, 2.0, 2.0, 2.0, 2.0], "effort for joint 'left_joint_2' is not finite (NaN)"),
        ([2.0] * 7, None),
        ([2.0, 2.0, 2.0, 2.0, math.inf, 2.0], None),
        ([], None),
        ([-math.inf, 2.0, 2.0, 2.0, 2.0, 2.0], None),
    ]

    def send(data, seconds, rate=100.0):
        msg = Float64MultiArray(data=data)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(msg)
            peer.spin_for(1.0 / rate)
        return time.monotonic()

    send(v, 0.3)
    t_last_v = time.monotonic()
    t_last_v_wall = time.time()  # before: the simulator takes it after this
    pub.publish(Float64MultiArray(data=v))
    t_bad = time.monotonic()
    k = 0
    while time.monotonic() < t_bad + 0.4:
        pub.publish(Float64MultiArray(data=bad[k % len(bad)][0]))
        k += 1
        peer.spin_for(0.01)
    assert time.monotonic() - t_last_v > 0.3
    send(w, 0.3)
    peer.spin_for(0.2)

    applied = [list(m.effort) for _, m in states.msgs]
    for _, m in states.msgs:
        assert all_finite(m.position) and all_finite(m.velocity) and all_finite(m.effort), m
    runs = [e for i, e in enumerate(applied) if i == 0 or e != applied[i - 1]]
    zero = [0.0] * 6
    # Only the valid commands or zero, never any part of a bad one.
    assert all(e in (zero, v, w) for e in runs), runs
    # Zero before the first command; v; then, while only bad ones come, v held and then zero
    # (the last v was 0.4 s before w: longer than command_timeout); w; zero after the last w.
    # (A stall of rclpy of more than 0.1 s while it sends v or w would add a zero in between:
    # tolerated, it is the timeout doing its work.)
    assert runs[0] == zero and runs[-1] == zero, runs
    i_v, i_w = runs.index(v), runs.index(w)
    assert i_v < i_w and runs[i_w - 1] == zero and v not in runs[i_w:], runs
    # Zero no sooner than command_timeout after the last valid command (the log's wall clock:
    # it arrived at the simulator after we sent it). How soon after is the loop's, with time
    # given explicitly: supervise.rs::bad_commands_are_refused_and_the_last_held_then_zero.
    err = wait_for_log(sim, "no effort command for 100 ms: applying zero effort")
    assert [t for t in log_times(err, "no effort command for 100 ms")
            if t - t_last_v_wall >= 0.1], (log_times(err, "no effort command"), t_last_v_wall)
    assert "effort commands are back" in err
    for _, needle in bad:
        if needle is not None:
            assert f"joint_effort refused, holding the last valid command: {needle}" in err, err
    refused = [ln for ln in err.splitlines() if "joint_effort refused" in ln]
    assert 2 <= len(refused) <= 2 * 2, refused  # 2 kinds, 40 messages, one line each per 2 s
    assert sim.running()


# --------------------------------------------------------------------------
# f. start-up errors: exit 2, one line naming the file or parameter and the key, no panic


def bad_files(tmp: Path) -> dict[str, Path]:
    urdf_text = (ROOT / "urdf" / "dual_arm.urdf").read_text()
    files = {
        "broken.urdf": urdf_text[: len(urdf_text) // 2],
        "no_arms.urdf": '<robot name="x"><link name="a"/></robot>\n',
        "control_unknown.yaml": (ROOT / "params" / "control.yaml").read_text()
        .replace("  warmup_s:", "  warmup_ss:"),
        "control_bad.yaml": (ROOT / "params" / "control.yaml").read_text()
        .replace("lambda_d: 120.0", "lambda_d: -3.0"),
        "sim_unknown.yaml": (ROOT / "params" / "sim.yaml").read_text()
        .replace("  integrator:", "  integrater:"),
        "sim_bad.yaml": (ROOT / "params" / "sim.yaml").read_text()
        .replace("  dt: 0.001", "  dt: 0.5"),
        "ros_unknown.yaml": "smcspo_controller:\n  ros__parameters:\n    lamda_d: 150.0\n",
        "ros_range.yaml": "smcspo_controller:\n  ros__parameters:\n    lambda_d: 0.1\n",
        "ros_type.yaml": "dual_arm_sim:\n  ros__parameters:\n    rate_hz: fast\n",
    }
    out = {}
    for name, text in files.items():
        (tmp / name).write_text(text)
        out[name] = tmp / name
    for name, old, new in (("control_unknown.yaml", "warmup_s:", "warmup_ss:"),
                           ("control_bad.yaml", "lambda_d: 120.0", "lambda_d: -3.0"),
                           ("sim_unknown.yaml", "integrator:", "integrater:"),
                           ("sim_bad.yaml", "dt: 0.001", "dt: 0.5")):
        assert new in out[name].read_text(), (name, old)  # the edit took
    out["missing.urdf"] = tmp / "missing.urdf"
    out["missing.yaml"] = tmp / "missing.yaml"
    return out


WRONG_JOINTS = "[left_joint_1,left_joint_2,left_joint_3,right_joint_1,right_joint_2,wrist_joint]"
# (executable, arguments given the files, what the one line must name). The cases after the
# DDS participant exists (the URDF and joints ones) run twice: the participant's shutdown once
# raced with the error and added middleware lines.
STARTUP_ERRORS = {
    "ctl missing URDF": (CTL_EXE, lambda f: ["-p", f"robot_description_file:={f['missing.urdf']}"],
                         lambda f: ["parameter 'robot_description_file'", str(f["missing.urdf"]),
                                    "No such file"], 2),
    "sim missing URDF": (SIM_EXE, lambda f: ["-p", f"robot_description_file:={f['missing.urdf']}"],
                         lambda f: ["parameter 'robot_description_file'", str(f["missing.urdf"]),
                                    "No such file"], 2),
    "ctl broken URDF": (CTL_EXE, lambda f: ["-p", f"robot_description_file:={f['broken.urdf']}"],
                        lambda f: ["parameter 'robot_description_file'", str(f["broken.urdf"])], 2),
    "sim URDF without the arms": (SIM_EXE,
                                  lambda f: ["-p", f"robot_description_file:={f['no_arms.urdf']}"],
                                  lambda f: ["parameter 'robot_description_file'",
                                             str(f["no_arms.urdf"]), "left_ee"], 2),
    "ctl control file unknown key": (CTL_EXE,
                                     lambda f: ["-p", f"control_params_file:={f['control_unknown.yaml']}"],
                                     lambda f: [str(f["control_unknown.yaml"]), "warmup_ss"], 1),
    "ctl control file bad value": (CTL_EXE,
                                   lambda f: ["-p", f"control_params_file:={f['control_bad.yaml']}"],
                                   lambda f: [str(f["control_bad.yaml"]), "control.design.lambda_d"],
                                   1),
    "ctl control file missing": (CTL_EXE,
                                 lambda f: ["-p", f"control_params_file:={f['missing.yaml']}"],
                                 lambda f: [str(f["missing.yaml"])], 1),
    "sim sim file unknown key": (SIM_EXE,
                                 lambda f: ["-p", f"sim_params_file:={f['sim_unknown.yaml']}"],
                                 lambda f: [str(f["sim_unknown.yaml"]), "integrater"], 1),
    "sim sim file bad value": (SIM_EXE, lambda f: ["-p", f"sim_params_file:={f['sim_bad.yaml']}"],
                               lambda f: [str(f["sim_bad.yaml"]), "sim.dt"], 1),
    "ctl params file unknown key": (CTL_EXE,
                                    lambda f: ["--params-file", str(f["ros_unknown.yaml"])],
                                    lambda f: [str(f["ros_unknown.yaml"]), "lamda_d"], 1),
    "ctl params file out of range": (CTL_EXE,
                                     lambda f: ["--params-file", str(f["ros_range.yaml"])],
                                     lambda f: [str(f["ros_range.yaml"]), "lambda_d"], 1),
    "sim params file wrong type": (SIM_EXE, lambda f: ["--params-file", str(f["ros_type.yaml"])],
                                   lambda f: [str(f["ros_type.yaml"]), "rate_hz"], 1),
    "ctl params file missing": (CTL_EXE, lambda f: ["--params-file", str(f["missing.yaml"])],
                                lambda f: [str(f["missing.yaml"])], 1),
    "ctl joints not the URDF's": (CTL_EXE, lambda f: ["-p", f"joints:={WRONG_JOINTS}"],
                                  lambda f: ["parameter 'joints'", "wrist_joint"], 2),
    "sim joints not the URDF's": (SIM_EXE, lambda f: ["-p", "joints:=[left_joint_1]"],
                                  lambda f: ["parameter 'joints'", "left_joint_2"], 2),
}


@pytest.mark.parametrize("case", list(STARTUP_ERRORS))
def test_startup_error_is_one_line_naming_file_and_key(spawn_rust, tmp_path, case):
    exe, args, needles, runs = STARTUP_ERRORS[case]
    files = bad_files(tmp_path)
    for _ in range(runs):
        p = spawn_rust(exe, "--ros-args", *args(files))
        code = p.wait_exit(timeout=30)
        err = p.stderr()
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code == 2, (code, err)
        assert len(lines) == 1, err
        assert lines[0].startswith(f"{exe}: "), lines[0]
        for n in needles(files):
            assert n in lines[0], (n, lines[0])
        assert "panick" not in err and "backtrace" not in err.lower(), err
        assert p.stdout() == "", p.stdout()
