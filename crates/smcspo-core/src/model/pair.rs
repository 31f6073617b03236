//! Two arms with the same number of joints in lockstep: forward kinematics, the
//! articulated-body algorithm (the simulator) and the M, h, J pass (the controller) of both at
//! once, every quantity a pair [`F2`] (arm a, arm b).
//!
//! Why: the simulator evaluates every arm at every RK4 stage, the controller every cycle. One arm's recursion is scalar
//! code over 3-vectors, which two-wide SIMD serves badly (cross products, 3×3 products: more
//! shuffles than arithmetic). Two arms side by side make each scalar operation of one arm one
//! two-wide operation of both (SSE2, in every x86-64), with nothing to shuffle, so a dual-arm
//! robot costs much less than two arms. The joint kinds may differ between the two arms; only
//! their number must match.
//!
//! The algorithms are [`super::forward_kinematics`], [`super::aba_after_fk_bodies`] (the
//! three world-frame ABA passes, Featherstone 2008 §7.3) and
//! [`super::mass_bias_jacobian_after_fk`] operation for operation (the articulated inertia
//! carried from child to parent instead of stored per body): each lane is rounded as its arm
//! alone would be, so results equal the single-arm ones to the bit (tests below) and no figure
//! of the simulator or the controller changes with pairing. Zero terms that cannot change a sum
//! (a revolute joint's linear axis) are left out: that can only change the sign of a zero.

use super::spatial::Pose;
use super::{Chain, ChainData, JointKind};
use nalgebra::{Matrix3, Vector3, Vector6};

pub use lanes::F2;

/// Two f64 lanes, one per arm; every operation is per lane (IEEE, as the scalar would be). On
/// x86-64 an SSE2 register, so that the compiler keeps each operation two-wide instead of
/// regrouping lanes of neighbouring values into wider vectors with shuffles in between.
#[cfg(target_arch = "x86_64")]
mod lanes {
    // SAFETY (every `unsafe` below): the intrinsics are SSE2, which every x86-64 CPU has (it is
    // in the target's baseline); none touches memory.
    use std::arch::x86_64::*;
    use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

    #[derive(Clone, Copy, Debug)]
    pub struct F2(__m128d);

    impl F2 {
        // SAFETY: `__m128d` is two f64, for which every bit pattern is valid.
        pub const ZERO: F2 = F2(unsafe { std::mem::transmute::<[f64; 2], __m128d>([0.0; 2]) });

        #[inline(always)]
        pub fn new(a: f64, b: f64) -> F2 {
            F2(unsafe { _mm_set_pd(b, a) })
        }

        #[inline(always)]
        pub fn splat(x: f64) -> F2 {
            F2(unsafe { _mm_set1_pd(x) })
        }

        #[inline(always)]
        pub fn lane(self, l: usize) -> f64 {
            unsafe {
                if l == 0 {
                    _mm_cvtsd_f64(self.0)
                } else {
                    _mm_cvtsd_f64(_mm_unpackhi_pd(self.0, self.0))
                }
            }
        }
    }

    macro_rules! lanewise {
        ($tr:ident, $f:ident, $intr:ident, $tra:ident, $fa:ident) => {
            impl $tr for F2 {
                type Output = F2;
                #[inline(always)]
                fn $f(self, o: F2) -> F2 {
                    F2(unsafe { $intr(self.0, o.0) })
                }
            }
            impl $tra for F2 {
                #[inline(always)]
                fn $fa(&mut self, o: F2) {
                    self.0 = unsafe { $intr(self.0, o.0) };
                }
            }
        };
    }
    lanewise!(Add, add, _mm_add_pd, AddAssign, add_assign);
    lanewise!(Sub, sub, _mm_sub_pd, SubAssign, sub_assign);
    lanewise!(Mul, mul, _mm_mul_pd, MulAssign, mul_assign);
    lanewise!(Div, div, _mm_div_pd, DivAssign, div_assign);

    impl Neg for F2 {
        type Output = F2;
        /// The sign bit flipped, as a scalar `-x`.
        #[inline(always)]
        fn neg(self) -> F2 {
            F2(unsafe { _mm_xor_pd(self.0, _mm_set1_pd(-0.0)) })
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod lanes {
    use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

    #[derive(Clone, Copy, Debug)]
    pub struct F2([f64; 2]);

    impl F2 {
        pub const ZERO: F2 = F2([0.0; 2]);

        #[inline(always)]
        pub fn new(a: f64, b: f64) -> F2 {
            F2([a, b])
        }

        #[inline(always)]
        pub fn splat(x: f64) -> F2 {
            F2([x, x])
        }

        #[inline(always)]
        pub fn lane(self, l: usize) -> f64 {
            self.0[l]
        }
    }

    macro_rules! lanewise {
        ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
            impl $tr for F2 {
                type Output = F2;
                #[inline(always)]
                fn $f(self, o: F2) -> F2 {
                    F2([self.0[0] $op o.0[0], self.0[1] $op o.0[1]])
                }
            }
            impl $tra for F2 {
                #[inline(always)]
                fn $fa(&mut self, o: F2) {
                    *self = *self $op o;
                }
            }
        };
    }
    lanewise!(Add, add, +, AddAssign, add_assign);
    lanewise!(Sub, sub, -, SubAssign, sub_assign);
    lanewise!(Mul, mul, *, MulAssign, mul_assign);
    lanewise!(Div, div, /, DivAssign, div_assign);

    impl Neg for F2 {
        type Output = F2;
        #[inline(always)]
        fn neg(self) -> F2 {
            F2([-self.0[0], -self.0[1]])
        }
    }
}

type V3 = [F2; 3];
/// Column-major: `m[3 c + r]`.
type M3 = [F2; 9];
/// `[angular; linear]`.
type V6 = [F2; 6];

/// `[f(0), …, f(N − 1)]`, always inlined (`std::array::from_fn` is not, and a call out of the
/// AVX copies would run without AVX).
#[inline(always)]
fn arr<const N: usize>(f: impl Fn(usize) -> F2) -> [F2; N] {
    let mut out = [F2::ZERO; N];
    for (k, o) in out.iter_mut().enumerate() {
        *o = f(k);
    }
    out
}

#[inline(always)]
fn cross(a: &V3, b: &V3) -> V3 {
    // nalgebra's order, so that results match the scalar code to the bit.
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
fn add3(a: &V3, b: &V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// `m v` ([`super::spatial::mul3_vec`]'s order).
#[inline(always)]
fn mul3_vec(m: &M3, v: &V3) -> V3 {
    [
        m[0] * v[0] + m[3] * v[1] + m[6] * v[2],
        m[1] * v[0] + m[4] * v[1] + m[7] * v[2],
        m[2] * v[0] + m[5] * v[1] + m[8] * v[2],
    ]
}

/// `a b` ([`super::spatial::mul3`]'s order).
#[inline(always)]
fn mul3(a: &M3, b: &M3) -> M3 {
    let mut out = [F2::ZERO; 9];
    for c in 0..3 {
        for r in 0..3 {
            out[3 * c + r] = a[r] * b[3 * c] + a[3 + r] * b[3 * c + 1] + a[6 + r] * b[3 * c + 2];
        }
    }
    out
}

/// A joint's motion subspace moved to the world origin, `[R ω; R v + t × R ω]` as
/// `Pose::act_motion` forms it, and `R ω`. A revolute joint's `v` is zero: its product is left
/// out, which could only change the sign of a zero.
#[inline(always)]
fn subspace_world(r: &M3, t: &V3, s_body: &V6, revolute: bool) -> (V3, V6) {
    let (sw, sv) = split(s_body);
    let w = mul3_vec(r, &sw);
    let tw = cross(t, &w);
    let s = if revolute {
        join(&w, &tw)
    } else {
        join(&w, &add3(&mul3_vec(r, &sv), &tw))
    };
    (w, s)
}

/// `a bᵀ`, summed as `mul3(a, bᵀ)` would.
#[inline(always)]
fn mul3_bt(a: &M3, b: &M3) -> M3 {
    let mut out = [F2::ZERO; 9];
    for c in 0..3 {
        for r in 0..3 {
            out[3 * c + r] = a[r] * b[c] + a[3 + r] * b[3 + c] + a[6 + r] * b[6 + c];
        }
    }
    out
}

#[inline(always)]
fn dot6(a: &V6, b: &V6) -> F2 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

#[inline(always)]
fn split(x: &V6) -> (V3, V3) {
    ([x[0], x[1], x[2]], [x[3], x[4], x[5]])
}

#[inline(always)]
fn join(a: &V3, b: &V3) -> V6 {
    [a[0], a[1], a[2], b[0], b[1], b[2]]
}

fn pack3(a: &Vector3<f64>, b: &Vector3<f64>) -> V3 {
    std::array::from_fn(|k| F2::new(a[k], b[k]))
}

fn pack33(a: &Matrix3<f64>, b: &Matrix3<f64>) -> M3 {
    let (a, b) = (a.as_slice(), b.as_slice());
    std::array::from_fn(|k| F2::new(a[k], b[k]))
}

fn pack6(a: &Vector6<f64>, b: &Vector6<f64>) -> V6 {
    std::array::from_fn(|k| F2::new(a[k], b[k]))
}

#[inline(always)]
fn lane_pose(rot: &M3, trans: &V3, l: usize) -> Pose {
    let r: [f64; 9] = std::array::from_fn(|k| rot[k].lane(l));
    Pose {
        rot: Matrix3::from_column_slice(&r),
        trans: Vector3::new(trans[0].lane(l), trans[1].lane(l), trans[2].lane(l)),
    }
}

/// Two chains of one model packed side by side (built once; the chains' bodies must not change
/// afterwards, as in the simulator, whose model is fixed when the world is built).
#[derive(Clone, Debug)]
pub struct ChainPair {
    /// The two chains' indices in the model.
    pub arms: [usize; 2],
    n: usize,
    /// Body pose in the parent: `R(q) = A + cos q · B + sin q · C`, `t(q) = A (q t₁) + t₀`
    /// (revolute: the Rodrigues terms of [`super::Joint`], t₁ = 0; prismatic: A the placement,
    /// B = C = 0, t₁ the axis), in the scalar code's order of operations.
    rot: Vec<[M3; 3]>,
    t0: Vec<V3>,
    t1: Vec<V3>,
    revolute: Vec<[bool; 2]>,
    /// Motion subspace in the body frame.
    s: Vec<V6>,
    mass: Vec<F2>,
    com: Vec<V3>,
    inertia_com: Vec<M3>,
    tip_rot: M3,
    tip_trans: V3,
    gravity: V3,
}

impl ChainPair {
    /// `None` unless the two chains have the same number of joints and the same gravity.
    pub fn new(arms: [usize; 2], a: &Chain, b: &Chain) -> Option<ChainPair> {
        if a.nv() != b.nv() || a.gravity != b.gravity {
            return None;
        }
        let n = a.nv();
        let terms = |c: &Chain, i: usize| -> ([Matrix3<f64>; 3], Vector3<f64>, Vector3<f64>) {
            let j = &c.joints[i];
            match j.kind {
                JointKind::Revolute => {
                    let [p_perp, pk, paa] = j.rodrigues;
                    ([paa, p_perp, pk], j.placement.trans, Vector3::zeros())
                }
                JointKind::Prismatic => (
                    [j.placement.rot, Matrix3::zeros(), Matrix3::zeros()],
                    j.placement.trans,
                    j.axis.into_inner(),
                ),
            }
        };
        let mut pair = ChainPair {
            arms,
            n,
            rot: Vec::with_capacity(n),
            t0: Vec::with_capacity(n),
            t1: Vec::with_capacity(n),
            revolute: Vec::with_capacity(n),
            s: Vec::with_capacity(n),
            mass: Vec::with_capacity(n),
            com: Vec::with_capacity(n),
            inertia_com: Vec::with_capacity(n),
            tip_rot: pack33(&a.tip.rot, &b.tip.rot),
            tip_trans: pack3(&a.tip.trans, &b.tip.trans),
            gravity: pack3(&a.gravity, &b.gravity),
        };
        for i in 0..n {
            let (ra, ta, ua) = terms(a, i);
            let (rb, tb, ub) = terms(b, i);
            pair.rot
                .push(std::array::from_fn(|k| pack33(&ra[k], &rb[k])));
            pair.t0.push(pack3(&ta, &tb));
            pair.t1.push(pack3(&ua, &ub));
            pair.revolute.push([
                a.joints[i].kind == JointKind::Revolute,
                b.joints[i].kind == JointKind::Revolute,
            ]);
            pair.s
                .push(pack6(&a.joints[i].subspace(), &b.joints[i].subspace()));
            let (ba, bb) = (&a.bodies[i], &b.bodies[i]);
            pair.mass.push(F2::new(ba.mass, bb.mass));
            pair.com.push(pack3(&ba.com, &bb.com));
            pair.inertia_com
                .push(pack33(&ba.inertia_com, &bb.inertia_com));
        }
        Some(pair)
    }

    pub fn nv(&self) -> usize {
        self.n
    }

    /// Slices of exactly `n` (so that loops over them carry no bounds checks).
    #[inline(always)]
    fn bodies(&self) -> Bodies<'_> {
        let n = self.n;
        Bodies {
            rev: &self.revolute[..n],
            s: &self.s[..n],
            mass: &self.mass[..n],
            com: &self.com[..n],
            inertia_com: &self.inertia_com[..n],
        }
    }

    /// Take the two chains' body inertias again (after a locked joint moved or a payload was
    /// set: what [`super::Model::set_locked`] and [`super::Model::set_payloads`] change);
    /// allocates nothing. The chains must be the ones the pair was built from.
    pub fn refresh_bodies(&mut self, a: &Chain, b: &Chain) {
        debug_assert!(a.nv() == self.n && b.nv() == self.n);
        for i in 0..self.n {
            let (ba, bb) = (&a.bodies[i], &b.bodies[i]);
            self.mass[i] = F2::new(ba.mass, bb.mass);
            self.com[i] = pack3(&ba.com, &bb.com);
            self.inertia_com[i] = pack33(&ba.inertia_com, &bb.inertia_com);
        }
    }
}

/// [`ChainPair`]'s joints and bodies, per joint: revolute (per arm), `S` in the body frame, mass,
/// centre of mass and rotational inertia about it in the body frame.
struct Bodies<'a> {
    rev: &'a [[bool; 2]],
    s: &'a [V6],
    mass: &'a [F2],
    com: &'a [V3],
    inertia_com: &'a [M3],
}

/// The arms of a model paired for [`forward_kinematics_pair`] and the algorithms after it: in
/// order, each with the next unpaired arm of as many joints; an arm left over is on its own.
#[derive(Clone, Debug, Default)]
pub struct Pairs {
    pub pairs: Vec<(ChainPair, PairData)>,
    /// Each arm's pair, or `None`.
    pub of: Vec<Option<usize>>,
}

impl Pairs {
    pub fn new(chains: &[Chain]) -> Pairs {
        let mut p = Pairs {
            pairs: Vec::new(),
            of: vec![None; chains.len()],
        };
        for a in 0..chains.len() {
            if p.of[a].is_some() {
                continue;
            }
            for b in a + 1..chains.len() {
                if p.of[b].is_some() {
                    continue;
                }
                if let Some(pr) = ChainPair::new([a, b], &chains[a], &chains[b]) {
                    p.of[a] = Some(p.pairs.len());
                    p.of[b] = Some(p.pairs.len());
                    let pd = PairData::new(&pr);
                    p.pairs.push((pr, pd));
                    break;
                }
            }
        }
        p
    }

    /// [`ChainPair::refresh_bodies`] for every pair, after the chains' bodies changed.
    pub fn refresh(&mut self, chains: &[Chain]) {
        for (pr, _) in &mut self.pairs {
            let [a, b] = pr.arms;
            pr.refresh_bodies(&chains[a], &chains[b]);
        }
    }
}

/// Workspace of [`ChainPair`]'s algorithms (allocated once).
#[derive(Clone, Debug)]
pub struct PairData {
    /// The last [`forward_kinematics_pair`]: body poses and the tip pose in the world.
    o_rot: Vec<M3>,
    o_trans: Vec<V3>,
    tip_rot: M3,
    tip_trans: V3,
    /// Per body, scratch of the passes after it: `Sᵢ` at the world origin; the ABA's `cᵢ`,
    /// `pᵃᵢ` (the M, h, J pass: `fᵢ`), the inertia in world axes (ABA: centre of mass and
    /// `I_c`; the M, h, J pass: first moment and `I_O`), `Uᵢ`, `Dᵢ`, `uᵢ`.
    s_world: Vec<V6>,
    c: Vec<V6>,
    pa: Vec<V6>,
    com: Vec<V3>,
    inertia_com: Vec<M3>,
    u_vec: Vec<V6>,
    d: Vec<F2>,
    u: Vec<F2>,
    /// `sin qᵢ`, `cos qᵢ` (0 for a prismatic joint), taken before the poses are built.
    sin: Vec<F2>,
    cos: Vec<F2>,
}

impl PairData {
    pub fn new(pair: &ChainPair) -> PairData {
        let n = pair.n;
        PairData {
            o_rot: vec![[F2::ZERO; 9]; n],
            o_trans: vec![[F2::ZERO; 3]; n],
            tip_rot: [F2::ZERO; 9],
            tip_trans: [F2::ZERO; 3],
            s_world: vec![[F2::ZERO; 6]; n],
            c: vec![[F2::ZERO; 6]; n],
            pa: vec![[F2::ZERO; 6]; n],
            com: vec![[F2::ZERO; 3]; n],
            inertia_com: vec![[F2::ZERO; 9]; n],
            u_vec: vec![[F2::ZERO; 6]; n],
            d: vec![F2::ZERO; n],
            sin: vec![F2::ZERO; n],
            cos: vec![F2::ZERO; n],
            u: vec![F2::ZERO; n],
        }
    }
}

/// Forward kinematics of both arms at `q = [q_a, q_b]` into `pd`: the world poses of the
/// bodies and of the tip, equal to the bit to what [`super::forward_kinematics`] gives
/// ([`write_poses`] puts them into an arm's [`ChainData`]).
pub fn forward_kinematics_pair(pair: &ChainPair, pd: &mut PairData, q: [&[f64]; 2]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, checked just above.
        return unsafe { fk_avx(pair, pd, q) };
    }
    fk_impl(pair, pd, q)
}

/// Arm `lane`'s (0: a, 1: b) world poses of the last [`forward_kinematics_pair`] into
/// `data.o_m_i` and `data.o_m_tip` (`li_m_i`, which no world-frame algorithm reads, is left as
/// it was).
pub fn write_poses(pair: &ChainPair, pd: &PairData, lane: usize, data: &mut ChainData) {
    let n = pair.n;
    for (o, (r, t)) in data.o_m_i[..n]
        .iter_mut()
        .zip(pd.o_rot[..n].iter().zip(&pd.o_trans[..n]))
    {
        *o = lane_pose(r, t, lane);
    }
    data.o_m_tip = lane_pose(&pd.tip_rot, &pd.tip_trans, lane);
}

/// The same code with AVX's three-operand encoding: no register copies before each operation,
/// about a third fewer instructions. AVX only, no FMA, so that every result is rounded as on
/// SSE2 (to the bit: tested).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn fk_avx(pair: &ChainPair, pd: &mut PairData, q: [&[f64]; 2]) {
    fk_impl(pair, pd, q)
}

#[inline(always)]
fn fk_impl(pair: &ChainPair, pd: &mut PairData, q: [&[f64]; 2]) {
    let n = pair.n;
    assert!(q[0].len() == n && q[1].len() == n, "pair FK: {n} joints");
    let (rot, t0, t1, rev) = (
        &pair.rot[..n],
        &pair.t0[..n],
        &pair.t1[..n],
        &pair.revolute[..n],
    );
    let (o_rot, o_trans) = (&mut pd.o_rot[..n], &mut pd.o_trans[..n]);
    // The sines and cosines first: a call clobbers every vector register, so none is made while
    // the poses below are live.
    let (sin, cos) = (&mut pd.sin[..n], &mut pd.cos[..n]);
    for i in 0..n {
        let sc = |l: usize| {
            if rev[i][l] {
                q[l][i].sin_cos()
            } else {
                (0.0, 0.0)
            }
        };
        let ((sa, ca), (sb, cb)) = (sc(0), sc(1));
        sin[i] = F2::new(sa, sb);
        cos[i] = F2::new(ca, cb);
    }
    let mut p_rot: M3 = std::array::from_fn(|k| F2::splat(if k % 4 == 0 { 1.0 } else { 0.0 }));
    let mut p_trans: V3 = [F2::ZERO; 3];
    for i in 0..n {
        let qi = F2::new(q[0][i], q[1][i]);
        let (s, c) = (sin[i], cos[i]);
        let [a, b, k] = &rot[i];
        let li_rot: M3 = arr(|e| a[e] + c * b[e] + s * k[e]);
        let li_trans = if rev[i] == [true; 2] {
            t0[i]
        } else {
            let along: V3 = arr(|e| t1[i][e] * qi);
            add3(&mul3_vec(a, &along), &t0[i])
        };
        // Compose as Pose::compose does: R = Rₚ R_l, t = Rₚ t_l + tₚ.
        let trans = add3(&mul3_vec(&p_rot, &li_trans), &p_trans);
        p_rot = mul3(&p_rot, &li_rot);
        p_trans = trans;
        o_rot[i] = p_rot;
        o_trans[i] = p_trans;
    }
    pd.tip_trans = add3(&mul3_vec(&p_rot, &pair.tip_trans), &p_trans);
    pd.tip_rot = mul3(&p_rot, &pair.tip_rot);
}

/// `M(q)`, `h(q, v)` and the end-effector Jacobian of both arms from the kinematics of the
/// last [`forward_kinematics_pair`] on `pd`, into each arm's `data.mass`, `data.tau` and
/// `data.jac`: [`super::mass_bias_jacobian_after_fk`] operation for operation (to the bit).
pub fn mass_bias_jacobian_pair(
    pair: &ChainPair,
    pd: &mut PairData,
    v: [&[f64]; 2],
    data: [&mut ChainData; 2],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, checked just above.
        return unsafe { mbj_avx(pair, pd, v, data) };
    }
    mbj_impl(pair, pd, v, data)
}

/// [`mass_bias_jacobian_pair`] with AVX (see [`fk_avx`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn mbj_avx(pair: &ChainPair, pd: &mut PairData, v: [&[f64]; 2], data: [&mut ChainData; 2]) {
    mbj_impl(pair, pd, v, data)
}

#[inline(always)]
fn mbj_impl(pair: &ChainPair, pd: &mut PairData, v: [&[f64]; 2], data: [&mut ChainData; 2]) {
    let n = pair.n;
    assert!(
        v[0].len() == n && v[1].len() == n,
        "pair M, h, J: {n} joints"
    );
    let Bodies {
        rev,
        s: s_body,
        mass: mass_b,
        com: com_b,
        inertia_com: ic_b,
    } = pair.bodies();
    let (o_rot, o_trans) = (&pd.o_rot[..n], &pd.o_trans[..n]);
    // Per body: Sᵢ (s_world), fᵢ (pa), and the inertia at the origin: h (com), I_O (inertia_com).
    let (s_w, f, h_w, io_w) = (
        &mut pd.s_world[..n],
        &mut pd.pa[..n],
        &mut pd.com[..n],
        &mut pd.inertia_com[..n],
    );
    let [da, db] = data;
    let p_tip = pd.tip_trans;
    let g = &pair.gravity;
    let mut vp: V6 = [F2::ZERO; 6];
    let mut ap: V6 = [F2::ZERO, F2::ZERO, F2::ZERO, -g[0], -g[1], -g[2]];
    for i in 0..n {
        let (r, t) = (&o_rot[i], &o_trans[i]);
        let (w, s) = subspace_world(r, t, &s_body[i], rev[i] == [true; 2]);
        // OriginInertia::from_body: c = R c_b + t, I_O = (R I_b) Rᵀ + m ([c·c] 1 − c cᵀ).
        let m = mass_b[i];
        let c = add3(&mul3_vec(r, &com_b[i]), t);
        let tr = mul3(r, &ic_b[i]);
        let cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        let mut io = [F2::ZERO; 9];
        for col in 0..3 {
            for row in 0..=col {
                let x = tr[row] * r[col] + tr[3 + row] * r[3 + col] + tr[6 + row] * r[6 + col];
                let diag = if row == col { cc } else { F2::ZERO };
                let e = x + m * (diag - c[row] * c[col]);
                io[3 * col + row] = e;
                io[3 * row + col] = e;
            }
        }
        let h: V3 = arr(|k| c[k] * m);
        let qd = F2::new(v[0][i], v[1][i]);
        let vj: V6 = arr(|k| s[k] * qd);
        let vi: V6 = arr(|k| vp[k] + vj[k]);
        let (wi, vo) = split(&vi);
        let (wj, vjl) = split(&vj);
        let cm = join(&cross(&wi, &wj), &add3(&cross(&wi, &vjl), &cross(&vo, &wj)));
        let ai: V6 = arr(|k| ap[k] + cm[k]);
        // fᵢ = Iᵢ aᵢ + vᵢ ×* Iᵢ vᵢ, with I v = [I_O ω + h × v_O; m v_O + ω × h].
        let mul_motion = |x: &V6| -> V6 {
            let (xw, xv) = split(x);
            join(
                &add3(&mul3_vec(&io, &xw), &cross(&h, &xv)),
                &add3(&arr(|k| xv[k] * m), &cross(&xw, &h)),
            )
        };
        let ia_ = mul_motion(&ai);
        let iv = mul_motion(&vi);
        let (ivn, ivf) = split(&iv);
        let cf = join(
            &add3(&cross(&wi, &ivn), &cross(&vo, &ivf)),
            &cross(&wi, &ivf),
        );
        f[i] = arr(|k| ia_[k] + cf[k]);
        // Column i of J: [Sᵥ + ω × p_tip; ω].
        let lin = add3(&[s[3], s[4], s[5]], &cross(&w, &p_tip));
        for (l, d) in [(0, &mut *da), (1, &mut *db)] {
            let col = &mut d.jac.as_mut_slice()[6 * i..6 * i + 6];
            for k in 0..3 {
                col[k] = lin[k].lane(l);
                col[3 + k] = w[k].lane(l);
            }
        }
        s_w[i] = s;
        h_w[i] = h;
        io_w[i] = io;
        vp = vi;
        ap = ai;
    }
    // Backwards: hᵢ = Sᵢᵀ Σ_{k≥i} f_k, and M_ji = Sⱼᵀ Iᶜᵢ Sᵢ with Iᶜᵢ = Σ_{k≥i} I_k.
    let (mut c_m, mut c_h, mut c_io) = (F2::ZERO, [F2::ZERO; 3], [F2::ZERO; 9]);
    let mut f_sum: V6 = [F2::ZERO; 6];
    for i in (0..n).rev() {
        for k in 0..6 {
            f_sum[k] += f[i][k];
        }
        let si = &s_w[i];
        let tau_i = dot6(si, &f_sum);
        da.tau[i] = tau_i.lane(0);
        db.tau[i] = tau_i.lane(1);
        c_m += mass_b[i];
        for k in 0..3 {
            c_h[k] += h_w[i][k];
        }
        for k in 0..9 {
            c_io[k] += io_w[i][k];
        }
        let (sw, sv) = split(si);
        let fi = join(
            &add3(&mul3_vec(&c_io, &sw), &cross(&c_h, &sv)),
            &add3(&arr(|k| sv[k] * c_m), &cross(&sw, &c_h)),
        );
        for (j, sj) in s_w[..=i].iter().enumerate() {
            let m = dot6(sj, &fi);
            for (l, d) in [(0, &mut *da), (1, &mut *db)] {
                let mass = d.mass.as_mut_slice();
                mass[j + n * i] = m.lane(l);
                mass[i + n * j] = m.lane(l);
            }
        }
    }
}

/// The articulated-body algorithm of both arms from the kinematics of the last
/// [`forward_kinematics_pair`] on `pd`: `q̈ = M⁻¹ (τ − h + Σ Jᵢᵀ fᵢ)` per arm into `ddq`, with
/// `f_world[l]` the external spatial force on each body of arm l (`[n_O; f]`, moment about the
/// world origin, world frame, as [`super::aba_after_fk_bodies`]), or `None`.
pub fn aba_pair(
    pair: &ChainPair,
    pd: &mut PairData,
    v: [&[f64]; 2],
    tau: [&[f64]; 2],
    f_world: [Option<&[Vector6<f64>]>; 2],
    ddq: [&mut [f64]; 2],
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU has AVX, checked just above.
        return unsafe { aba_avx(pair, pd, v, tau, f_world, ddq) };
    }
    aba_impl(pair, pd, v, tau, f_world, ddq)
}

/// [`aba_pair`] with AVX (see [`fk_avx`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn aba_avx(
    pair: &ChainPair,
    pd: &mut PairData,
    v: [&[f64]; 2],
    tau: [&[f64]; 2],
    f_world: [Option<&[Vector6<f64>]>; 2],
    ddq: [&mut [f64]; 2],
) {
    aba_impl(pair, pd, v, tau, f_world, ddq)
}

#[inline(always)]
fn aba_impl(
    pair: &ChainPair,
    pd: &mut PairData,
    v: [&[f64]; 2],
    tau: [&[f64]; 2],
    f_world: [Option<&[Vector6<f64>]>; 2],
    ddq: [&mut [f64]; 2],
) {
    let n = pair.n;
    for l in 0..2 {
        assert!(
            v[l].len() == n
                && tau[l].len() == n
                && ddq[l].len() == n
                && f_world[l].is_none_or(|f| f.len() == n),
            "pair ABA: {n} joints"
        );
    }
    // Every operation below is the scalar code's (`aba_world` over `Inertia::transformed`,
    // `Inertia::matrix` and `mul6_vec`) in the same order, so that each lane is rounded as the
    // arm alone would be: the simulator's results do not depend on whether arms are paired.
    let Bodies {
        rev,
        s: s_body,
        mass: mass_b,
        com: com_b,
        inertia_com: ic_b,
    } = pair.bodies();
    let (o_rot, o_trans) = (&pd.o_rot[..n], &pd.o_trans[..n]);
    let (s_w, c, pa) = (&mut pd.s_world[..n], &mut pd.c[..n], &mut pd.pa[..n]);
    let (com_w, ic_w) = (&mut pd.com[..n], &mut pd.inertia_com[..n]);
    let mut vp: V6 = [F2::ZERO; 6];
    for i in 0..n {
        let (r, t) = (&o_rot[i], &o_trans[i]);
        let (_, s) = subspace_world(r, t, &s_body[i], rev[i] == [true; 2]);
        let qd = F2::new(v[0][i], v[1][i]);
        let vj: V6 = arr(|k| s[k] * qd);
        let vi: V6 = arr(|k| vp[k] + vj[k]);
        // The body inertia in world axes about the body's centre of mass: c = R c_b + t,
        // I_c = (R I_b) Rᵀ.
        let m = mass_b[i];
        let com = add3(&mul3_vec(r, &com_b[i]), t);
        let ic = mul3_bt(&mul3(r, &ic_b[i]), r);
        // cᵢ = vᵢ × vⱼ, pᵢ = vᵢ ×* (Iᵢ vᵢ) with Iᵢ vᵢ = [I_c ω + c × h; h], h = m (v − c × ω).
        let (wi, vo) = split(&vi);
        let (wj, vjl) = split(&vj);
        c[i] = join(&cross(&wi, &wj), &add3(&cross(&wi, &vjl), &cross(&vo, &wj)));
        let cw = cross(&com, &wi);
        let hl: V3 = arr(|k| m * (vo[k] - cw[k]));
        let hn = add3(&mul3_vec(&ic, &wi), &cross(&com, &hl));
        pa[i] = join(&add3(&cross(&wi, &hn), &cross(&vo, &hl)), &cross(&wi, &hl));
        s_w[i] = s;
        com_w[i] = com;
        ic_w[i] = ic;
        vp = vi;
    }
    for (l, f) in f_world.iter().enumerate() {
        if let Some(f) = f {
            for (p, fb) in pa.iter_mut().zip(f.iter()) {
                for k in 0..6 {
                    // x − 0 = x: the other arm's lane is left as it is.
                    p[k] -= if l == 0 {
                        F2::new(fb[k], 0.0)
                    } else {
                        F2::new(0.0, fb[k])
                    };
                }
            }
        }
    }
    // Backwards: the articulated inertia of the subtree, carried to the parent.
    let (u_vec, d, u) = (&mut pd.u_vec[..n], &mut pd.d[..n], &mut pd.u[..n]);
    let mut ia = [F2::ZERO; 36];
    let mut pc: V6 = [F2::ZERO; 6];
    for i in (0..n).rev() {
        let pai: V6 = if i == n - 1 {
            ia = [F2::ZERO; 36];
            add_rigid(&mut ia, mass_b[i], &com_w[i], &ic_w[i]);
            pa[i]
        } else {
            add_rigid(&mut ia, mass_b[i], &com_w[i], &ic_w[i]);
            arr(|k| pa[i][k] + pc[k])
        };
        let s = &s_w[i];
        let ui = mul6(&ia, s);
        let di = dot6(s, &ui);
        let ti = F2::new(tau[0][i], tau[1][i]) - dot6(s, &pai);
        u_vec[i] = ui;
        d[i] = di;
        u[i] = ti;
        if i > 0 {
            // Iᵃ − U Uᵀ / D, and its product with cᵢ in the same sweep over the columns (the
            // sums in mul6's order).
            let mut iac = [F2::ZERO; 6];
            for col in 0..6 {
                let uc = ui[col] / di;
                let xc = c[i][col];
                for row in 0..6 {
                    let e = ia[6 * col + row] - ui[row] * uc;
                    ia[6 * col + row] = e;
                    iac[row] += e * xc;
                }
            }
            let ud = ti / di;
            pc = arr(|k| pai[k] + iac[k] + ui[k] * ud);
        }
    }
    let [qa, qb] = ddq;
    let g = &pair.gravity;
    let mut ap: V6 = [F2::ZERO, F2::ZERO, F2::ZERO, -g[0], -g[1], -g[2]];
    for i in 0..n {
        let a_pre: V6 = arr(|k| ap[k] + c[i][k]);
        let qdd = (u[i] - dot6(&u_vec[i], &a_pre)) / d[i];
        qa[i] = qdd.lane(0);
        qb[i] = qdd.lane(1);
        ap = arr(|k| a_pre[k] + s_w[i][k] * qdd);
    }
}

/// `Iᵃ ← I + Iᵃ` with `I = [I_c + m [c]×[c]×ᵀ, m [c]×; m [c]×ᵀ, m 1]` the body's 6×6
/// (column-major), each entry as [`super::spatial::Inertia::matrix`] forms it; the structural
/// zeros of `I` are not added (which could only turn a −0 of `Iᵃ` into +0).
#[inline(always)]
fn add_rigid(ia: &mut [F2; 36], m: F2, c: &V3, ic: &M3) {
    let cc = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    for col in 0..3 {
        for row in 0..3 {
            let diag = if row == col { cc } else { F2::ZERO };
            let e = &mut ia[6 * col + row];
            *e = ic[3 * col + row] + m * (diag - c[row] * c[col]) + *e;
        }
        let e = &mut ia[6 * (col + 3) + col + 3];
        *e = m + *e;
    }
    let (mx, my, mz) = (m * c[0], m * c[1], m * c[2]);
    // m [c]× off its zero diagonal: (row, col, value).
    for (row, col, x) in [
        (0, 1, -mz),
        (0, 2, my),
        (1, 0, mz),
        (1, 2, -mx),
        (2, 0, -my),
        (2, 1, mx),
    ] {
        let e = &mut ia[6 * (col + 3) + row];
        *e = x + *e;
        let e = &mut ia[6 * row + col + 3];
        *e = x + *e;
    }
}

/// `Iᵃ x` for the column-major 6×6, as [`super::spatial::mul6_vec`] sums it.
#[inline(always)]
fn mul6(ia: &[F2; 36], x: &V6) -> V6 {
    let mut out = [F2::ZERO; 6];
    for c in 0..6 {
        for r in 0..6 {
            out[r] += ia[6 * c + r] * x[c];
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{
        aba_after_fk_bodies, build, forward_kinematics, mass_bias_jacobian_after_fk,
    };

    /// Two different 4-joint arms (axes every way, rotated origins, a prismatic joint in one
    /// arm where the other has a revolute one) on one base.
    const URDF: &str = r#"<robot name="pair">
      <link name="base"/>
      <link name="a1"><inertial><origin xyz="0.1 0.02 -0.03" rpy="0.3 0.2 0.1"/><mass value="1.2"/>
        <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial></link>
      <link name="a2"><inertial><origin xyz="0.05 -0.1 0.2" rpy="-0.4 0.1 0.7"/><mass value="0.8"/>
        <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.015" iyz="0" izz="0.012"/></inertial></link>
      <link name="a3"><inertial><origin xyz="0.0 0.1 0.05" rpy="0 0 0"/><mass value="0.5"/>
        <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial></link>
      <link name="a4"><inertial><origin xyz="0.02 0.0 0.1" rpy="0.5 0 0"/><mass value="0.3"/>
        <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
      <link name="a_tip"/>
      <link name="b1"><inertial><origin xyz="0 0.1 0" rpy="0 0 0"/><mass value="2.0"/>
        <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.03"/></inertial></link>
      <link name="b2"><inertial><origin xyz="0.2 0 0" rpy="0.1 0.2 0.3"/><mass value="1.0"/>
        <inertia ixx="0.01" ixy="0.002" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
      <link name="b3"><inertial><origin xyz="0.1 0 0.1" rpy="0 0 0"/><mass value="0.7"/>
        <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0.0005" izz="0.005"/></inertial></link>
      <link name="b4"><inertial><origin xyz="0 0 0.05" rpy="0 0.3 0"/><mass value="0.4"/>
        <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002"/></inertial></link>
      <link name="b_tip"/>
      <joint name="ja1" type="revolute"><parent link="base"/><child link="a1"/>
        <origin xyz="0.1 0.2 0.3" rpy="0.2 -0.3 0.4"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>
      <joint name="ja2" type="revolute"><parent link="a1"/><child link="a2"/>
        <origin xyz="0.3 0 0.05" rpy="1.2 0 0"/><axis xyz="1 1 0"/><limit effort="1" velocity="1"/></joint>
      <joint name="ja3" type="prismatic"><parent link="a2"/><child link="a3"/>
        <origin xyz="0 0.25 0" rpy="0 0.6 0"/><axis xyz="0 0.6 0.8"/><limit effort="1" velocity="1"/></joint>
      <joint name="ja4" type="revolute"><parent link="a3"/><child link="a4"/>
        <origin xyz="0.1 0 0.2" rpy="0 0 -0.9"/><axis xyz="0.3 -0.5 0.8"/><limit effort="1" velocity="1"/></joint>
      <joint name="jat" type="fixed"><parent link="a4"/><child link="a_tip"/><origin xyz="0.05 0.1 0.15" rpy="0.1 0.2 0.3"/></joint>
      <joint name="jb1" type="revolute"><parent link="base"/><child link="b1"/>
        <origin xyz="-0.1 -0.2 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/><limit effort="1" velocity="1"/></joint>
      <joint name="jb2" type="revolute"><parent link="b1"/><child link="b2"/>
        <origin xyz="0 0 0.3" rpy="0.3 0 0"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>
      <joint name="jb3" type="revolute"><parent link="b2"/><child link="b3"/>
        <origin xyz="0.3 0 0" rpy="0 -0.5 0.2"/><axis xyz="1 0 0"/><limit effort="1" velocity="1"/></joint>
      <joint name="jb4" type="prismatic"><parent link="b3"/><child link="b4"/>
        <origin xyz="0.1 0.1 0" rpy="0 0 0.7"/><axis xyz="0 0 1"/><limit effort="1" velocity="1"/></joint>
      <joint name="jbt" type="fixed"><parent link="b4"/><child link="b_tip"/><origin xyz="0 0 0.1" rpy="0 0 0"/></joint>
    </robot>"#;

    #[test]
    fn pair_matches_each_arm_alone() {
        let m = build(
            "pair.urdf",
            URDF,
            &[("a", "a_tip"), ("b", "b_tip")],
            crate::model::GRAVITY,
        )
        .unwrap();
        let (ca, cb) = (&m.chains[0], &m.chains[1]);
        let pair = ChainPair::new([0, 1], ca, cb).expect("same length");
        let mut pd = PairData::new(&pair);
        let (mut da, mut db) = (ChainData::new(ca), ChainData::new(cb));
        let (mut ra, mut rb) = (ChainData::new(ca), ChainData::new(cb));
        for k in 0..20 {
            let x = k as f64;
            let q = |o: f64| -> Vec<f64> {
                (0..4)
                    .map(|j| (0.7 * x + 1.3 * j as f64 + o).sin())
                    .collect()
            };
            let v = |o: f64| -> Vec<f64> {
                (0..4)
                    .map(|j| 2.0 * (0.3 * x - 0.9 * j as f64 + o).cos())
                    .collect()
            };
            let (qa, qb, va, vb) = (q(0.0), q(0.4), v(0.0), v(1.1));
            let tau: Vec<f64> = (0..4).map(|j| (1.1 * x + 0.5 * j as f64).sin()).collect();
            let fa: Vec<Vector6<f64>> = (0..4)
                .map(|j| Vector6::from_fn(|r, _| ((r + 2 * j) as f64 * 0.37 + x).cos()))
                .collect();
            forward_kinematics_pair(&pair, &mut pd, [&qa, &qb]);
            write_poses(&pair, &pd, 0, &mut da);
            write_poses(&pair, &pd, 1, &mut db);
            forward_kinematics(ca, &mut ra, &qa);
            forward_kinematics(cb, &mut rb, &qb);
            // Forward kinematics to the bit.
            assert_eq!((&da.o_m_i, da.o_m_tip), (&ra.o_m_i, ra.o_m_tip));
            assert_eq!((&db.o_m_i, db.o_m_tip), (&rb.o_m_i, rb.o_m_tip));
            // M, h and J to the bit.
            mass_bias_jacobian_pair(&pair, &mut pd, [&va, &vb], [&mut da, &mut db]);
            mass_bias_jacobian_after_fk(ca, &mut ra, &va);
            mass_bias_jacobian_after_fk(cb, &mut rb, &vb);
            assert_eq!(
                (&da.mass, &da.tau, &da.jac),
                (&ra.mass, &ra.tau, &ra.jac),
                "k {k}"
            );
            assert_eq!(
                (&db.mass, &db.tau, &db.jac),
                (&rb.mass, &rb.tau, &rb.jac),
                "k {k}"
            );
            for fb in [None, Some(&fa[..])] {
                let (mut oa, mut ob) = ([0.0; 4], [0.0; 4]);
                aba_pair(
                    &pair,
                    &mut pd,
                    [&va, &vb],
                    [&tau, &tau],
                    [fb, None],
                    [&mut oa, &mut ob],
                );
                let zero = vec![Vector6::zeros(); 4];
                let ea = aba_after_fk_bodies(ca, &mut ra, &va, &tau, fb.unwrap_or(&zero)).clone();
                let eb = aba_after_fk_bodies(cb, &mut rb, &vb, &tau, &zero).clone();
                assert_eq!(&oa[..], ea.as_slice(), "k {k}, arm a");
                assert_eq!(&ob[..], eb.as_slice(), "k {k}, arm b");
            }
        }
        // The SSE2 copies (what a CPU without AVX runs) give the bits of the dispatched ones.
        let (qa, qb, va, vb) = (
            [0.3, -0.2, 0.1, 0.9],
            [-1.0, 0.4, 0.2, 0.05],
            [0.5; 4],
            [-0.7; 4],
        );
        let tau = [0.2, -0.1, 0.05, 0.3];
        let mut all = |direct: bool| {
            let (q, v, t) = ([&qa[..], &qb[..]], [&va[..], &vb[..]], [&tau[..], &tau[..]]);
            let (mut oa, mut ob) = ([0.0; 4], [0.0; 4]);
            if direct {
                fk_impl(&pair, &mut pd, q);
                aba_impl(&pair, &mut pd, v, t, [None, None], [&mut oa, &mut ob]);
                mbj_impl(&pair, &mut pd, v, [&mut da, &mut db]);
            } else {
                forward_kinematics_pair(&pair, &mut pd, q);
                aba_pair(&pair, &mut pd, v, t, [None, None], [&mut oa, &mut ob]);
                mass_bias_jacobian_pair(&pair, &mut pd, v, [&mut da, &mut db]);
            }
            write_poses(&pair, &pd, 0, &mut da);
            (
                da.o_m_tip,
                oa,
                ob,
                da.mass.clone(),
                db.tau.clone(),
                db.jac.clone(),
            )
        };
        assert_eq!(all(false), all(true));
        assert!(ChainPair::new([0, 0], ca, &{
            let mut c = cb.clone();
            c.joints.pop();
            c.bodies.pop();
            c
        })
        .is_none());
    }
}
