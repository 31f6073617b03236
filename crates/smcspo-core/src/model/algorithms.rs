//! Rigid-body algorithms over a serial chain (Featherstone 2008, ch. 5–7), in body-local
//! frames as Pinocchio does them. Each writes into [`ChainData`] and allocates nothing.

use super::spatial::{cross_force, cross_motion, mul6_vec, stack, OriginInertia, Pose};
use super::{Chain, ChainData, WorldFrame, Wrench};
use nalgebra::{DMatrix, DVector, Vector3, Vector6};

/// The environment's wrench on the end effector (world frame, at the end-effector origin) as a
/// spatial force on the last body, in that body's frame. Needs the kinematics of `data` to be
/// current.
fn ee_wrench_in_last_body(w: &Wrench<WorldFrame>, data: &ChainData) -> Vector6<f64> {
    let p = data.o_m_tip.trans;
    // Moment about the world origin, then into the body frame.
    let world = stack(&(w.torque + p.cross(&w.force)), &w.force);
    data.o_m_i[data.o_m_i.len() - 1].inv_act_force(&world)
}

/// Forward kinematics: body poses and the end-effector pose at `q`.
pub fn forward_kinematics(chain: &Chain, data: &mut ChainData, q: &[f64]) {
    debug_assert_eq!(q.len(), chain.nv());
    let mut parent = Pose::IDENTITY;
    for (i, j) in chain.joints.iter().enumerate() {
        let li = j.body_pose(q[i]);
        data.li_m_i[i] = li;
        parent = parent.compose(&li);
        data.o_m_i[i] = parent;
    }
    data.o_m_tip = parent.compose(&chain.tip);
}

/// End-effector position in the world frame.
pub fn ee_position(chain: &Chain, data: &mut ChainData, q: &[f64]) -> Vector3<f64> {
    forward_kinematics(chain, data, q);
    data.o_m_tip.trans
}

/// The 6×n Jacobian of the end-effector frame's origin, in the world frame, linear rows first
/// (`[ṗ; ω] = J q̇`). Written into `data.jac`.
pub fn jacobian<'d>(chain: &Chain, data: &'d mut ChainData, q: &[f64]) -> &'d DMatrix<f64> {
    forward_kinematics(chain, data, q);
    jacobian_after_fk(chain, data)
}

/// [`jacobian`] from the kinematics already in `data` (the caller has just run
/// [`forward_kinematics`] at the configuration of interest).
pub fn jacobian_after_fk<'d>(chain: &Chain, data: &'d mut ChainData) -> &'d DMatrix<f64> {
    let p_tip = data.o_m_tip.trans;
    for i in 0..chain.nv() {
        // The joint's motion subspace in the world, about the world origin, then shifted to the tip.
        let s = data.o_m_i[i].act_motion(&data.s[i]);
        let w: Vector3<f64> = s.fixed_rows::<3>(0).into();
        let v: Vector3<f64> = s.fixed_rows::<3>(3).into();
        let lin = v + w.cross(&p_tip);
        for r in 0..3 {
            data.jac[(r, i)] = lin[r];
            data.jac[(r + 3, i)] = w[r];
        }
    }
    &data.jac
}

/// End-effector velocity `(ṗ, ω) = J q̇` (world frame) from the kinematics already in `data`,
/// without forming J.
pub fn ee_velocity_after_fk(
    chain: &Chain,
    data: &ChainData,
    v: &[f64],
) -> (Vector3<f64>, Vector3<f64>) {
    let p_tip = data.o_m_tip.trans;
    let (mut lin, mut ang) = (Vector3::zeros(), Vector3::zeros());
    for (i, qd) in v.iter().enumerate().take(chain.nv()) {
        let s = data.o_m_i[i].act_motion(&data.s[i]);
        let w: Vector3<f64> = s.fixed_rows::<3>(0).into();
        let l: Vector3<f64> = s.fixed_rows::<3>(3).into();
        lin += (l + w.cross(&p_tip)) * *qd;
        ang += w * *qd;
    }
    (lin, ang)
}

/// World velocity of the point at world position `x` fixed to body `body`,
/// `ẋ = Σ_{i ≤ body} (vᵢ + ωᵢ × x) q̇ᵢ` with `[ωᵢ; vᵢ]` joint i's world-origin motion subspace,
/// from the kinematics already in `data`.
pub fn point_velocity_after_fk(
    data: &ChainData,
    body: usize,
    x: &Vector3<f64>,
    v: &[f64],
) -> Vector3<f64> {
    let mut lin = Vector3::zeros();
    for (i, qd) in v.iter().enumerate().take(body + 1) {
        let s = data.o_m_i[i].act_motion(&data.s[i]);
        let w: Vector3<f64> = s.fixed_rows::<3>(0).into();
        let l: Vector3<f64> = s.fixed_rows::<3>(3).into();
        lin += (l + w.cross(x)) * *qd;
    }
    lin
}

/// Recursive Newton–Euler: `τ = M(q) a + C(q, v) v + g(q) − Jᵀ f_ext`, into `data.tau`.
pub fn rnea<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    f_ext: Option<&Wrench<WorldFrame>>,
) -> &'d DVector<f64> {
    rnea_inner(chain, data, q, Some(v), Some(a), f_ext)
}

/// Bias forces `h(q, v) = C(q, v) v + g(q)`, into `data.tau`.
pub fn bias<'d>(chain: &Chain, data: &'d mut ChainData, q: &[f64], v: &[f64]) -> &'d DVector<f64> {
    rnea_inner(chain, data, q, Some(v), None, None)
}

/// [`bias`] from the kinematics already in `data` (after [`forward_kinematics`] at `q`).
pub fn bias_after_fk<'d>(chain: &Chain, data: &'d mut ChainData, v: &[f64]) -> &'d DVector<f64> {
    rnea_passes(chain, data, Some(v), None, None)
}

/// Generalised gravity `g(q)`, into `data.tau`.
pub fn gravity<'d>(chain: &Chain, data: &'d mut ChainData, q: &[f64]) -> &'d DVector<f64> {
    rnea_inner(chain, data, q, None, None, None)
}

/// RNEA with `None` standing for a zero velocity or acceleration vector.
fn rnea_inner<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    q: &[f64],
    v: Option<&[f64]>,
    a: Option<&[f64]>,
    f_ext: Option<&Wrench<WorldFrame>>,
) -> &'d DVector<f64> {
    forward_kinematics(chain, data, q);
    rnea_passes(chain, data, v, a, f_ext)
}

/// The two RNEA passes over the kinematics in `data`.
fn rnea_passes<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    v: Option<&[f64]>,
    a: Option<&[f64]>,
    f_ext: Option<&Wrench<WorldFrame>>,
) -> &'d DVector<f64> {
    let n = chain.nv();
    // Gravity as a fictitious upward acceleration of the base.
    let a0 = stack(&Vector3::zeros(), &(-chain.gravity));
    for i in 0..n {
        let li = &data.li_m_i[i];
        let s = data.s[i];
        let vj = s * v.map_or(0.0, |v| v[i]);
        let (vp, ap) = if i == 0 {
            (Vector6::zeros(), a0)
        } else {
            (data.v[i - 1], data.a[i - 1])
        };
        let vi = li.inv_act_motion(&vp) + vj;
        let ai = li.inv_act_motion(&ap) + s * a.map_or(0.0, |a| a[i]) + cross_motion(&vi, &vj);
        let body = &chain.bodies[i];
        data.f[i] = body.mul_motion(&ai) + cross_force(&vi, &body.mul_motion(&vi));
        data.v[i] = vi;
        data.a[i] = ai;
    }
    if let Some(w) = f_ext {
        let fe = ee_wrench_in_last_body(w, data);
        data.f[n - 1] -= fe;
    }
    for i in (0..n).rev() {
        data.tau[i] = data.s[i].dot(&data.f[i]);
        if i > 0 {
            let fp = data.li_m_i[i].act_force(&data.f[i]);
            data.f[i - 1] += fp;
        }
    }
    &data.tau
}

/// Composite rigid-body algorithm: the joint-space mass matrix `M(q)` into `data.mass`.
pub fn crba<'d>(chain: &Chain, data: &'d mut ChainData, q: &[f64]) -> &'d DMatrix<f64> {
    forward_kinematics(chain, data, q);
    crba_after_fk(chain, data)
}

/// [`crba`] from the kinematics already in `data` (after [`forward_kinematics`] at `q`).
pub fn crba_after_fk<'d>(chain: &Chain, data: &'d mut ChainData) -> &'d DMatrix<f64> {
    let n = chain.nv();
    data.yc.copy_from_slice(&chain.bodies);
    for i in (0..n).rev() {
        if i > 0 {
            let child = data.yc[i].transformed(&data.li_m_i[i]);
            data.yc[i - 1] = data.yc[i - 1].add(&child);
        }
    }
    for i in 0..n {
        // Force of composite body i moving along joint i, carried down to each ancestor j.
        let mut f = data.yc[i].mul_motion(&data.s[i]);
        data.mass[(i, i)] = data.s[i].dot(&f);
        let mut j = i;
        while j > 0 {
            f = data.li_m_i[j].act_force(&f);
            j -= 1;
            let mji = data.s[j].dot(&f);
            data.mass[(j, i)] = mji;
            data.mass[(i, j)] = mji;
        }
    }
    &data.mass
}

/// `M(q)`, `h(q, v) = C(q, v) v + g(q)` and the end-effector Jacobian together, from the
/// kinematics already in `data` (after [`forward_kinematics`] at `q`), into `data.mass`,
/// `data.tau` and `data.jac`: what a model-based controller needs every cycle.
///
/// One pass in the WORLD frame (Featherstone 2008 §5.3 and §6.2 with every quantity at the
/// world origin, as Pinocchio's world-frame variants): with `Sᵢ` and `Iᵢ` moved to the world
/// once per joint, no per-joint change of frame remains.
/// - forwards, `a₀ = [0; −g]`: `vᵢ = vₚ + Sᵢ q̇ᵢ`, `aᵢ = aₚ + vᵢ × Sᵢ q̇ᵢ`,
///   `fᵢ = Iᵢ aᵢ + vᵢ ×* Iᵢ vᵢ`, and column i of J from `Sᵢ` shifted to the tip;
/// - backwards: `hᵢ = Sᵢᵀ Σ_{k≥i} f_k` (RNEA, eq 5.20 with q̈ = 0) and, with the composite
///   inertia `Iᶜᵢ = Σ_{k≥i} I_k` (a plain sum at the origin), `M_ji = Sⱼᵀ Iᶜᵢ Sᵢ` for j ≤ i
///   (CRBA, eq 6.17).
///
/// It matches [`crba`], [`bias`] and [`jacobian`] to rounding (tests/model_dynamics.rs) at
/// about a third of their combined cost.
pub fn mass_bias_jacobian_after_fk(chain: &Chain, data: &mut ChainData, v: &[f64]) {
    let n = chain.nv();
    assert!(v.len() == n, "{} velocities for {n} joints", v.len());
    // Slices of exactly n elements, so that the loops below carry no bounds checks.
    let bodies = &chain.bodies[..n];
    let s_body = &data.s[..n];
    let o_m_i = &data.o_m_i[..n];
    let s_w = &mut data.s_world[..n];
    let iw = &mut data.iw[..n];
    let f = &mut data.f[..n];
    let jac = &mut data.jac.as_mut_slice()[..6 * n];
    let p_tip = data.o_m_tip.trans;
    let mut vp = Vector6::zeros();
    let mut ap = stack(&Vector3::zeros(), &(-chain.gravity));
    for i in 0..n {
        let s = o_m_i[i].act_motion(&s_body[i]);
        let inertia = OriginInertia::from_body(&bodies[i], &o_m_i[i]);
        let vj = s * v[i];
        let vi = vp + vj;
        let ai = ap + cross_motion(&vi, &vj);
        f[i] = inertia.mul_motion(&ai) + cross_force(&vi, &inertia.mul_motion(&vi));
        let w = Vector3::new(s[0], s[1], s[2]);
        let lin = Vector3::new(s[3], s[4], s[5]) + w.cross(&p_tip);
        let col = &mut jac[6 * i..6 * i + 6];
        col[..3].copy_from_slice(lin.as_slice());
        col[3..].copy_from_slice(w.as_slice());
        s_w[i] = s;
        iw[i] = inertia;
        vp = vi;
        ap = ai;
    }
    let tau = &mut data.tau.as_mut_slice()[..n];
    let mass = &mut data.mass.as_mut_slice()[..n * n];
    let mut composite = OriginInertia::ZERO;
    let mut f_sum = Vector6::zeros();
    for i in (0..n).rev() {
        f_sum += f[i];
        tau[i] = s_w[i].dot(&f_sum);
        composite.add_assign(&iw[i]);
        let fi = composite.mul_motion(&s_w[i]);
        for (j, sj) in s_w[..=i].iter().enumerate() {
            let m = sj.dot(&fi);
            mass[j + n * i] = m;
            mass[i + n * j] = m;
        }
    }
}

/// Articulated-body algorithm: forward dynamics `q̈ = M⁻¹ (τ − h + Jᵀ f_ext)` into `data.ddq`.
pub fn aba<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    f_ext: Option<&Wrench<WorldFrame>>,
) -> &'d DVector<f64> {
    forward_kinematics(chain, data, q);
    aba_after_fk(chain, data, v, tau, f_ext)
}

/// [`aba`] without its forward-kinematics pass: for callers that have just run
/// [`forward_kinematics`] on `data` at the same `q` (e.g. to place contacts), so that it is not
/// done twice. Using stale kinematics gives the dynamics of the old configuration.
///
/// The three ABA passes (Featherstone 2008, §7.3) run in the WORLD frame, as in Featherstone's
/// §7.3 remark and Pinocchio's world-frame variant: with every motion subspace `Sᵢ`, velocity,
/// inertia and force expressed at the world origin, the articulated inertia of a child adds to
/// its parent's without the 6×6 change of frame `ᵢXₚᵀ Iᵃ ᵢXₚ` per joint, which dominated the
/// body-frame version. Per joint i (parent p, `Iᵢ` the body inertia moved to the world):
/// - `vᵢ = vₚ + Sᵢ q̇ᵢ`, `cᵢ = vᵢ × Sᵢ q̇ᵢ`, `pᵢ = vᵢ ×* Iᵢ vᵢ` (minus `f_ext` on the last body);
/// - backwards: `Uᵢ = Iᵃᵢ Sᵢ`, `Dᵢ = Sᵢᵀ Uᵢ`, `uᵢ = τᵢ − Sᵢᵀ pᵃᵢ`,
///   `Iᵃₚ += Iᵃᵢ − Uᵢ Uᵢᵀ / Dᵢ`, `pᵃₚ += pᵃᵢ + (Iᵃᵢ − Uᵢ Uᵢᵀ/Dᵢ) cᵢ + Uᵢ uᵢ / Dᵢ`;
/// - forwards from `a₀ = [0; −g]`: `a'ᵢ = aₚ + cᵢ`, `q̈ᵢ = (uᵢ − Uᵢᵀ a'ᵢ) / Dᵢ`,
///   `aᵢ = a'ᵢ + Sᵢ q̈ᵢ`.
///
/// After it, `data`'s velocity and acceleration buffers hold world-frame values.
pub fn aba_after_fk<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    v: &[f64],
    tau: &[f64],
    f_ext: Option<&Wrench<WorldFrame>>,
) -> &'d DVector<f64> {
    aba_world(chain, data, v, tau, |data| {
        if let Some(w) = f_ext {
            let p = data.o_m_tip.trans;
            let n = data.pa.len();
            data.pa[n - 1] -= stack(&(w.torque + p.cross(&w.force)), &w.force);
        }
    })
}

/// [`aba_after_fk`] with an external spatial force on every body: `f_world[i] = [n_O; f]`, the
/// force on body i and its moment about the world origin, world frame.
pub fn aba_after_fk_bodies<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    v: &[f64],
    tau: &[f64],
    f_world: &[Vector6<f64>],
) -> &'d DVector<f64> {
    debug_assert_eq!(f_world.len(), chain.nv());
    aba_world(chain, data, v, tau, |data| {
        for (pa, f) in data.pa.iter_mut().zip(f_world) {
            *pa -= f;
        }
    })
}

/// The world-frame ABA; `apply_ext` subtracts the external forces from the bias forces.
#[inline(always)]
fn aba_world<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    v: &[f64],
    tau: &[f64],
    apply_ext: impl FnOnce(&mut ChainData),
) -> &'d DVector<f64> {
    let n = chain.nv();
    debug_assert_eq!(v.len(), n);
    debug_assert_eq!(tau.len(), n);
    let mut vp = Vector6::zeros();
    for (i, qd) in v.iter().enumerate().take(n) {
        let o_m_i = &data.o_m_i[i];
        let s = o_m_i.act_motion(&data.s[i]);
        let vj = s * *qd;
        let vi = vp + vj;
        let inertia = chain.bodies[i].transformed(o_m_i);
        data.s_world[i] = s;
        data.c[i] = cross_motion(&vi, &vj);
        data.pa[i] = cross_force(&vi, &inertia.mul_motion(&vi));
        data.ia[i] = inertia.matrix();
        data.v[i] = vi;
        vp = vi;
    }
    apply_ext(data);
    for i in (0..n).rev() {
        let s = data.s_world[i];
        let u_vec = mul6_vec(&data.ia[i], &s);
        let d = s.dot(&u_vec);
        let u = tau[i] - s.dot(&data.pa[i]);
        data.u_vec[i] = u_vec;
        data.d[i] = d;
        data.u[i] = u;
        if i > 0 {
            // Iᵃ − U Uᵀ / D, written out: a generic outer product does not inline.
            let mut ia = data.ia[i];
            for c in 0..6 {
                let uc = u_vec[c] / d;
                for r in 0..6 {
                    ia[(r, c)] -= u_vec[r] * uc;
                }
            }
            let pa = data.pa[i] + mul6_vec(&ia, &data.c[i]) + u_vec * (u / d);
            data.ia[i - 1] += ia;
            data.pa[i - 1] += pa;
        }
    }
    let mut ap = stack(&Vector3::zeros(), &(-chain.gravity));
    for i in 0..n {
        let a_pre = ap + data.c[i];
        let ddq = (data.u[i] - data.u_vec[i].dot(&a_pre)) / data.d[i];
        data.ddq[i] = ddq;
        ap = a_pre + data.s_world[i] * ddq;
        data.a[i] = ap;
    }
    &data.ddq
}

/// Kinetic plus potential energy of the chain at `(q, v)` (potential relative to the world
/// origin, along gravity).
pub fn energy(chain: &Chain, data: &mut ChainData, q: &[f64], v: &[f64]) -> f64 {
    forward_kinematics(chain, data, q);
    let mut e = 0.0;
    let mut vp = Vector6::zeros();
    for (i, qd) in v.iter().enumerate().take(chain.nv()) {
        let vi = data.li_m_i[i].inv_act_motion(&vp) + data.s[i] * *qd;
        let body = &chain.bodies[i];
        e += 0.5 * vi.dot(&body.mul_motion(&vi));
        let com_world = data.o_m_i[i].act_point(&body.com);
        e -= body.mass * chain.gravity.dot(&com_world);
        vp = vi;
    }
    e
}

#[cfg(test)]
mod tests {
    //! The dual arm is planar (parallel axes); these check the algorithms on a chain whose axes
    //! point every way, with rotated joint origins and a prismatic joint.
    use super::*;
    use crate::model::{build, Model};

    const URDF: &str = r#"<robot name="twisted">
      <link name="base"/>
      <link name="a"><inertial><origin xyz="0.1 0.02 -0.03" rpy="0.3 0.2 0.1"/><mass value="1.2"/>
        <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial></link>
      <link name="b"><inertial><origin xyz="0.05 -0.1 0.2" rpy="-0.4 0.1 0.7"/><mass value="0.8"/>
        <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.015" iyz="0" izz="0.012"/></inertial></link>
      <link name="c"><inertial><origin xyz="0.0 0.1 0.05" rpy="0 0 0"/><mass value="0.5"/>
        <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial></link>
      <link name="d"><inertial><origin xyz="0.02 0.0 0.1" rpy="0.5 0 0"/><mass value="0.3"/>
        <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
      <link name="tip"/>
      <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
        <origin xyz="0.1 0.2 0.3" rpy="0.2 -0.3 0.4"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>
      <joint name="j2" type="revolute"><parent link="a"/><child link="b"/>
        <origin xyz="0.3 0 0.05" rpy="1.2 0 0"/><axis xyz="1 1 0"/><limit effort="1" velocity="1"/></joint>
      <joint name="j3" type="prismatic"><parent link="b"/><child link="c"/>
        <origin xyz="0 0.25 0" rpy="0 0.6 0"/><axis xyz="0 0.6 0.8"/><limit effort="1" velocity="1"/></joint>
      <joint name="j4" type="revolute"><parent link="c"/><child link="d"/>
        <origin xyz="0.1 0 0.2" rpy="0 0 -0.9"/><axis xyz="0.3 -0.5 0.8"/><limit effort="1" velocity="1"/></joint>
      <joint name="jt" type="fixed"><parent link="d"/><child link="tip"/><origin xyz="0.05 0.1 0.15" rpy="0.1 0.2 0.3"/></joint>
    </robot>"#;

    fn model() -> Model {
        build(
            "twisted.urdf",
            URDF,
            &[("arm", "tip")],
            crate::model::GRAVITY,
        )
        .unwrap()
    }

    #[test]
    fn aba_inverts_rnea_on_a_spatial_chain() {
        let m = model();
        let c = &m.chains[0];
        let mut d = ChainData::new(c);
        let w =
            Wrench::<WorldFrame>::new(Vector3::new(0.7, -1.3, 2.1), Vector3::new(-0.2, 0.4, 0.15));
        for k in 0..20 {
            let x = k as f64;
            let q: Vec<f64> = (0..4).map(|j| (0.7 * x + 1.3 * j as f64).sin()).collect();
            let v: Vec<f64> = (0..4)
                .map(|j| 2.0 * (0.3 * x - 0.9 * j as f64).cos())
                .collect();
            let tau: Vec<f64> = (0..4).map(|j| (1.1 * x + 0.5 * j as f64).sin()).collect();
            for f in [None, Some(&w)] {
                let ddq = aba(c, &mut d, &q, &v, &tau, f).clone();
                let back = rnea(c, &mut d, &q, &v, ddq.as_slice(), f).clone();
                for j in 0..4 {
                    assert!(
                        (back[j] - tau[j]).abs() < 1e-10,
                        "k {k} j {j}: {} vs {}",
                        back[j],
                        tau[j]
                    );
                }
                // M q̈ = τ − h + Jᵀ w, with CRBA and the Jacobian.
                let mass = crba(c, &mut d, &q).clone();
                let h = bias(c, &mut d, &q, &v).clone();
                let jac = jacobian(c, &mut d, &q).clone();
                let jt_w = f.map_or(DVector::zeros(4), |w| {
                    jac.transpose()
                        * DVector::from_iterator(6, w.force.iter().chain(w.torque.iter()).copied())
                });
                let lhs = &mass * &ddq;
                let rhs = DVector::from_column_slice(&tau) - h + jt_w;
                assert!((lhs - rhs).norm() < 1e-10);
            }
        }
    }

    /// The fused world-frame pass against the body-frame CRBA, RNEA and Jacobian on a chain
    /// with axes every way, rotated origins and a prismatic joint.
    #[test]
    fn fused_pass_matches_crba_bias_and_jacobian() {
        let m = model();
        let c = &m.chains[0];
        let mut d = ChainData::new(c);
        for k in 0..20 {
            let x = k as f64;
            let q: Vec<f64> = (0..4).map(|j| (0.9 * x + 0.7 * j as f64).sin()).collect();
            let v: Vec<f64> = (0..4)
                .map(|j| 3.0 * (0.4 * x - 1.1 * j as f64).cos())
                .collect();
            let mass = crba(c, &mut d, &q).clone();
            let h = bias(c, &mut d, &q, &v).clone();
            let jac = jacobian(c, &mut d, &q).clone();
            forward_kinematics(c, &mut d, &q);
            mass_bias_jacobian_after_fk(c, &mut d, &v);
            assert!((&d.mass - &mass).amax() < 1e-12, "k {k}: M");
            assert!((&d.tau - &h).amax() < 1e-12, "k {k}: h");
            assert!((&d.jac - &jac).amax() < 1e-12, "k {k}: J");
        }
    }

    #[test]
    fn ee_velocity_after_fk_is_j_qdot() {
        let m = model();
        let c = &m.chains[0];
        let mut d = ChainData::new(c);
        let q = [0.3, -0.7, 0.1, 1.2];
        let v = [0.5, -1.0, 0.3, 2.0];
        let jac = jacobian(c, &mut d, &q).clone();
        let (lin, ang) = ee_velocity_after_fk(c, &d, &v);
        let twist = jac * DVector::from_column_slice(&v);
        assert!((twist.fixed_rows::<3>(0) - lin).norm() < 1e-12);
        assert!((twist.fixed_rows::<3>(3) - ang).norm() < 1e-12);
        forward_kinematics(c, &mut d, &[0.0; 4]);
        let j0 = jacobian(c, &mut d, &[0.0; 4]).clone();
        forward_kinematics(c, &mut d, &[0.0; 4]);
        assert_eq!(jacobian_after_fk(c, &mut d).clone(), j0);
    }
}
