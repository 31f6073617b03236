#!/usr/bin/env python3
"""Independent speed anchor: MuJoCo's RK4 step on an articulated arm loaded from a URDF.

The model MuJoCo integrates is meant to be the one our simulator integrates
(`smcspo bench`, `World::step` with `integrator: rk4`):

* every joint and every <inertial> of the URDF exactly as written; <visual> and <collision>
  are stripped from a temporary copy (no mesh is ever opened, so `package://` or relative
  mesh paths do not matter), so that the only geoms are the contact spheres added here;
* fixed links fused into their parent (MuJoCo's `fusestatic`, as our loader merges fixed
  links); `inertiafromgeom` false, so that the contact spheres add no mass;
* joint damping, friction, armature and stiffness zero, joint limits off, gravity -9.81 z;
* optional sphere-sphere contacts between named links (`--contact A:RA:B:RB`): one sphere
  per link at the link's origin, collisions only through explicit <pair>s (every geom has
  contype = conaffinity = 0); with no pair the contact stage is disabled altogether;
* optional locking of joints (`--lock`, `--lock-off-path`): the joint becomes a fixed joint
  of the copy whose origin has the joint's motion at the lock value composed into it, so that
  MuJoCo integrates exactly the DOFs our simulator integrates when it locks fingers or heads.

The timing calls `mj_step(m, d, nstep)` in batches of about 10 ms (the Python call costs
nothing measurable at that size), single thread, for `--seconds` of wall time per
repetition after a warm-up, and reports the median of `--repeats` repetitions and their
spread. Each repetition starts again from the same initial state. Timings on a shared VM
move with its load (the load average is printed); instruction counts do not:

    valgrind --tool=callgrind --trace-children=yes --callgrind-out-file=/tmp/cg.%p \
        .venv/bin/python tools/bench_mujoco.py ARGS --steps 20000     # and again with --steps 0

(the difference of the main process's "I refs" over 20000 is the instructions per step).

Presets for urdf/dual_arm.urdf: `dual-arm-home` is what `smcspo bench` times (HOME, the
gravity torques of HOME held constant, the pads 0.281 m apart: the pair is checked in every
evaluation, never active); `dual-arm-pads` keeps the pads pressed together for the whole run.
`baxter` is params/scenarios/baxter.yaml (see PRESETS below).

Examples (from the repository root, with the project's venv):

    .venv/bin/python tools/bench_mujoco.py --urdf urdf/dual_arm.urdf \\
        --contact left_ee:0.02:right_ee:0.02 --preset dual-arm-home
    .venv/bin/python tools/bench_mujoco.py --urdf urdf/dual_arm.urdf \\
        --contact left_ee:0.02:right_ee:0.02 --preset dual-arm-pads
    .venv/bin/python tools/bench_mujoco.py --urdf .../baxter.urdf \\
        --lock-off-path left_gripper,right_gripper --json
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
import xml.etree.ElementTree as ET

import numpy as np

try:
    import mujoco
except ImportError:  # pragma: no cover
    sys.exit("bench_mujoco: the mujoco package is missing (use the project's .venv)")

MOVABLE_1DOF = ("revolute", "continuous", "prismatic")
NDOF = {"revolute": 1, "continuous": 1, "prismatic": 1, "planar": 2, "floating": 6, "fixed": 0}

# The dual arm of urdf/dual_arm.urdf (params/sim.yaml, docs/geometry.md).
_HOME = [-math.pi / 2, math.pi / 2, -math.pi / 4]


def _dual_arm_pose(q):
    return {f"{arm}_joint_{i + 1}": q[i] for arm in ("left", "right") for i in range(3)}


def _reference_pose(r_deg):
    """The control layer's reference: joint 1 by +r, joint 2 by -r from HOME."""
    r = math.radians(r_deg)
    return _dual_arm_pose([_HOME[0] + r, _HOME[1] - r, _HOME[2]])


PRESETS = {
    # What `smcspo bench` times: the case IV world at HOME, held against gravity by the
    # constant gravity torques of that pose, contact on but the pads 0.281 m apart (the
    # contact is checked every evaluation and never active).
    "dual-arm-home": {
        "qpos": _dual_arm_pose(_HOME),
        "hold_gravity": True,
        "pd": None,
        "about": "dual arm at HOME held by its gravity torques, pads apart (what `smcspo bench` times)",
    },
    # Pads pressed together for the whole run: the case III reference pose (r = 43 deg: a
    # 32 mm reference overlap of the pads), gravity torques of that pose plus a joint PD
    # (MuJoCo passive joint springs and dampers, K = 20 N m/rad, D = 0.5 N m s/rad, about
    # the reference) standing in for the controller; the pads settle at about 1.2 N.
    "dual-arm-pads": {
        "qpos": _reference_pose(43.0),
        "hold_gravity": True,
        "pd": (20.0, 0.5),
        "about": "dual arm pressing its pads together (case III reference r = 43 deg, joint PD "
        "K=20 D=0.5 as passive springs, gravity torques held)",
    },
    # params/scenarios/baxter.yaml (urdf/baxter/baxter.urdf, the example-robot-data URDF): both
    # 7-joint arms to left_gripper / right_gripper, fingers and head_pan locked at 0, the arms'
    # initial positions of that scenario held by their gravity torques (as `smcspo bench`).
    "baxter": {
        "qpos": {f"{arm}_{j}": v for arm in ("left", "right")
                 for j, v in zip(("s0", "s1", "e0", "e1", "w0", "w1", "w2"),
                                 (0.0, 0.6, 0.0, 2.0, 0.0, -0.5, 0.0))},
        "hold_gravity": True,
        "pd": None,
        "lock_off_path": "left_gripper,right_gripper",
        "about": "Baxter's two arms as params/scenarios/baxter.yaml (fingers, head_pan locked at 0; "
        "its initial positions held by their gravity torques)",
    },
}


# --------------------------------------------------------------------------------------
# URDF handling (a temporary copy, edited with ElementTree)


def _floats(text, n=3, default=0.0):
    if text is None:
        return [default] * n
    v = [float(x) for x in text.split()]
    if len(v) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return v


def rpy_to_matrix(rpy):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    # URDF: fixed-axis roll about x, then pitch about y, then yaw about z: R = Rz Ry Rx.
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_rpy(R):
    sp = -R[2, 0]
    if abs(sp) < 1.0 - 1e-12:
        return [math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0])]
    # gimbal lock: roll and yaw share one axis; put it all in yaw
    p = math.copysign(math.pi / 2, sp)
    return [0.0, p, math.atan2(-R[0, 1], R[1, 1])]


def axis_angle_matrix(axis, angle):
    a = np.asarray(axis, float)
    a = a / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * (K @ K)


class Urdf:
    """The URDF tree, with the edits this tool makes to its temporary copy."""

    def __init__(self, path):
        self.path = path
        self.tree = ET.parse(path)
        self.robot = self.tree.getroot()
        if self.robot.tag != "robot":
            raise ValueError(f"{path}: the root element is <{self.robot.tag}>, not <robot>")
        self.links = {l.get("name"): l for l in self.robot.findall("link")}
        self.joints = {j.get("name"): j for j in self.robot.findall("joint")}
        self.parent_joint = {}  # child link -> joint element
        for j in self.joints.values():
            self.parent_joint[j.find("child").get("link")] = j
        roots = [l for l in self.links if l not in self.parent_joint]
        if len(roots) != 1:
            raise ValueError(f"{path}: expected one root link, found {roots}")
        self.root = roots[0]
        self.locked = {}  # joint -> value

    def jtype(self, name):
        return self.joints[name].get("type")

    def limits(self, name):
        j = self.joints[name]
        lim = j.find("limit")
        if j.get("type") in ("revolute", "prismatic") and lim is not None:
            lo, hi = lim.get("lower"), lim.get("upper")
            if lo is not None and hi is not None:
                return float(lo), float(hi)
        return None

    def default_value(self, name, qpos):
        """The joint's value: --qpos if given, else 0 clamped into the URDF range."""
        if name in qpos:
            return qpos[name]
        rng = self.limits(name)
        return min(max(0.0, rng[0]), rng[1]) if rng else 0.0

    def movable(self):
        return [n for n, j in self.joints.items() if j.get("type") != "fixed"]

    def path_joints(self, link):
        if link not in self.links:
            raise KeyError(f"no link {link!r} in {self.path}")
        out = []
        while link in self.parent_joint:
            j = self.parent_joint[link]
            out.append(j.get("name"))
            link = j.find("parent").get("link")
        return out

    def strip_geometry(self):
        n = 0
        for l in self.links.values():
            for tag in ("visual", "collision"):
                for e in l.findall(tag):
                    l.remove(e)
                    n += 1
        # MuJoCo-specific extensions of the URDF would override the compiler settings below.
        for e in self.robot.findall("mujoco"):
            self.robot.remove(e)
        return n

    def drop_mimic(self):
        for j in self.joints.values():
            for e in j.findall("mimic"):
                j.remove(e)

    def lock(self, name, value):
        """Turn joint `name` into a fixed joint at `value` (its motion composed into the origin)."""
        if name not in self.joints:
            raise KeyError(f"no joint {name!r} in {self.path}")
        j = self.joints[name]
        t = j.get("type")
        if t == "fixed":
            return
        if t not in MOVABLE_1DOF:
            raise ValueError(f"joint {name!r}: cannot lock a {t} joint")
        org = j.find("origin")
        if org is None:
            org = ET.SubElement(j, "origin")
        p = np.array(_floats(org.get("xyz")))
        R = rpy_to_matrix(_floats(org.get("rpy")))
        ax = j.find("axis")
        axis = _floats(ax.get("xyz")) if ax is not None and ax.get("xyz") else [1.0, 0.0, 0.0]
        if t == "prismatic":
            a = np.asarray(axis, float)
            p = p + R @ (value * a / np.linalg.norm(a))
        else:
            R = R @ axis_angle_matrix(axis, value)
        org.set("xyz", " ".join(repr(float(x)) for x in p))
        org.set("rpy", " ".join(repr(float(x)) for x in matrix_to_rpy(R)))
        j.set("type", "fixed")
        for tag in ("axis", "limit", "mimic", "dynamics", "safety_controller", "calibration"):
            for e in j.findall(tag):
                j.remove(e)
        self.locked[name] = value

    def mimic_of(self, name):
        m = self.joints[name].find("mimic")
        if m is None:
            return None
        return m.get("joint"), float(m.get("multiplier", 1.0)), float(m.get("offset", 0.0))

    def static_links(self):
        """Links rigidly attached to the root (only fixed joints on the way)."""
        return [l for l in self.links if all(self.jtype(j) == "fixed" for j in self.path_joints(l))]

    def mass(self, links=None):
        tot = 0.0
        for name in links if links is not None else self.links:
            m = self.links[name].find("inertial/mass")
            if m is not None:
                tot += float(m.get("value"))
        return tot

    def ndof(self):
        return sum(NDOF.get(j.get("type"), 0) for j in self.joints.values())

    def to_string(self):
        return ET.tostring(self.robot, encoding="unicode")


# --------------------------------------------------------------------------------------
# The MuJoCo model


def parse_contact(text):
    parts = text.split(":")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"--contact {text!r}: expected LINK_A:RADIUS_A:LINK_B:RADIUS_B")
    try:
        ra, rb = float(parts[1]), float(parts[3])
    except ValueError:
        raise argparse.ArgumentTypeError(f"--contact {text!r}: radii must be numbers")
    if ra <= 0 or rb <= 0:
        raise argparse.ArgumentTypeError(f"--contact {text!r}: radii must be positive")
    return {"a": parts[0], "ra": ra, "b": parts[2], "rb": rb}


def parse_assign(text, what):
    out = {}
    if not text:
        return out
    for item in text.split(","):
        item = item.strip()
        if not item:
            continue
        if "=" not in item:
            raise ValueError(f"{what} {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = float(v)
    return out


def build_spec(urdf_xml, contacts, dt, condim, fuse, pd=None, qref=None, sites_for=()):
    spec = mujoco.MjSpec.from_string(urdf_xml)
    c = spec.compiler
    c.fusestatic = fuse
    c.discardvisual = True
    c.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    c.balanceinertia = False
    for j in spec.joints:
        j.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        j.damping = [0.0, 0.0, 0.0]
        j.stiffness = [0.0, 0.0, 0.0]
        j.frictionloss = 0.0
        j.armature = 0.0
        if pd is not None:
            j.stiffness = [pd[0], 0.0, 0.0]
            j.damping = [pd[1], 0.0, 0.0]
            j.springref = qref.get(j.name, 0.0)
    for g in spec.geoms:  # none are expected (the copy has no geometry); be safe
        g.contype = 0
        g.conaffinity = 0
    made = {}

    def sphere(link, radius):
        key = (link, radius)
        if key in made:
            return made[key]
        body = spec.body(link)
        if body is None:
            raise KeyError(f"--contact: no link {link!r} in the URDF")
        name = f"contact{len(made)}_{link}"
        body.add_geom(
            name=name, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0, 0],
            contype=0, conaffinity=0, condim=condim,
        )
        made[key] = name
        return name

    for p in contacts:
        ga, gb = sphere(p["a"], p["ra"]), sphere(p["b"], p["rb"])
        spec.add_pair(geomname1=ga, geomname2=gb, condim=condim)
    for link in sites_for:
        spec.body(link).add_site(name=f"link:{link}")
    o = spec.option
    o.integrator = mujoco.mjtIntegrator.mjINT_RK4
    o.timestep = dt
    o.gravity = [0.0, 0.0, -9.81]
    if not contacts:
        o.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return spec, made


def joint_qpos(m, d, values):
    """Write {joint name: value} into d.qpos (1-DOF joints)."""
    one_dof = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
    done = set()
    for i in range(m.njnt):
        name = m.joint(i).name
        if name in values and int(m.jnt_type[i]) in one_dof:
            d.qpos[m.jnt_qposadr[i]] = values[name]
            done.add(name)
    return done


def dof_names(m):
    return [m.joint(m.dof_jntid[k]).name for k in range(m.nv)]


# --------------------------------------------------------------------------------------
# Checks: locking against the unlocked model, contact spheres at the link origins


def check_model(urdf_path, args, contacts, locked, qpos_free, fuse):
    """Max deviations of the locked model from the full model (same URDF, nothing locked)."""
    full = Urdf(urdf_path)
    full.strip_geometry()
    if args.no_mimic:
        full.drop_mimic()
    links = list(full.links)
    locked_u = Urdf(urdf_path)
    locked_u.strip_geometry()
    if args.no_mimic:
        locked_u.drop_mimic()
    for n, v in locked.items():
        locked_u.lock(n, v)
    sf, _ = build_spec(full.to_string(), contacts, args.dt, args.condim, fuse=False, sites_for=links)
    sl, geoms = build_spec(locked_u.to_string(), contacts, args.dt, args.condim, fuse=fuse, sites_for=links)
    mf, ml = sf.compile(), sl.compile()
    df, dl = mujoco.MjData(mf), mujoco.MjData(ml)
    rng = np.random.default_rng(1)
    names_l = dof_names(ml)
    idx_f = {n: k for k, n in enumerate(dof_names(mf))}
    sel = [idx_f[n] for n in names_l]
    worst = {"site_pos": 0.0, "site_rot": 0.0, "mass_matrix": 0.0, "gravity": 0.0, "sphere_pos": 0.0}
    for trial in range(4):
        vals = dict(qpos_free)
        if trial:
            for n in vals:
                vals[n] += rng.uniform(-0.5, 0.5) * (0.02 if full.jtype(n) == "prismatic" else 1.0)
        vals_full = dict(vals)
        vals_full.update(locked)
        mujoco.mj_resetData(mf, df)
        mujoco.mj_resetData(ml, dl)
        if joint_qpos(mf, df, vals_full) != set(vals_full) or joint_qpos(ml, dl, vals) != set(vals):
            raise RuntimeError("check: joint positions not applied to every joint")
        mujoco.mj_forward(mf, df)
        mujoco.mj_forward(ml, dl)
        for link in links:
            a, b = mf.site(f"link:{link}").id, ml.site(f"link:{link}").id
            worst["site_pos"] = max(worst["site_pos"], float(np.abs(df.site_xpos[a] - dl.site_xpos[b]).max()))
            worst["site_rot"] = max(worst["site_rot"], float(np.abs(df.site_xmat[a] - dl.site_xmat[b]).max()))
        Mf = np.zeros((mf.nv, mf.nv))
        Ml = np.zeros((ml.nv, ml.nv))
        mujoco.mj_fullM(mf, df, Mf)
        mujoco.mj_fullM(ml, dl, Ml)
        worst["mass_matrix"] = max(worst["mass_matrix"], float(np.abs(Mf[np.ix_(sel, sel)] - Ml).max()) if ml.nv else 0.0)
        worst["gravity"] = max(worst["gravity"], float(np.abs(df.qfrc_bias[sel] - dl.qfrc_bias).max()) if ml.nv else 0.0)
        for (link, _r), g in geoms.items():
            # the sphere of the (fused) timed model against the link's origin in the unfused,
            # unlocked model
            gi, si = ml.geom(g).id, mf.site(f"link:{link}").id
            worst["sphere_pos"] = max(worst["sphere_pos"], float(np.abs(dl.geom_xpos[gi] - df.site_xpos[si]).max()))
    return worst


def verify_pinocchio(urdf_xml, m):
    """Max deviations of MuJoCo's M(q) and g(q) from Pinocchio's (the same edited URDF)."""
    import pinocchio as pin  # optional: only for --verify-pinocchio

    pm = pin.buildModelFromXML(urdf_xml)
    pdata = pm.createData()
    idx = {pm.names[j]: pm.joints[j].idx_v for j in range(1, pm.njoints)}
    if pm.nv != m.nv:
        return {"nv": (pm.nv, m.nv)}
    sel = [idx[n] for n in dof_names(m)]
    d = mujoco.MjData(m)
    rng = np.random.default_rng(2)
    worst = {"mass_matrix": 0.0, "gravity": 0.0}
    for _ in range(5):
        q = rng.uniform(-0.8, 0.8, m.nv)
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q
        d.qfrc_applied[:] = 0.0
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        qp = np.zeros(pm.nq)
        qp[sel] = q
        Mp = pin.crba(pm, pdata, qp)
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        g = pin.computeGeneralizedGravity(pm, pdata, qp)
        worst["mass_matrix"] = max(worst["mass_matrix"], float(np.abs(Mp[np.ix_(sel, sel)] - M).max()))
        # qfrc_bias at zero velocity is gravity; passive forces (a --pd spring) are not in it
        worst["gravity"] = max(worst["gravity"], float(np.abs(g[sel] - d.qfrc_bias).max()))
    return worst


# --------------------------------------------------------------------------------------
# Timing


def cpu_name():
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


class Runner:
    def __init__(self, m, qpos_vals, hold_gravity):
        self.m = m
        self.d = mujoco.MjData(m)
        self.qpos_vals = qpos_vals
        self.hold_gravity = hold_gravity
        self.reset()

    def reset(self):
        m, d = self.m, self.d
        mujoco.mj_resetData(m, d)
        joint_qpos(m, d, self.qpos_vals)
        d.qfrc_applied[:] = 0.0
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        if self.hold_gravity:
            # constant torques = C(q0, 0) + g(q0) = gravity at the start pose (what `smcspo
            # bench` commands); passive forces (springs at their reference) are zero there
            d.qfrc_applied[:] = d.qfrc_bias
        mujoco.mj_forward(m, d)

    def run(self, seconds, batch):
        """Steps per second over `seconds` of wall time; also samples ncon after every batch."""
        m, d = self.m, self.d
        n = 0
        samples = 0
        active = 0
        step = mujoco.mj_step
        t0 = time.perf_counter()
        while True:
            step(m, d, batch)
            n += batch
            samples += 1
            active += d.ncon > 0
            t = time.perf_counter() - t0
            if t >= seconds:
                return n / t, active / samples

    def warnings(self):
        return {mujoco.mjtWarning(i).name: int(self.d.warning[i].number)
                for i in range(int(mujoco.mjtWarning.mjNWARNING)) if self.d.warning[i].number}


# --------------------------------------------------------------------------------------


def main(argv=None):
    ap = argparse.ArgumentParser(
        description="Time MuJoCo's RK4 mj_step on a URDF arm (an independent speed anchor).",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Examples" + __doc__.split("Examples", 1)[1],
    )
    ap.add_argument("--urdf", required=True, help="URDF file (meshes are never loaded)")
    ap.add_argument("--contact", action="append", type=parse_contact, default=[],
                    metavar="LINK_A:RADIUS_A:LINK_B:RADIUS_B",
                    help="sphere-sphere contact pair at the two links' origins (repeatable)")
    ap.add_argument("--dt", type=float, default=0.001, help="time step, s (default 0.001)")
    ap.add_argument("--seconds", type=float, default=3.0, help="wall seconds per repetition (default 3)")
    ap.add_argument("--repeats", type=int, default=5, help="repetitions; the median is reported (default 5)")
    ap.add_argument("--warmup", type=float, default=1.0, help="wall seconds of warm-up (default 1)")
    ap.add_argument("--qpos", default=None, metavar="NAME=VALUE,...",
                    help="initial joint positions (default 0 clamped into the URDF range); also "
                    "the value a locked joint is locked at unless --lock gives one")
    ap.add_argument("--lock", default=None, metavar="JOINT=VALUE,...",
                    help="turn these joints into fixed joints at VALUE (composed into the origin)")
    ap.add_argument("--lock-off-path", default=None, metavar="LINK,...",
                    help="lock every movable joint not on the path from the root to one of these "
                    "links (at --qpos, or 0 clamped into its range)")
    ap.add_argument("--no-mimic", action="store_true",
                    help="drop <mimic> (MuJoCo imports it as a joint equality constraint)")
    ap.add_argument("--condim", type=int, default=1, choices=(1, 3, 4, 6),
                    help="contact dimensionality: 1 frictionless normal force like our Hunt-Crossley "
                    "model (default), 3 MuJoCo's default with sliding friction")
    ap.add_argument("--hold-gravity", action="store_true", default=None,
                    help="apply the constant gravity torques of the start pose (as `smcspo bench`)")
    ap.add_argument("--pd", default=None, metavar="K,D",
                    help="joint PD about the start pose as MuJoCo passive springs/dampers "
                    "(N m/rad, N m s/rad)")
    ap.add_argument("--preset", choices=sorted(PRESETS), default=None,
                    help="; ".join(f"{k}: {v['about']}" for k, v in sorted(PRESETS.items())))
    ap.add_argument("--no-fuse", action="store_true", help="keep fixed links as bodies (fusestatic off)")
    ap.add_argument("--cpu", type=int, default=None, help="pin the process to this CPU")
    ap.add_argument("--verify-pinocchio", action="store_true",
                    help="also compare MuJoCo's M(q) and gravity with Pinocchio's (needs pinocchio)")
    ap.add_argument("--steps", type=int, default=None,
                    help="run exactly this many steps untimed and stop (for instruction counts: "
                    "`valgrind --tool=callgrind` with N and with 0, the difference over N)")
    ap.add_argument("--json", action="store_true", help="print one JSON object as the last line")
    args = ap.parse_args(argv)

    if args.dt <= 0 or args.seconds <= 0 or args.repeats < 1:
        ap.error("--dt and --seconds must be positive, --repeats at least 1")
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})

    qpos = parse_assign(args.qpos, "--qpos")
    pd = None
    if args.pd:
        try:
            k, dmp = (float(x) for x in args.pd.split(","))
        except ValueError:
            ap.error("--pd: expected K,D")
        pd = (k, dmp)
    hold = bool(args.hold_gravity)
    scenario = "custom" if (qpos or pd or hold) else "zero"
    if args.preset:
        p = PRESETS[args.preset]
        qpos = {**p["qpos"], **qpos}
        hold = hold or p["hold_gravity"]
        pd = pd if pd is not None else p["pd"]
        if args.lock_off_path is None:
            args.lock_off_path = p.get("lock_off_path")
        scenario = args.preset

    log = (lambda *a: print(*a, file=sys.stderr)) if args.json else print

    try:
        u = Urdf(args.urdf)
    except (OSError, ET.ParseError, ValueError) as e:
        sys.exit(f"bench_mujoco: cannot read {args.urdf}: {e}")
    n_urdf_dof = u.ndof()
    urdf_mass = u.mass()
    for name in qpos:
        if name not in u.joints:
            sys.exit(f"bench_mujoco: --qpos: no joint {name!r} in {args.urdf}")
    for c in args.contact:
        for link in (c["a"], c["b"]):
            if link not in u.links:
                sys.exit(f"bench_mujoco: --contact: no link {link!r} in {args.urdf}")
    stripped = u.strip_geometry()
    if args.no_mimic:
        u.drop_mimic()

    # joints to lock and their values
    locks = parse_assign(args.lock, "--lock")
    if args.lock_off_path:
        keep = set()
        for link in args.lock_off_path.split(","):
            keep.update(u.path_joints(link.strip()))
        for j in u.movable():
            if j not in keep and j not in locks:
                locks[j] = u.default_value(j, qpos)
    for j in list(locks):
        if j not in u.joints:
            sys.exit(f"bench_mujoco: --lock: no joint {j!r} in {args.urdf}")
    # a joint that mimics a locked joint is locked at its mimic value
    changed = True
    while changed:
        changed = False
        for j in u.movable():
            mim = u.mimic_of(j)
            if j not in locks and mim and mim[0] in locks:
                locks[j] = mim[1] * locks[mim[0]] + mim[2]
                log(f"note: {j} mimics locked {mim[0]}: locked too, at {locks[j]:.6g}")
                changed = True
    for j, v in locks.items():
        u.lock(j, v)
    free = [j for j in u.movable()]
    qpos_free = {j: u.default_value(j, qpos) for j in free if u.jtype(j) in MOVABLE_1DOF}
    static = u.static_links()
    urdf_static_mass = u.mass(static)
    urdf_moving_mass = urdf_mass - urdf_static_mass
    expected_nv = u.ndof()

    spec, geoms = build_spec(u.to_string(), args.contact, args.dt, args.condim,
                             fuse=not args.no_fuse, pd=pd, qref=qpos_free)
    try:
        m = spec.compile()
    except Exception as e:  # e.g. a moving body without mass
        sys.exit(f"bench_mujoco: MuJoCo refused the model: {e}")

    mj_mass = float(np.sum(m.body_mass))
    problems = []
    if m.nv != expected_nv:
        problems.append(f"nv {m.nv} != the URDF's {expected_nv} DOFs")
    if abs(mj_mass - urdf_moving_mass) > 1e-9 * max(1.0, urdf_mass):
        problems.append(f"MuJoCo mass {mj_mass} != the URDF's moving mass {urdf_moving_mass}")
    chk = check_model(args.urdf, args, args.contact, dict(u.locked), qpos_free, fuse=not args.no_fuse)
    if max(chk.values()) > 1e-9:
        problems.append(f"check against the unlocked model failed: {chk}")

    log(f"bench_mujoco: {args.urdf} (MuJoCo {mujoco.__version__}, {cpu_name()}, "
        f"{os.cpu_count()} CPUs, load {os.getloadavg()[0]:.2f})")
    log(f"  URDF: {len(u.links)} links, {len(u.joints)} joints, {n_urdf_dof} DOFs, mass {urdf_mass:.6f} kg "
        f"({urdf_static_mass:.6f} kg fixed to the root after locking: fused into MuJoCo's world, mass dropped); "
        f"{stripped} visual/collision elements stripped")
    if u.locked:
        log(f"  locked ({len(u.locked)}): " + ", ".join(f"{k}={v:.6g}" for k, v in u.locked.items()))
    log(f"  MuJoCo: nq {m.nq}, nv {m.nv}, nbody {m.nbody} (incl. world; fusestatic "
        f"{'off' if args.no_fuse else 'on'}), moving mass {mj_mass:.6f} kg, ngeom {m.ngeom}, "
        f"contact pairs {m.npair} (condim {args.condim}; "
        f"{'contact stage on, explicit pairs only' if m.npair else 'contact disabled (mjDSBL_CONTACT)'}), "
        f"equality constraints {m.neq}{' (URDF <mimic>)' if m.neq else ''}, actuators {m.nu}")
    log(f"  checks: locked model vs full model: link poses {chk['site_pos']:.1e} m / {chk['site_rot']:.1e}, "
        f"M {chk['mass_matrix']:.1e}, gravity {chk['gravity']:.1e}; sphere centres vs link origins "
        f"{chk['sphere_pos']:.1e} m")
    if args.verify_pinocchio:
        pin_u = Urdf(args.urdf)  # the same edits, <mimic> dropped (no effect on M or g)
        pin_u.strip_geometry()
        pin_u.drop_mimic()
        for j, v in u.locked.items():
            pin_u.lock(j, v)
        try:
            vp = verify_pinocchio(pin_u.to_string(), m)
        except ImportError:
            sys.exit("bench_mujoco: --verify-pinocchio: pinocchio is not installed")
        log("  Pinocchio: " + ", ".join(f"{k} {v:.1e}" if isinstance(v, float) else f"{k} {v}"
                                        for k, v in vp.items()))
        if "nv" in vp or max(vp.values()) > 1e-9 * max(1.0, urdf_mass):
            problems.append(f"MuJoCo differs from Pinocchio: {vp}")
    for p in problems:
        log(f"  PROBLEM: {p}")

    runner = Runner(m, qpos_free, hold)
    if joint_qpos(m, mujoco.MjData(m), qpos_free) != set(qpos_free):
        sys.exit("bench_mujoco: some joints of the URDF are missing from the MuJoCo model")
    if args.steps is not None:
        if args.steps > 0:
            mujoco.mj_step(m, runner.d, args.steps)
        log(f"ran {args.steps} steps untimed (RK4 dt={args.dt:g}, nv={m.nv}, ncon at the end "
            f"{runner.d.ncon})")
        if args.json:
            print(json.dumps({"urdf": args.urdf, "nv": int(m.nv), "steps": args.steps,
                              "ncon_end": int(runner.d.ncon), "problems": problems}))
        return 1 if problems else 0

    # warm-up, and a batch size of about 10 ms
    t0 = time.perf_counter()
    n = 0
    batch = 100
    while time.perf_counter() - t0 < args.warmup:
        mujoco.mj_step(m, runner.d, batch)
        n += batch
    rate = n / max(time.perf_counter() - t0, 1e-9)
    batch = max(1, int(rate * 0.01))
    runs, actives, warns = [], [], {}
    for _ in range(args.repeats):
        runner.reset()
        sps, act = runner.run(args.seconds, batch)
        runs.append(sps)
        actives.append(act)
        for k, v in runner.warnings().items():
            warns[k] = warns.get(k, 0) + v
    med = statistics.median(runs)
    spread = {"min": min(runs), "max": max(runs), "rel": (max(runs) - min(runs)) / med}
    contact_active = statistics.mean(actives)
    desc = (f"{args.preset + ': ' if args.preset else ''}"
            f"start {'at the given joint positions' if qpos else 'at q=0 (clamped)'}, "
            f"{'gravity torques of the start pose held' if hold else 'zero controls'}"
            f"{f', joint PD K={pd[0]:g} D={pd[1]:g} (passive springs)' if pd else ''}")
    log(f"  scenario: {desc}; contacts active in {100 * contact_active:.0f} % of samples")
    if warns:
        log(f"  MuJoCo warnings: {warns}")
    log(f"RK4 dt={args.dt:g}: {med:,.0f} steps/s median of {args.repeats} x {args.seconds:g} s "
        f"(min {spread['min']:,.0f}, max {spread['max']:,.0f}, spread {100 * spread['rel']:.1f} %), "
        f"{1e6 / med:.2f} us/step, nv={m.nv}")
    if args.json:
        print(json.dumps({
            "urdf": args.urdf,
            "nq": int(m.nq),
            "nv": int(m.nv),
            "nbody": int(m.nbody),
            "total_mass": mj_mass,
            "dt": args.dt,
            "integrator": "rk4",
            "contact_pairs": args.contact,
            "steps_per_s": med,
            "spread": spread,
            "runs": runs,
            "scenario": scenario,
            "condim": args.condim,
            "contact_active_fraction": contact_active,
            "ngeom": int(m.ngeom),
            "neq": int(m.neq),
            "locked": u.locked,
            "urdf_mass": urdf_mass,
            "urdf_dofs": n_urdf_dof,
            "problems": problems,
            "warnings": warns,
            "mujoco": mujoco.__version__,
            "cpu": cpu_name(),
            "loadavg": os.getloadavg()[0],
        }))
    return 1 if problems else 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (KeyError, ValueError) as e:
        sys.exit(f"bench_mujoco: {e.args[0] if e.args else e}")
