"""Cross-check of our rigid-body dynamics on real robot descriptions (example-robot-data)
against Pinocchio, including the moving joints that are on no arm's path.

Real URDFs carry moving joints that belong to no arm: gripper fingers (often a mimic pair), a
head, the other arm of a two-armed robot used as one arm. `smcspo model` LOCKS every such joint
that an arm carries: it is treated as fixed at one position and its links' inertia is merged into
the arm body that carries it. The position is the joint's `--locked name=value` override if
given, else 0 clamped into the joint's URDF limits (no clamping when the URDF gives no usable
range: continuous, or lower >= upper); a mimic joint follows its leader's locked value,
q = multiplier * q_leader + offset (URDF defaults 1 and 0), not clamped. The JSON output names
every locked joint and the exact value used in a top-level `"locked": {name: value}`.

The reference is Pinocchio's `buildReducedModel(model, joints_to_lock, q_reference)` of the
whole URDF (mimic tags ignored, every moving joint a joint of its own), locking every Pinocchio
joint that is on no arm's path (the support of the arm's tip frame), with q_reference holding the
values the JSON reports (joints hanging off the world part, such as Baxter's head_pan, cannot
affect an arm: they are locked at their default if the JSON does not list them). On the reduced
model the quantities are those of tests/python/test_pinocchio_crosscheck.py: crba (upper
triangle filled to symmetric), rnea with zero acceleration, computeGeneralizedGravity,
getFrameJacobian(LOCAL_WORLD_ALIGNED) of the tip link's BODY frame (linear rows first) and oMf.
Joints are matched by name, never by index.

What is checked, per robot:
- the JSON's `locked` set against the one computed here from the URDF XML alone: the moving
  joints on no arm's root-to-tip path whose parent link is carried by an arm (has an arm joint
  between it and the root) must all be listed; the only extra entries allowed are moving joints
  off every path hanging off the world part (fixed to the root). Each value must be the rule's
  value above (to 1e-12);
- M, g, h = C(q, v) v + g, J and the tip position at N_CONFIGS seeded random (q, v), positions
  uniform within the URDF limits (±π where there are none), velocities in ±2. The error of a
  quantity is ||ours − Pinocchio||_F / max(1, ||Pinocchio||_F) (the existing test's
  RTOL = ATOL = 1e-9, on the whole quantity) and must be <= TOL = 1e-9;
- one `--locked` override per robot that has lockable joints (a finger leader within its
  limits, and Tiago Pro's second head joint; a mimic follower must be reported at
  multiplier * leader + offset), the locked set and values checked as above, compared in the
  same way, and shown to matter: Pinocchio's quantities at the override differ from those at the
  default by far more than TOL.
The reference itself is checked without the binary: the Panda's reduced last body against a
hand sum of link7, link8, hand and finger inertias from the XML, and the locked sets against
the ones written down here per robot.

The URDFs are those of the PyPI package example-robot-data (pinned in tests/requirements.txt),
found through its installed file list. It is required: without it, or at another version, every
test fails with the reason; none skips. The binary is found by conftest.py
(`SMCSPO_BIN`, `$CARGO_TARGET_DIR/release/smcspo`, `target/release/smcspo`).
"""

import importlib.metadata
import json
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import pytest

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[2]

ERD_DIST = "example-robot-data"
ERD_VERSION = "6.0.0"
ERD_ROBOTS = "share/example-robot-data/robots/"

N_CONFIGS = 10
N_OVERRIDE_CONFIGS = 3
TOL = 1e-9
VALUE_TOL = 1e-12  # a reported locked value against the rule's value
MOVING = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class Robot:
    id: str
    urdf: str  # relative to the package's robots directory
    arms: str  # --arms value
    # The off-path moving joints carried by an arm, as read off the URDF by hand; the test
    # checks its own XML analysis against this (so that a changed URDF is noticed).
    carried: frozenset
    # Off-path moving joints hanging off the world part (allowed, not required, in `locked`).
    world: frozenset = frozenset()
    # --locked override for the override case (None: nothing to lock on this robot).
    override: dict = field(default=None, hash=False)


def _tiago_carried():
    grip = ["finger", "inner_finger_left", "fingertip_left", "inner_finger_right",
            "fingertip_right", "outer_finger_right"]
    names = ["head_1_joint", "head_2_joint"]
    names += [f"arm_right_{i}_joint" for i in range(1, 8)]
    names += [f"gripper_{side}_{g}_joint" for side in ("left", "right") for g in grip]
    return frozenset(names)


ROBOTS = [
    # Fingers: prismatic, panda_finger_joint2 mimics joint1 (multiplier and offset defaulted);
    # the tip is the TCP link, fixed 0.1034 m below the hand that carries the fingers.
    Robot("panda", "panda_description/urdf/panda.urdf", "arm:panda_hand_tcp",
          frozenset({"panda_finger_joint1", "panda_finger_joint2"}),
          override={"panda_finger_joint1": 0.03}),
    # Two arms, each with a prismatic mimic finger pair (multiplier -1, lower limit < 0 for the
    # follower); head_pan hangs off the torso, which is fixed to the world.
    Robot("baxter", "baxter_description/urdf/baxter.urdf",
          "left:left_gripper,right:right_gripper",
          frozenset({"l_gripper_l_finger_joint", "l_gripper_r_finger_joint",
                     "r_gripper_l_finger_joint", "r_gripper_r_finger_joint"}),
          world=frozenset({"head_pan"}),
          override={"l_gripper_l_finger_joint": 0.015}),
    # Nothing to lock: the baseline (already passes before locking exists).
    Robot("ur5", "ur_description/urdf/ur5_robot.urdf", "arm:tool0", frozenset()),
    # Nothing to lock; a massless tip link without <inertial>, joint limits of ±2π.
    Robot("xarm7", "xarm_description/urdf/xarm7.urdf", "arm:link_eef", frozenset()),
    # The gripper's revolute jaw hangs off the stator link, the tip (limits [-π/2, 0]).
    Robot("z1", "z1_description/urdf/z1.urdf", "arm:gripperStator",
          frozenset({"jointGripper"}), override={"jointGripper": -0.8}),
    # The revolute jaw hangs off gripper_link, next to the fixed tip gripper_frame_link.
    Robot("so101", "so_arm_description/urdf/so101.urdf", "arm:gripper_frame_link",
          frozenset({"gripper"}), override={"gripper": 1.2}),
    # Nothing to lock (its fingers are fixed joints, merged past the tip); continuous joints
    # and revolute joints whose limits exclude 0.
    Robot("kinova", "kinova_description/robots/kinova.urdf", "arm:j2s6s200_end_effector",
          frozenset()),
    # One arm of a mobile two-armed robot: the path starts with the prismatic torso lift; the
    # head (two joints in series), the whole right arm and both grippers (revolute, five mimic
    # followers each, two of them below another follower) are carried by the torso or the
    # left wrist; the wheels hang off the world part (the base).
    Robot("tiago_pro_left", "tiago_pro_description/robots/tiago_pro.urdf",
          "left:arm_left_tool_link", _tiago_carried(),
          world=frozenset({f"wheel_{s}_joint" for s in
                           ("front_right", "front_left", "rear_right", "rear_left")}),
          override={"gripper_left_finger_joint": 0.5, "head_2_joint": -0.5}),
]
IDS = [r.id for r in ROBOTS]
OVERRIDDEN = [r for r in ROBOTS if r.override]


# ---------------------------------------------------------------------------------------------
# Finding things


def robots_dir() -> Path:
    """The robots directory of the installed example-robot-data, from its file list."""
    try:
        dist = importlib.metadata.distribution(ERD_DIST)
    except importlib.metadata.PackageNotFoundError:
        pytest.fail(
            f"Python package {ERD_DIST} is not installed: install tests/requirements.txt "
            f"(`{ERD_DIST}=={ERD_VERSION}`) into the test venv"
        )
    if dist.version != ERD_VERSION:
        pytest.fail(
            f"{ERD_DIST} {dist.version} is installed; these tests were written against the "
            f"URDFs of {ERD_VERSION} (tests/requirements.txt)"
        )
    for f in dist.files or []:
        s = f.as_posix()
        i = s.find(ERD_ROBOTS)
        if i >= 0:
            d = Path(dist.locate_file(s[: i + len(ERD_ROBOTS)]))
            if d.is_dir():
                return d
    pytest.fail(f"{ERD_DIST} {dist.version} lists no file under '{ERD_ROBOTS}'")


@pytest.fixture(scope="session")
def robots() -> Path:
    return robots_dir()


def urdf_path(robots: Path, robot: Robot) -> Path:
    p = robots / robot.urdf
    assert p.is_file(), f"{robot.id}: {p} does not exist in {ERD_DIST}"
    return p


def arm_specs(arms: str):
    return [tuple(p.split(":")) for p in arms.split(",")]


def run_model(binary: Path, urdf: Path, arms: str, q=None, v=None, locked=None) -> dict:
    cmd = [str(binary), "model", "--urdf", str(urdf), "--arms", arms, "--json"]
    # repr() round-trips a double exactly; the CLI parses with Rust's correctly rounded parser.
    if q is not None:
        cmd += ["--q", ",".join(repr(float(x)) for x in q)]
    if v is not None:
        cmd += ["--v", ",".join(repr(float(x)) for x in v)]
    if locked:
        cmd += ["--locked", ",".join(f"{k}={float(x)!r}" for k, x in locked.items())]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr}"
    return json.loads(out.stdout)


def reported_locked(out: dict, robot_id: str) -> dict:
    assert "locked" in out, (
        f"{robot_id}: the JSON has no top-level 'locked' (keys: {sorted(out)}); it must map "
        "every locked joint to the value used"
    )
    locked = out["locked"]
    assert isinstance(locked, dict), f"{robot_id}: 'locked' is {type(locked).__name__}"
    for name, x in locked.items():
        assert isinstance(x, (int, float)) and np.isfinite(x), (
            f"{robot_id}: locked joint '{name}' has value {x!r}"
        )
    return {k: float(x) for k, x in locked.items()}


# ---------------------------------------------------------------------------------------------
# The URDF read as XML, independently of Pinocchio and of our loader


class UrdfTree:
    def __init__(self, path: Path):
        root = ET.parse(path).getroot()
        self.links = {l.get("name"): l for l in root.findall("link")}
        self.joints = {}
        self.joint_of_child = {}
        for j in root.findall("joint"):
            name, kind = j.get("name"), j.get("type")
            assert kind in MOVING + ("fixed",), f"{path.name}: joint '{name}' is {kind}"
            lim = j.find("limit")
            lower = float(lim.get("lower", 0.0)) if lim is not None else 0.0
            upper = float(lim.get("upper", 0.0)) if lim is not None else 0.0
            mim = j.find("mimic")
            self.joints[name] = {
                "name": name,
                "type": kind,
                "parent": j.find("parent").get("link"),
                "child": j.find("child").get("link"),
                "origin": j.find("origin"),
                "axis": j.find("axis"),
                # The usable range; None for continuous joints or lower >= upper.
                "range": (lower, upper) if kind != "continuous" and lower < upper else None,
                "mimic": None if mim is None else (
                    mim.get("joint"),
                    float(mim.get("multiplier", 1.0)),
                    float(mim.get("offset", 0.0)),
                ),
            }
            self.joint_of_child[j.find("child").get("link")] = name

    def moving(self):
        return [n for n, j in self.joints.items() if j["type"] in MOVING]

    def moving_above(self, link: str):
        """The moving joints between the root and `link`, root first."""
        out = []
        while link in self.joint_of_child:
            j = self.joints[self.joint_of_child[link]]
            if j["type"] in MOVING:
                out.append(j["name"])
            link = j["parent"]
        return out[::-1]

    def off_path(self, tips):
        """(carried, world): the moving joints on no tip's path, split by whether an arm joint
        is between their parent link and the root."""
        on = {n for t in tips for n in self.moving_above(t)}
        carried, world = set(), set()
        for n in self.moving():
            if n in on:
                continue
            above = self.moving_above(self.joints[n]["parent"])
            (carried if any(a in on for a in above) else world).add(n)
        return carried, world

    def lock_value(self, name: str, overrides: dict) -> float:
        """The rule's locked value: the override, else the mimic leader's value times the
        multiplier plus the offset (not clamped), else 0 clamped into the usable range."""
        j = self.joints[name]
        if name in overrides:
            return float(overrides[name])
        if j["mimic"] is not None:
            leader, mult, off = j["mimic"]
            return mult * self.lock_value(leader, overrides) + off
        return float(np.clip(0.0, *j["range"])) if j["range"] else 0.0


def rpy_matrix(rpy):
    r, p, y = rpy
    rx = np.array([[1, 0, 0], [0, np.cos(r), -np.sin(r)], [0, np.sin(r), np.cos(r)]])
    ry = np.array([[np.cos(p), 0, np.sin(p)], [0, 1, 0], [-np.sin(p), 0, np.cos(p)]])
    rz = np.array([[np.cos(y), -np.sin(y), 0], [np.sin(y), np.cos(y), 0], [0, 0, 1]])
    return rz @ ry @ rx


def origin_pose(elem):
    """(R, p) of an <origin> element (identity when absent)."""
    if elem is None:
        return np.eye(3), np.zeros(3)
    xyz = np.array([float(x) for x in elem.get("xyz", "0 0 0").split()])
    rpy = [float(x) for x in elem.get("rpy", "0 0 0").split()]
    return rpy_matrix(rpy), xyz


# ---------------------------------------------------------------------------------------------
# Pinocchio's reduced model


def set_joint(model, q, name: str, x: float, v=None, xdot=0.0):
    assert model.existJointName(name), f"Pinocchio has no joint named '{name}'"
    j = model.joints[model.getJointId(name)]
    assert j.nv == 1, f"joint '{name}' has nv = {j.nv}"
    if j.nq == 1:
        q[j.idx_q] = x
    elif j.nq == 2:  # continuous: (cos, sin)
        q[j.idx_q] = np.cos(x)
        q[j.idx_q + 1] = np.sin(x)
    else:
        raise AssertionError(f"joint '{name}' has nq = {j.nq}")
    if v is not None:
        v[j.idx_v] = xdot


class Reference:
    """Pinocchio's model of a URDF with every joint on no arm's path locked at `values`
    (by name), and its quantities at (q, v) given by joint name."""

    def __init__(self, urdf: Path, tips, values: dict):
        full = pin.buildModelFromUrdf(str(urdf))
        g = full.gravity.linear
        assert np.allclose(g, [0.0, 0.0, -9.81]), f"Pinocchio's gravity is {g}"
        self.tips = list(tips)
        on = set()
        for tip in self.tips:
            assert full.existFrame(tip, pin.BODY), f"Pinocchio has no link frame '{tip}'"
            on |= set(full.supports[full.frames[full.getFrameId(tip, pin.BODY)].parentJoint])
        self.lock_ids = [j for j in range(1, full.njoints) if j not in on]
        self.lock_names = {full.names[j] for j in self.lock_ids}
        missing = self.lock_names - set(values)
        assert not missing, f"no locked value for Pinocchio's joints {sorted(missing)}"
        q_ref = pin.neutral(full)
        for j in self.lock_ids:
            set_joint(full, q_ref, full.names[j], values[full.names[j]])
        self.full = full
        self.model = pin.buildReducedModel(full, self.lock_ids, q_ref)
        self.data = self.model.createData()

    def support_names(self, tip: str):
        m = self.model
        parent = m.frames[m.getFrameId(tip, pin.BODY)].parentJoint
        return [m.names[j] for j in m.supports[parent] if j != 0]

    def compute(self, q_by_name: dict, v_by_name: dict):
        m, d = self.model, self.data
        names = set(m.names[1:])
        assert names == set(q_by_name), (
            f"joint sets differ: Pinocchio's reduced model {sorted(names)} vs ours "
            f"{sorted(q_by_name)}"
        )
        q, v = pin.neutral(m), np.zeros(m.nv)
        for name, x in q_by_name.items():
            set_joint(m, q, name, x, v, v_by_name[name])
        mass = pin.crba(m, d, q).copy()
        mass = np.triu(mass) + np.triu(mass, 1).T
        grav = pin.computeGeneralizedGravity(m, d, q).copy()
        bias = pin.rnea(m, d, q, v, np.zeros(m.nv)).copy()
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        frames = {}
        for tip in self.tips:
            fid = m.getFrameId(tip, pin.BODY)
            jac = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED).copy()
            frames[tip] = (jac, d.oMf[fid].translation.copy())
        return mass, grav, bias, frames


def idx_v(model, name: str) -> int:
    return model.joints[model.getJointId(name)].idx_v


# ---------------------------------------------------------------------------------------------
# Comparison


JAC_ROWS = ["vx", "vy", "vz", "wx", "wy", "wz"]


def rel_error(ours, ref) -> float:
    return float(np.linalg.norm(ours - ref) / max(1.0, np.linalg.norm(ref)))


def close(ours, ref, what: str, case: str, rows, cols=None):
    """||ours − ref||_F / max(1, ||ref||_F) <= TOL, naming the worst entry on failure."""
    ours = np.asarray(ours, dtype=float)
    ref = np.asarray(ref, dtype=float)
    assert ours.shape == ref.shape, f"{case}: {what}: shape {ours.shape} vs Pinocchio {ref.shape}"
    err = rel_error(ours, ref)
    if err <= TOL:
        return
    k = np.unravel_index(int(np.argmax(np.abs(ours - ref))), ref.shape)
    entry = rows[k[0]] if ref.ndim == 1 else f"{rows[k[0]]} / {cols[k[1]]}"
    raise AssertionError(
        f"{case}: {what}: relative error {err:.3e} > {TOL:g}; worst entry [{entry}]: "
        f"ours {float(ours[k])!r}, Pinocchio {float(ref[k])!r}"
    )


def configurations(seed: int, tree: UrdfTree, joint_names, n: int):
    """Seeded random (q, v): positions uniform within the URDF range (±π where none), velocities
    uniform in ±2."""
    rng = np.random.default_rng(seed)
    ranges = [tree.joints[j]["range"] or (-np.pi, np.pi) for j in joint_names]
    for _ in range(n):
        q = np.array([rng.uniform(lo, hi) for lo, hi in ranges])
        v = rng.uniform(-2.0, 2.0, len(joint_names))
        yield q, v


def check_locked(robot: Robot, tree: UrdfTree, specs, locked: dict, overrides: dict, case: str):
    """The reported locked set and values against the URDF XML; returns the values to lock
    Pinocchio's off-path joints at (the reported ones, the rule's default for the rest)."""
    carried, world = tree.off_path([tip for _, tip in specs])
    assert carried == robot.carried and world == robot.world, (
        f"{robot.id}: the URDF's off-path joints changed: carried {sorted(carried)}, "
        f"world {sorted(world)}"
    )
    missing = carried - set(locked)
    extra = set(locked) - carried - world
    assert not missing, f"{case}: off-path joints carried by an arm not in 'locked': {sorted(missing)}"
    assert not extra, (
        f"{case}: 'locked' lists joints that are on an arm's path or not moving joints of the "
        f"URDF: {sorted(extra)}"
    )
    for name, x in locked.items():
        want = tree.lock_value(name, overrides)
        mim = tree.joints[name]["mimic"]
        how = (f"mimic of '{mim[0]}': {mim[1]!r} * leader + {mim[2]!r}" if mim and
               name not in overrides else "override" if name in overrides else
               f"0 clamped into {tree.joints[name]['range']}")
        assert abs(x - want) <= VALUE_TOL, (
            f"{case}: locked joint '{name}' reported at {x!r}, expected {want!r} ({how})"
        )
    values = {n: tree.lock_value(n, overrides) for n in carried | world}
    values.update(locked)
    return values


def compare(robot, binary, urdf, tree, specs, overrides, configs, case0):
    """Runs the binary at `configs` with `overrides`, checks against the reduced model; returns
    the Reference used and the per-config reference quantities."""
    first = run_model(binary, urdf, robot.arms, locked=overrides)
    assert [a["name"] for a in first["arms"]] == [s[0] for s in specs], f"{case0}: arms"
    locked = reported_locked(first, robot.id)
    values = check_locked(robot, tree, specs, locked, overrides, case0)
    ref = Reference(urdf, [tip for _, tip in specs], values)
    assert ref.lock_names == set(values), (
        f"{case0}: Pinocchio's off-path joints {sorted(ref.lock_names)} vs the URDF's "
        f"{sorted(values)}"
    )
    joint_names = [j for a in first["arms"] for j in a["joints"]]
    assert len(joint_names) == len(set(joint_names)) == ref.model.nv, (
        f"{case0}: our joints {joint_names} vs Pinocchio's reduced model {list(ref.model.names[1:])}"
    )
    results = []
    for k, (qs, vs) in enumerate(configs(joint_names)):
        case = f"{case0} config {k} q={qs.tolist()} v={vs.tolist()}"
        out = run_model(binary, urdf, robot.arms, qs, vs, locked=overrides)
        assert reported_locked(out, robot.id) == locked, f"{case}: 'locked' depends on (q, v)"
        q_by, v_by = dict(zip(joint_names, qs)), dict(zip(joint_names, vs))
        mass, grav, bias, frames = ref.compute(q_by, v_by)
        results.append((q_by, v_by, mass, grav, bias, frames))
        for arm, (name, tip) in zip(out["arms"], specs):
            names = arm["joints"]
            acase = f"{case} arm '{name}'"
            assert names == ref.support_names(tip), (
                f"{acase}: our joints {names} vs Pinocchio's support of '{tip}' "
                f"{ref.support_names(tip)}"
            )
            idx = [idx_v(ref.model, j) for j in names]
            others = [i for i in range(ref.model.nv) if i not in idx]
            name_of_v = {idx_v(ref.model, j): j for j in ref.model.names[1:]}
            other_names = [name_of_v[i] for i in others]
            jac, pos = frames[tip]
            close(arm["mass_matrix"], mass[np.ix_(idx, idx)], "mass matrix", acase, names, names)
            close(np.zeros((len(idx), len(others))), mass[np.ix_(idx, others)],
                  "Pinocchio's mass matrix between arms (should be zero)", acase, names,
                  other_names)
            close(arm["gravity"], grav[idx], "gravity", acase, names)
            close(arm["bias"], bias[idx], "bias", acase, names)
            close(arm["jacobian"], jac[:, idx], "jacobian", acase, JAC_ROWS, names)
            close(np.zeros((6, len(others))), jac[:, others],
                  "Pinocchio's Jacobian on the other arms' joints (should be zero)", acase,
                  JAC_ROWS, other_names)
            close(arm["ee_position"], pos, "ee_position", acase, ["x", "y", "z"])
            mm = np.asarray(arm["mass_matrix"])
            assert np.array_equal(mm, mm.T), f"{acase}: our mass matrix is not symmetric"
    assert len(results) > 0
    return ref, values, results


# ---------------------------------------------------------------------------------------------
# Tests


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_dynamics_match_reduced_pinocchio(binary, robots, robot):
    """Default locks: the locked set and values, then the dynamics at N_CONFIGS configs."""
    urdf = urdf_path(robots, robot)
    tree = UrdfTree(urdf)
    specs = arm_specs(robot.arms)
    seed = sum(map(ord, robot.id))
    compare(robot, binary, urdf, tree, specs, {},
            lambda names: configurations(seed, tree, names, N_CONFIGS), robot.id)


@pytest.mark.parametrize("robot", OVERRIDDEN, ids=[r.id for r in OVERRIDDEN])
def test_locked_override_moves_the_merged_inertia(binary, robots, robot):
    """`--locked` at a non-default value: the reported values follow it (mimic followers too)
    and the dynamics are those of Pinocchio's model locked there, which differ from the
    default's."""
    urdf = urdf_path(robots, robot)
    tree = UrdfTree(urdf)
    specs = arm_specs(robot.arms)
    for name, x in robot.override.items():
        j = tree.joints[name]
        assert name in robot.carried and j["mimic"] is None, f"{robot.id}: bad override {name}"
        assert j["range"][0] <= x <= j["range"][1], f"{robot.id}: {name}={x} out of {j['range']}"
        assert x != tree.lock_value(name, {}), f"{robot.id}: {name}={x} is the default"
    followers = {n for n, j in tree.joints.items()
                 if j["mimic"] is not None and j["mimic"][0] in robot.override}
    seed = sum(map(ord, robot.id)) + 1
    case = f"{robot.id} --locked {robot.override}"
    ref, values, results = compare(
        robot, binary, urdf, tree, specs, robot.override,
        lambda names: configurations(seed, tree, names, N_OVERRIDE_CONFIGS), case)
    for n in followers:
        leader, mult, off = tree.joints[n]["mimic"]
        want = mult * robot.override[leader] + off
        assert abs(values[n] - want) <= VALUE_TOL, (
            f"{case}: mimic follower '{n}' reported at {values[n]!r}, expected "
            f"{mult!r} * {robot.override[leader]!r} + {off!r} = {want!r}"
        )
    # The override matters: Pinocchio's model locked at the defaults gives other quantities.
    default = Reference(urdf, ref.tips, {n: tree.lock_value(n, {}) for n in values})
    worst = 0.0
    for q_by, v_by, mass, grav, bias, frames in results:
        m0, g0, b0, _ = default.compute(q_by, v_by)
        worst = max(worst, rel_error(mass, m0), rel_error(grav, g0), rel_error(bias, b0))
    assert worst > 1e3 * TOL, (
        f"{case}: Pinocchio's quantities at the override differ from the default's by only "
        f"{worst:.3e}: the case would not tell the locked position apart"
    )


@pytest.mark.parametrize("robot", ROBOTS, ids=IDS)
def test_reference_lock_sets(robots, robot):
    """Without the binary: the XML analysis gives the sets written down in ROBOTS, Pinocchio's
    joints off the arm paths are exactly the XML's, and the default values obey the rule."""
    urdf = urdf_path(robots, robot)
    tree = UrdfTree(urdf)
    specs = arm_specs(robot.arms)
    carried, world = tree.off_path([tip for _, tip in specs])
    assert carried == robot.carried, f"{robot.id}: carried {sorted(carried)}"
    assert world == robot.world, f"{robot.id}: world {sorted(world)}"
    values = {n: tree.lock_value(n, {}) for n in carried | world}
    ref = Reference(urdf, [tip for _, tip in specs], values)
    assert ref.lock_names == carried | world, f"{robot.id}: {sorted(ref.lock_names)}"
    arm_joints = [j for _, tip in specs for j in ref.support_names(tip)]
    assert sorted(arm_joints) == sorted(ref.model.names[1:]), robot.id
    assert [j for _, tip in specs for j in tree.moving_above(tip)] == arm_joints, robot.id
    for n, x in values.items():
        j = tree.joints[n]
        if j["mimic"] is None and j["range"]:
            assert j["range"][0] <= x <= j["range"][1], f"{robot.id}: {n} = {x}"


def test_reference_panda_hand_by_hand(robots):
    """The reduced Panda's last body is link7 + link8 + hand + both fingers (at the locked
    finger positions), summed here from the XML's inertials and origins."""
    urdf = urdf_path(robots, ROBOTS[0])
    tree = UrdfTree(urdf)
    tip = "panda_hand_tcp"
    assert tip in tree.links and tree.joints["panda_finger_joint2"]["mimic"] == (
        "panda_finger_joint1", 1.0, 0.0)
    for finger in (0.0, 0.03):
        values = {"panda_finger_joint1": finger, "panda_finger_joint2": finger}
        ref = Reference(urdf, [tip], values)
        body = ref.model.inertias[ref.model.getJointId("panda_joint7")]
        # Poses in panda_link7's frame of the links rigidly attached to it once locked.
        poses = {"panda_link7": (np.eye(3), np.zeros(3))}
        chain = ["panda_joint8", "panda_hand_joint", "panda_hand_tcp_joint",
                 "panda_finger_joint1", "panda_finger_joint2"]
        for n in chain:
            j = tree.joints[n]
            r0, p0 = poses[j["parent"]]
            r, p = origin_pose(j["origin"])
            r, p = r0 @ r, r0 @ p + p0
            if j["type"] == "prismatic":
                axis = np.array([float(x) for x in j["axis"].get("xyz").split()])
                p = p + r @ (axis / np.linalg.norm(axis)) * values[n]
            poses[j["child"]] = (r, p)
        mass, first, second = 0.0, np.zeros(3), np.zeros((3, 3))
        for link, (r, p) in poses.items():
            inertial = tree.links[link].find("inertial")
            if inertial is None:
                continue
            m = float(inertial.find("mass").get("value"))
            ri, pi = origin_pose(inertial.find("origin"))
            ie = inertial.find("inertia")
            i = {k: float(ie.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
            ic = np.array([[i["ixx"], i["ixy"], i["ixz"]],
                           [i["ixy"], i["iyy"], i["iyz"]],
                           [i["ixz"], i["iyz"], i["izz"]]])
            rc, c = r @ ri, r @ pi + p
            mass += m
            first += m * c
            second += rc @ ic @ rc.T + m * (c @ c * np.eye(3) - np.outer(c, c))
        com = first / mass
        at_com = second - mass * (com @ com * np.eye(3) - np.outer(com, com))
        assert abs(mass - (0.735522 + 0.0 + 0.73 + 0.015 + 0.015)) < 1e-12, mass
        assert abs(body.mass - mass) < 1e-12, (finger, body.mass, mass)
        np.testing.assert_allclose(body.lever, com, rtol=0, atol=1e-12, err_msg=f"{finger}")
        np.testing.assert_allclose(body.inertia, at_com, rtol=0, atol=1e-12, err_msg=f"{finger}")
