//! Dynamics of the dual arm against independent references: the closed form of the paper's
//! eqs (1)–(10) (as corrected in docs/paper-notes.md), finite differences, and the algorithms against
//! each other.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use smcspo_core::model::{self, ChainData, Model, WorldFrame, Wrench};
use std::path::Path;

const M: f64 = 0.343085;
const L: f64 = 0.2;
const G: f64 = 9.81;

fn dual_arm() -> Model {
    let path = smcspo_core::data::source_dir().join("urdf/dual_arm.urdf");
    model::load_file(
        &path,
        &[("left", "left_ee"), ("right", "right_ee")],
        model::GRAVITY,
    )
    .unwrap()
}

/// A small deterministic generator so that the test needs no seed handling.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn vec3(&mut self, scale: f64) -> [f64; 3] {
        [
            self.next() * scale,
            self.next() * scale,
            self.next() * scale,
        ]
    }
}

/// The closed-form mass matrix of a planar 3R arm of uniform rods.
fn closed_form_mass(q: &[f64; 3]) -> Matrix3<f64> {
    let (m1, m2, m3, l1, l2, l3) = (M, M, M, L, L, L);
    let c2 = q[1].cos();
    let c3 = q[2].cos();
    let c23 = (q[1] + q[2]).cos();
    let m11 = m1 * l1 * l1 / 3.0
        + m2 * (l1 * l1 + l2 * l2 / 3.0 + l1 * l2 * c2)
        + m3 * (l1 * l1
            + l2 * l2
            + l3 * l3 / 3.0
            + 2.0 * l1 * l2 * c2
            + l1 * l3 * c23
            + l2 * l3 * c3);
    let m12 = m2 * (l2 * l2 / 3.0 + l1 * l2 * c2 / 2.0)
        + m3 * (l2 * l2 + l3 * l3 / 3.0 + l1 * l2 * c2 + l1 * l3 * c23 / 2.0 + l2 * l3 * c3);
    let m13 = m3 * (l3 * l3 / 3.0 + l1 * l3 * c23 / 2.0 + l2 * l3 * c3 / 2.0);
    let m22 = m2 * l2 * l2 / 3.0 + m3 * (l2 * l2 + l3 * l3 / 3.0 + l2 * l3 * c3);
    let m23 = m3 * (l3 * l3 / 3.0 + l2 * l3 * c3 / 2.0);
    let m33 = m3 * l3 * l3 / 3.0;
    Matrix3::new(m11, m12, m13, m12, m22, m23, m13, m23, m33)
}

fn closed_form_gravity(q: &[f64; 3]) -> Vector3<f64> {
    let c1 = q[0].cos();
    let c12 = (q[0] + q[1]).cos();
    let c123 = (q[0] + q[1] + q[2]).cos();
    let g3 = M * G * L * c123 / 2.0;
    let g2 = M * G * L * c12 / 2.0 + M * G * (L * c12 + L * c123 / 2.0);
    let g1 = M * G * L * c1 / 2.0
        + M * G * (L * c1 + L * c12 / 2.0)
        + M * G * (L * c1 + L * c12 + L * c123 / 2.0);
    Vector3::new(g1, g2, g3)
}

/// `C(q, v) v` from the Christoffel symbols of the closed-form M (derivatives by central
/// differences): `h_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) v_j v_k`.
fn closed_form_coriolis(q: &[f64; 3], v: &[f64; 3]) -> Vector3<f64> {
    let eps = 1e-6;
    let dm = |k: usize| {
        let mut qp = *q;
        let mut qm = *q;
        qp[k] += eps;
        qm[k] -= eps;
        (closed_form_mass(&qp) - closed_form_mass(&qm)) / (2.0 * eps)
    };
    let d = [dm(0), dm(1), dm(2)];
    let mut h = Vector3::zeros();
    for i in 0..3 {
        for j in 0..3 {
            for k in 0..3 {
                h[i] += (d[k][(i, j)] - 0.5 * d[i][(j, k)]) * v[j] * v[k];
            }
        }
    }
    h
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-12).max(1.0e-3)
}

#[test]
fn model_has_two_arms_in_urdf_order() {
    let m = dual_arm();
    assert_eq!(m.chains.len(), 2);
    assert_eq!(
        m.joint_names(),
        [
            "left_joint_1",
            "left_joint_2",
            "left_joint_3",
            "right_joint_1",
            "right_joint_2",
            "right_joint_3"
        ]
    );
    assert_eq!(m.chains[0].tip_link, "left_ee");
    for c in &m.chains {
        for j in &c.joints {
            assert_eq!(j.limits.effort, 10.0);
            assert_eq!(j.limits.velocity, 6.0);
        }
    }
}

#[test]
fn mass_matrix_and_gravity_match_closed_form() {
    let m = dual_arm();
    let mut rng = Lcg(7);
    for chain in &m.chains {
        let mut d = ChainData::new(chain);
        for _ in 0..50 {
            let q = rng.vec3(std::f64::consts::PI);
            let mm = model::crba(chain, &mut d, &q).clone();
            let mc = closed_form_mass(&q);
            for r in 0..3 {
                for c in 0..3 {
                    assert!(
                        (mm[(r, c)] - mc[(r, c)]).abs() <= 1e-9 * mc[(r, c)].abs().max(mc[(0, 0)]),
                        "{} M[{r},{c}] {} vs {}",
                        chain.name,
                        mm[(r, c)],
                        mc[(r, c)]
                    );
                }
            }
            let g = model::gravity(chain, &mut d, &q).clone();
            let gc = closed_form_gravity(&q);
            for i in 0..3 {
                assert!(
                    (g[i] - gc[i]).abs() <= 1e-9 * gc.amax().max(1e-12),
                    "{} g[{i}]",
                    chain.name
                );
            }
        }
    }
}

#[test]
fn bias_matches_christoffel_symbols_of_closed_form() {
    let m = dual_arm();
    let mut rng = Lcg(11);
    for chain in &m.chains {
        let mut d = ChainData::new(chain);
        for _ in 0..30 {
            let q = rng.vec3(3.0);
            let v = rng.vec3(4.0);
            let h = model::bias(chain, &mut d, &q, &v).clone();
            let hc = closed_form_coriolis(&q, &v) + closed_form_gravity(&q);
            for i in 0..3 {
                // Finite differences of M limit this comparison to ~1e-7.
                assert!(
                    rel(h[i], hc[i]) < 1e-6,
                    "{} h[{i}] {} vs {}",
                    chain.name,
                    h[i],
                    hc[i]
                );
            }
        }
    }
}

/// The fused world-frame pass the controller runs gives the closed form's M and h and the
/// Jacobian of the body-frame algorithm.
#[test]
fn fused_pass_matches_closed_form_and_jacobian() {
    let m = dual_arm();
    let mut rng = Lcg(19);
    for chain in &m.chains {
        let mut d = ChainData::new(chain);
        for _ in 0..30 {
            let q = rng.vec3(3.0);
            let v = rng.vec3(4.0);
            let jac = model::jacobian(chain, &mut d, &q).clone();
            model::forward_kinematics(chain, &mut d, &q);
            model::mass_bias_jacobian_after_fk(chain, &mut d, &v);
            let mc = closed_form_mass(&q);
            let hc = closed_form_coriolis(&q, &v) + closed_form_gravity(&q);
            for r in 0..3 {
                assert!(rel(d.tau[r], hc[r]) < 1e-6, "{} h[{r}]", chain.name);
                for c in 0..3 {
                    assert!(
                        (d.mass[(r, c)] - mc[(r, c)]).abs() <= 1e-9 * mc[(0, 0)],
                        "{} M[{r},{c}]",
                        chain.name
                    );
                }
            }
            assert!((&d.jac - &jac).amax() < 1e-14, "{} J", chain.name);
        }
    }
}

#[test]
fn crba_is_symmetric_positive_definite_and_matches_rnea() {
    let m = dual_arm();
    let mut rng = Lcg(3);
    for chain in &m.chains {
        let n = chain.nv();
        let mut d = ChainData::new(chain);
        for _ in 0..30 {
            let q = rng.vec3(3.0);
            let v = rng.vec3(2.0);
            let mm = model::crba(chain, &mut d, &q).clone();
            assert!((&mm - mm.transpose()).amax() < 1e-15);
            assert!(mm.clone().cholesky().is_some());
            let h = model::bias(chain, &mut d, &q, &v).clone();
            // Column k of M is rnea(q, v, e_k) − h.
            for k in 0..n {
                let mut e = vec![0.0; n];
                e[k] = 1.0;
                let t = model::rnea(chain, &mut d, &q, &v, &e, None).clone();
                for r in 0..n {
                    assert!((t[r] - h[r] - mm[(r, k)]).abs() < 1e-12);
                }
            }
        }
    }
}

#[test]
fn aba_inverts_rnea_with_external_wrench() {
    let m = dual_arm();
    let mut rng = Lcg(5);
    for chain in &m.chains {
        let mut d = ChainData::new(chain);
        for _ in 0..30 {
            let q = rng.vec3(3.0);
            let v = rng.vec3(2.0);
            let tau = rng.vec3(2.0);
            let w = Wrench::<WorldFrame>::new(
                Vector3::from(rng.vec3(3.0)),
                Vector3::from(rng.vec3(0.5)),
            );
            let ddq = model::aba(chain, &mut d, &q, &v, &tau, Some(&w)).clone();
            // M⁻¹ (τ − h + Jᵀ w)
            let mm = model::crba(chain, &mut d, &q).clone();
            let h = model::bias(chain, &mut d, &q, &v).clone();
            let j = model::jacobian(chain, &mut d, &q).clone();
            let w6 = DVector::from_column_slice(&[
                w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
            ]);
            let rhs = DVector::from_column_slice(&tau) - h + j.transpose() * w6;
            let expect = mm.cholesky().unwrap().solve(&rhs);
            assert!(
                (&ddq - &expect).amax() < 1e-9 * expect.amax().max(1.0),
                "{ddq} vs {expect}"
            );
            // And RNEA of that acceleration with the same wrench gives τ back.
            let t = model::rnea(chain, &mut d, &q, &v, ddq.as_slice(), Some(&w)).clone();
            assert!((t - DVector::from_column_slice(&tau)).amax() < 1e-10);
        }
    }
}

#[test]
fn jacobian_matches_finite_differences_of_kinematics() {
    let m = dual_arm();
    let mut rng = Lcg(9);
    for chain in &m.chains {
        let mut d = ChainData::new(chain);
        for _ in 0..20 {
            let q = rng.vec3(3.0);
            let j = model::jacobian(chain, &mut d, &q).clone();
            let r0 = d.o_m_tip.rot;
            let eps = 1e-7;
            for k in 0..3 {
                let mut qp = q;
                let mut qm = q;
                qp[k] += eps;
                qm[k] -= eps;
                let pp = model::ee_position(chain, &mut d, &qp);
                let rp = d.o_m_tip.rot;
                let pm = model::ee_position(chain, &mut d, &qm);
                let rm = d.o_m_tip.rot;
                let dp = (pp - pm) / (2.0 * eps);
                // ω× = Ṙ Rᵀ
                let w = (rp - rm) / (2.0 * eps) * r0.transpose();
                let wv = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
                for r in 0..3 {
                    assert!((j[(r, k)] - dp[r]).abs() < 1e-7, "lin {r},{k}");
                    assert!((j[(r + 3, k)] - wv[r]).abs() < 1e-7, "ang {r},{k}");
                }
            }
        }
    }
}

#[test]
fn geometry_is_planar_and_mirrored() {
    let m = dual_arm();
    let mut dl = ChainData::new(&m.chains[0]);
    let mut dr = ChainData::new(&m.chains[1]);
    let q = [0.3, -0.4, 0.2];
    let pl = model::ee_position(&m.chains[0], &mut dl, &q);
    let pr = model::ee_position(&m.chains[1], &mut dr, &q);
    assert!(pl.y.abs() < 1e-15 && pr.y.abs() < 1e-15);
    assert!((pl.x + pr.x).abs() < 1e-12 && (pl.z - pr.z).abs() < 1e-12);
    // θ = 0 stretches the left arm along +x from its base at (−0.4818, 0, 0.4).
    let p0 = model::ee_position(&m.chains[0], &mut dl, &[0.0; 3]);
    assert!((p0 - Vector3::new(0.6 - 0.4818, 0.0, 0.4)).norm() < 1e-12);
    // A positive θ1 raises it.
    let pu = model::ee_position(&m.chains[0], &mut dl, &[0.1, 0.0, 0.0]);
    assert!(pu.z > 0.4);
    let _: DMatrix<f64> = model::jacobian(&m.chains[0], &mut dl, &q).clone();
}

fn load_err(text: &str, arms: &[(&str, &str)]) -> String {
    model::build("test.urdf", text, arms, model::GRAVITY)
        .unwrap_err()
        .to_string()
}

const ONE_LINK: &str = r#"<robot name="r">
  <link name="base"/>
  <joint name="j1" type="JTYPE"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="5" velocity="1"/></joint>
  <link name="l1"><inertial><mass value="MASS"/>
    <inertia ixx="IXX" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
</robot>"#;

fn one_link(jtype: &str, mass: &str, ixx: &str) -> String {
    ONE_LINK
        .replace("JTYPE", jtype)
        .replace("MASS", mass)
        .replace("IXX", ixx)
}

#[test]
fn loading_errors_name_file_element_and_reason() {
    let missing = model::load_file(
        Path::new("/nonexistent/robot.urdf"),
        &[("a", "b")],
        model::GRAVITY,
    )
    .unwrap_err()
    .to_string();
    assert!(
        missing.contains("/nonexistent/robot.urdf") && missing.contains("cannot read"),
        "{missing}"
    );

    let xml = load_err("<robot name='r'><link name='a'></robot>", &[("a", "a")]);
    assert!(
        xml.contains("test.urdf") && xml.contains("not a valid URDF"),
        "{xml}"
    );

    let tip = load_err(&one_link("revolute", "1", "0.01"), &[("arm", "nope")]);
    assert!(tip.contains("arm 'arm'") && tip.contains("'nope'"), "{tip}");

    let floating = load_err(&one_link("floating", "1", "0.01"), &[("arm", "l1")]);
    assert!(
        floating.contains("joint 'j1'") && floating.contains("floating"),
        "{floating}"
    );

    let neg = load_err(&one_link("revolute", "-1", "0.01"), &[("arm", "l1")]);
    assert!(neg.contains("link 'l1'") && neg.contains("mass"), "{neg}");

    let zero = load_err(&one_link("revolute", "0", "0"), &[("arm", "l1")]);
    assert!(
        zero.contains("link 'l1'") && zero.contains("zero <mass>"),
        "{zero}"
    );
    let massless = ONE_LINK.replace("JTYPE", "revolute").replace(
        r#"<inertial><mass value="MASS"/>
    <inertia ixx="IXX" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#,
        "",
    );
    let zero = load_err(&massless, &[("arm", "l1")]);
    assert!(
        zero.contains("joint 'j1'") && zero.contains("zero mass"),
        "{zero}"
    );

    let npd = load_err(&one_link("revolute", "1", "-0.01"), &[("arm", "l1")]);
    assert!(
        npd.contains("link 'l1'") && npd.contains("positive semi-definite"),
        "{npd}"
    );

    // Continuous and prismatic joints load.
    for t in ["continuous", "prismatic"] {
        model::build(
            "t.urdf",
            &one_link(t, "1", "0.01"),
            &[("arm", "l1")],
            model::GRAVITY,
        )
        .unwrap();
    }
}

#[test]
fn prismatic_chain_dynamics_are_consistent() {
    // A prismatic joint along z carrying 1 kg against gravity: g = m g, M = m.
    let m = model::build(
        "t.urdf",
        &one_link("prismatic", "1", "0.01"),
        &[("arm", "l1")],
        model::GRAVITY,
    )
    .unwrap();
    let c = &m.chains[0];
    let mut d = ChainData::new(c);
    assert!((model::gravity(c, &mut d, &[0.3])[0] - 9.81).abs() < 1e-12);
    assert!((model::crba(c, &mut d, &[0.3])[(0, 0)] - 1.0).abs() < 1e-12);
    assert!((model::aba(c, &mut d, &[0.3], &[0.0], &[9.81], None)[0]).abs() < 1e-12);
}
