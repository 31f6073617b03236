"""Cross-check of our hand-written rigid-body dynamics (crates/smcspo-core/src/model/) against
Pinocchio.

For seeded random (q, v) configurations, `smcspo model --json` prints, per arm, the mass matrix,
the generalised gravity, the bias h = C(q, v) v + g(q), the 6×n Jacobian of the tip link's origin
in the world frame (linear rows first) and the tip position. Pinocchio, loading the same URDF as
one kinematic tree, gives the reference: crba (upper triangle filled to symmetric), rnea with zero
acceleration, computeGeneralizedGravity, getFrameJacobian(LOCAL_WORLD_ALIGNED) and oMf.

Joints are matched by name, never by index; each arm's block of Pinocchio's quantities is the
block over that arm's joints, and the blocks between arms must be zero.

The binary is found by conftest.py: `target/release/smcspo` under the package root, or `$CARGO_TARGET_DIR/release/
smcspo` when that variable is set, or whatever `SMCSPO_BIN` names. Build it first:
`cargo build --release --bin smcspo`. Pinocchio (PyPI `pin`, in tests/requirements.txt) is
required: without it the suite fails at import, as with a missing binary; it never skips.
"""

import json
import subprocess
from pathlib import Path

import pytest

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parents[2]

N_CONFIGS = 20
RTOL = 1e-9
ATOL = 1e-9

# (id, URDF, --arms value or None for DEFAULT_ARMS (the paper's arm))
ROBOTS = [
    ("dual_arm", ROOT / "urdf" / "dual_arm.urdf", None),  # None: DEFAULT_ARMS
    ("prismatic_arm", ROOT / "tests" / "data" / "prismatic_arm.urdf", "arm:tool"),
]
DEFAULT_ARMS = "left:left_ee,right:right_ee"


def run_model(binary: Path, urdf: Path, arms, q=None, v=None) -> dict:
    cmd = [str(binary), "model", "--urdf", str(urdf), "--json",
           "--arms", DEFAULT_ARMS if arms is None else arms]
    # repr() round-trips a double exactly; the CLI parses with Rust's correctly rounded parser.
    if q is not None:
        cmd += ["--q", ",".join(repr(float(x)) for x in q)]
    if v is not None:
        cmd += ["--v", ",".join(repr(float(x)) for x in v)]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, f"{' '.join(cmd)} failed ({out.returncode}):\n{out.stderr}"
    return json.loads(out.stdout)


class Reference:
    """Pinocchio's model of a URDF and its quantities at (q, v) given by joint name."""

    def __init__(self, urdf: Path):
        self.model = pin.buildModelFromUrdf(str(urdf))
        self.data = self.model.createData()
        g = self.model.gravity.linear
        assert np.allclose(g, [0.0, 0.0, -9.81]), f"Pinocchio's gravity is {g}"

    def joint(self, name: str):
        assert self.model.existJointName(name), f"Pinocchio has no joint named '{name}'"
        jid = self.model.getJointId(name)
        return jid, self.model.joints[jid]

    def configuration(self, q_by_name: dict, v_by_name: dict):
        """Pinocchio's (q, v) from joint positions and velocities by name (every joint named)."""
        m = self.model
        names = set(m.names[1:])
        assert names == set(q_by_name), (
            f"joint sets differ: Pinocchio {sorted(names)} vs ours {sorted(q_by_name)}"
        )
        q = pin.neutral(m)
        v = np.zeros(m.nv)
        for name, angle in q_by_name.items():
            _, j = self.joint(name)
            assert j.nv == 1, f"joint '{name}' has nv = {j.nv}"
            if j.nq == 1:
                q[j.idx_q] = angle
            elif j.nq == 2:  # continuous: (cos, sin)
                q[j.idx_q] = np.cos(angle)
                q[j.idx_q + 1] = np.sin(angle)
            else:
                raise AssertionError(f"joint '{name}' has nq = {j.nq}")
            v[j.idx_v] = v_by_name[name]
        return q, v

    def compute(self, q, v, tips):
        m, d = self.model, self.data
        mass = pin.crba(m, d, q).copy()
        mass = np.triu(mass) + np.triu(mass, 1).T
        grav = pin.computeGeneralizedGravity(m, d, q).copy()
        bias = pin.rnea(m, d, q, v, np.zeros(m.nv)).copy()
        nle = pin.nonLinearEffects(m, d, q, v).copy()
        pin.forwardKinematics(m, d, q)
        pin.updateFramePlacements(m, d)
        frames = {}
        for tip in tips:
            assert m.existFrame(tip), f"Pinocchio has no frame '{tip}'"
            fid = m.getFrameId(tip)
            jac = pin.computeFrameJacobian(m, d, q, fid, pin.LOCAL_WORLD_ALIGNED).copy()
            pin.computeJointJacobians(m, d, q)
            jac2 = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED).copy()
            np.testing.assert_allclose(jac, jac2, rtol=1e-12, atol=1e-12)
            frames[tip] = (jac, d.oMf[fid].translation.copy(), m.frames[fid].parentJoint)
        return mass, grav, bias, nle, frames

    def support_names(self, joint_id: int):
        """Names of the moving joints from the root to `joint_id`, inclusive."""
        return [self.model.names[j] for j in self.model.supports[joint_id] if j != 0]


def close(ours, ref, what: str, case: str):
    ours = np.asarray(ours, dtype=float)
    ref = np.asarray(ref, dtype=float)
    assert ours.shape == ref.shape, f"{case}: {what}: shape {ours.shape} vs Pinocchio {ref.shape}"
    np.testing.assert_allclose(
        ours, ref, rtol=RTOL, atol=ATOL, err_msg=f"{case}: {what} differs from Pinocchio"
    )


def arm_specs(arms):
    return [tuple(p.split(":")) for p in (arms or DEFAULT_ARMS).split(",")]


def configurations(seed: int, joint_names, prismatic):
    """The zero configuration, then seeded random ones (positions in ±π, ±0.4 m for prismatic
    joints, velocities in ±3)."""
    rng = np.random.default_rng(seed)
    n = len(joint_names)
    yield np.zeros(n), np.zeros(n)
    for _ in range(N_CONFIGS - 1):
        q = rng.uniform(-np.pi, np.pi, n)
        q[prismatic] = rng.uniform(-0.4, 0.4, int(np.sum(prismatic)))
        v = rng.uniform(-3.0, 3.0, n)
        yield q, v


@pytest.mark.parametrize("robot_id,urdf,arms", ROBOTS, ids=[r[0] for r in ROBOTS])
def test_dynamics_match_pinocchio(binary, robot_id, urdf, arms):
    ref = Reference(urdf)
    specs = arm_specs(arms)
    # Our joint order (arm after arm, root to tip) comes from the zero configuration's output.
    zero = run_model(binary, urdf, arms)
    assert [a["name"] for a in zero["arms"]] == [s[0] for s in specs]
    joint_names = [j for a in zero["arms"] for j in a["joints"]]
    assert len(joint_names) == len(set(joint_names)) == ref.model.nv
    prismatic = np.array(
        [ref.joint(j)[1].shortname().startswith("JointModelP") for j in joint_names]
    )
    seed = sum(map(ord, robot_id))
    checked = 0
    for k, (qs, vs) in enumerate(configurations(seed, joint_names, prismatic)):
        case = f"{robot_id} config {k} q={qs.tolist()} v={vs.tolist()}"
        out = zero if k == 0 else run_model(binary, urdf, arms, qs, vs)
        q, v = ref.configuration(dict(zip(joint_names, qs)), dict(zip(joint_names, vs)))
        mass, grav, bias, nle, frames = ref.compute(q, v, [tip for _, tip in specs])
        np.testing.assert_allclose(bias, nle, rtol=1e-12, atol=1e-12)
        for arm, (name, tip) in zip(out["arms"], specs):
            names = arm["joints"]
            acase = f"{case} arm '{name}'"
            idx = [ref.joint(j)[1].idx_v for j in names]
            others = [i for i in range(ref.model.nv) if i not in idx]
            jac, pos, parent = frames[tip]
            # Our chain is Pinocchio's support of the tip frame, in the same order.
            assert names == ref.support_names(parent), f"{acase}: joints"
            close(arm["mass_matrix"], mass[np.ix_(idx, idx)], "mass matrix", acase)
            close(np.zeros((len(idx), len(others))), mass[np.ix_(idx, others)],
                  "Pinocchio's mass matrix between arms (should be zero)", acase)
            close(arm["gravity"], grav[idx], "gravity", acase)
            close(arm["bias"], bias[idx], "bias", acase)
            close(arm["jacobian"], jac[:, idx], "jacobian", acase)
            close(np.zeros((6, len(others))), jac[:, others],
                  "Pinocchio's Jacobian on the other arms' joints (should be zero)", acase)
            close(arm["ee_position"], pos, "ee_position", acase)
            # Symmetry of ours, exactly as promised by ChainData::mass.
            mm = np.asarray(arm["mass_matrix"])
            assert np.array_equal(mm, mm.T), f"{acase}: our mass matrix is not symmetric"
        checked += 1
    assert checked == N_CONFIGS


def test_prismatic_arm_exercises_every_feature():
    """The generality URDF really has what it claims (guards against it being simplified)."""
    m = pin.buildModelFromUrdf(str(ROOT / "tests" / "data" / "prismatic_arm.urdf"))
    kinds = {m.names[i]: m.joints[i].shortname() for i in range(1, m.njoints)}
    # Non-axis-aligned axes come out as Pinocchio's *Unaligned joint models.
    assert kinds["slide"] == "JointModelPrismaticUnaligned", kinds
    assert kinds["spin"] == "JointModelRevoluteUnboundedUnaligned", kinds  # continuous: cos, sin
    assert kinds["wrist"] == "JointModelRevoluteUnaligned", kinds
    assert m.nq == 4 and m.nv == 3
    fixed = [f.name for f in m.frames if f.type == pin.FrameType.FIXED_JOINT]
    assert "bracket_mount" in fixed and "tool_mount" in fixed


# A massive link hanging off a moving body through a fixed joint but not on the way to the tip
# (a camera bracket), and one fixed behind the tip link (a tool insert). Pinocchio merges both
# into the body that carries them, as src/model/urdf.rs's own doc says ("a fixed child's inertia
# is merged into the moving body that carries it"), but build_chain only walks the joints on the
# root-to-tip path, so both masses are silently dropped. Strict: when the loader is fixed this
# XPASSes and fails, and the marker should go.
OFF_PATH_LINKS = """
  <joint name="camera_mount" type="fixed">
    <parent link="upper"/><child link="camera"/>
    <origin xyz="0.05 0.05 0.05" rpy="0.3 0.2 0.1"/>
  </joint>
  <link name="camera">
    <inertial><origin xyz="0.01 0 0.02" rpy="0 0.2 0"/><mass value="0.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.0012" iyz="0" izz="0.0011"/></inertial>
  </link>
  <joint name="insert_mount" type="fixed">
    <parent link="tool"/><child link="insert"/>
    <origin xyz="0.03 0 0.01" rpy="0 0 0.5"/>
  </joint>
  <link name="insert">
    <inertial><origin xyz="0 0 0.01"/><mass value="0.2"/>
      <inertia ixx="0.0001" ixy="0" ixz="0" iyy="0.0001" iyz="0" izz="0.0001"/></inertial>
  </link>
</robot>"""


def test_fixed_links_off_the_tip_path_are_merged(binary, tmp_path):
    text = (ROOT / "tests" / "data" / "prismatic_arm.urdf").read_text()
    urdf = tmp_path / "branched_arm.urdf"
    urdf.write_text(text.replace("</robot>", OFF_PATH_LINKS))
    ref = Reference(urdf)
    qs, vs = np.array([0.1, 0.7, -0.4]), np.array([0.5, -1.0, 2.0])
    arm = run_model(binary, urdf, "arm:tool", qs, vs)["arms"][0]
    q, v = ref.configuration(dict(zip(arm["joints"], qs)), dict(zip(arm["joints"], vs)))
    mass, grav, bias, _, _ = ref.compute(q, v, ["tool"])
    close(arm["mass_matrix"], mass, "mass matrix", "branched arm")
    close(arm["gravity"], grav, "gravity", "branched arm")
    close(arm["bias"], bias, "bias", "branched arm")
