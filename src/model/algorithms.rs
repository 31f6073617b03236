//! Rigid-body algorithms over a serial chain (Featherstone 2008, ch. 5–7), in body-local
//! frames as Pinocchio does them. Each writes into [`ChainData`] and allocates nothing.

use super::spatial::{cross_force, cross_motion, stack, Pose};
use super::{Chain, ChainData};
use nalgebra::{DMatrix, DVector, Vector3, Vector6};

/// A wrench acting on the end effector: `force` applied at the end-effector frame's origin and
/// a pure `torque`, both expressed in the world frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EeWrench {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
}

impl EeWrench {
    pub const ZERO: EeWrench = EeWrench {
        force: Vector3::new(0.0, 0.0, 0.0),
        torque: Vector3::new(0.0, 0.0, 0.0),
    };

    /// The wrench as a spatial force on the last body, in that body's frame. Needs the
    /// kinematics of `data` to be current.
    fn in_last_body(&self, data: &ChainData) -> Vector6<f64> {
        let p = data.o_m_tip.trans;
        // Moment about the world origin, then into the body frame.
        let world = stack(&(self.torque + p.cross(&self.force)), &self.force);
        data.o_m_i[data.o_m_i.len() - 1].inv_act_force(&world)
    }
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

/// Recursive Newton–Euler: `τ = M(q) a + C(q, v) v + g(q) − Jᵀ f_ext`, into `data.tau`.
pub fn rnea<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    q: &[f64],
    v: &[f64],
    a: &[f64],
    f_ext: Option<&EeWrench>,
) -> &'d DVector<f64> {
    rnea_inner(chain, data, q, Some(v), Some(a), f_ext)
}

/// Bias forces `h(q, v) = C(q, v) v + g(q)`, into `data.tau`.
pub fn bias<'d>(chain: &Chain, data: &'d mut ChainData, q: &[f64], v: &[f64]) -> &'d DVector<f64> {
    rnea_inner(chain, data, q, Some(v), None, None)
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
    f_ext: Option<&EeWrench>,
) -> &'d DVector<f64> {
    let n = chain.nv();
    forward_kinematics(chain, data, q);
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
        let fe = w.in_last_body(data);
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
    let n = chain.nv();
    forward_kinematics(chain, data, q);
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

/// Articulated-body algorithm: forward dynamics `q̈ = M⁻¹ (τ − h + Jᵀ f_ext)` into `data.ddq`.
pub fn aba<'d>(
    chain: &Chain,
    data: &'d mut ChainData,
    q: &[f64],
    v: &[f64],
    tau: &[f64],
    f_ext: Option<&EeWrench>,
) -> &'d DVector<f64> {
    let n = chain.nv();
    forward_kinematics(chain, data, q);
    for i in 0..n {
        let li = &data.li_m_i[i];
        let s = data.s[i];
        let vj = s * v[i];
        let vp = if i == 0 { Vector6::zeros() } else { data.v[i - 1] };
        let vi = li.inv_act_motion(&vp) + vj;
        let body = &chain.bodies[i];
        data.c[i] = cross_motion(&vi, &vj);
        data.ia[i] = body.matrix();
        data.pa[i] = cross_force(&vi, &body.mul_motion(&vi));
        data.v[i] = vi;
    }
    if let Some(w) = f_ext {
        let fe = w.in_last_body(data);
        data.pa[n - 1] -= fe;
    }
    for i in (0..n).rev() {
        let s = data.s[i];
        let u_vec = data.ia[i] * s;
        let d = s.dot(&u_vec);
        let u = tau[i] - s.dot(&data.pa[i]);
        data.u_vec[i] = u_vec;
        data.d[i] = d;
        data.u[i] = u;
        if i > 0 {
            let ia = data.ia[i] - u_vec * (u_vec.transpose() / d);
            let pa = data.pa[i] + ia * data.c[i] + u_vec * (u / d);
            let x = data.li_m_i[i].inv_motion_matrix();
            let ia_parent = x.transpose() * ia * x;
            data.ia[i - 1] += ia_parent;
            let pa_parent = data.li_m_i[i].act_force(&pa);
            data.pa[i - 1] += pa_parent;
        }
    }
    let a0 = stack(&Vector3::zeros(), &(-chain.gravity));
    for i in 0..n {
        let ap = if i == 0 { a0 } else { data.a[i - 1] };
        let a_pre = data.li_m_i[i].inv_act_motion(&ap) + data.c[i];
        let ddq = (data.u[i] - data.u_vec[i].dot(&a_pre)) / data.d[i];
        data.ddq[i] = ddq;
        data.a[i] = a_pre + data.s[i] * ddq;
    }
    &data.ddq
}

/// Kinetic plus potential energy of the chain at `(q, v)` (potential relative to the world
/// origin, along gravity).
pub fn energy(chain: &Chain, data: &mut ChainData, q: &[f64], v: &[f64]) -> f64 {
    forward_kinematics(chain, data, q);
    let mut e = 0.0;
    let mut vp = Vector6::zeros();
    for i in 0..chain.nv() {
        let vi = data.li_m_i[i].inv_act_motion(&vp) + data.s[i] * v[i];
        let body = &chain.bodies[i];
        e += 0.5 * vi.dot(&body.mul_motion(&vi));
        let com_world = data.o_m_i[i].act_point(&body.com);
        e -= body.mass * chain.gravity.dot(&com_world);
        vp = vi;
    }
    e
}
