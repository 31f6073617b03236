//! Minimal spatial algebra (Featherstone, "Rigid Body Dynamics Algorithms", ch. 2), in the
//! `[angular; linear]` order, over fixed-size nalgebra types so that nothing allocates.
//!
//! A [`Pose`] `aMb` maps coordinates of frame b into frame a: `p_a = R p_b + t`.

use nalgebra::{Matrix3, Matrix6, Rotation3, Unit, Vector3, Vector6};

/// Rigid transform `aMb` (rotation and translation of frame b seen from frame a).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub rot: Matrix3<f64>,
    pub trans: Vector3<f64>,
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    pub const IDENTITY: Pose = Pose {
        rot: Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0),
        trans: Vector3::new(0.0, 0.0, 0.0),
    };

    /// URDF `<origin xyz rpy>`: fixed-axis roll, pitch, yaw, i.e. `R = Rz(yaw) Ry(pitch) Rx(roll)`.
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
        let rot = Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2]).into_inner();
        Pose {
            rot,
            trans: Vector3::from(xyz),
        }
    }

    /// Rotation by `angle` about the unit `axis` (Rodrigues).
    pub fn rotation(axis: &Unit<Vector3<f64>>, angle: f64) -> Pose {
        Pose {
            rot: Rotation3::from_axis_angle(axis, angle).into_inner(),
            trans: Vector3::zeros(),
        }
    }

    pub fn translation(t: Vector3<f64>) -> Pose {
        Pose {
            rot: Matrix3::identity(),
            trans: t,
        }
    }

    /// `aMc = aMb * bMc`.
    #[inline]
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rot: mul3(&self.rot, &other.rot),
            trans: mul3_vec(&self.rot, &other.trans) + self.trans,
        }
    }

    #[inline]
    pub fn inverse(&self) -> Pose {
        let rt = self.rot.transpose();
        Pose {
            rot: rt,
            trans: -(rt * self.trans),
        }
    }

    #[inline]
    pub fn act_point(&self, p: &Vector3<f64>) -> Vector3<f64> {
        mul3_vec(&self.rot, p) + self.trans
    }

    /// Motion vector given in b, expressed in a.
    #[inline]
    pub fn act_motion(&self, m: &Vector6<f64>) -> Vector6<f64> {
        let w = mul3_vec(&self.rot, &m.fixed_rows::<3>(0).into());
        let v = mul3_vec(&self.rot, &m.fixed_rows::<3>(3).into()) + self.trans.cross(&w);
        stack(&w, &v)
    }

    /// Motion vector given in a, expressed in b.
    #[inline]
    pub fn inv_act_motion(&self, m: &Vector6<f64>) -> Vector6<f64> {
        let wa: Vector3<f64> = m.fixed_rows::<3>(0).into();
        let va: Vector3<f64> = m.fixed_rows::<3>(3).into();
        let r = &self.rot;
        stack(
            &mul3_tr_vec(r, &wa),
            &mul3_tr_vec(r, &(va - self.trans.cross(&wa))),
        )
    }

    /// Force vector (moment; force) given in b, expressed in a.
    #[inline]
    pub fn act_force(&self, f: &Vector6<f64>) -> Vector6<f64> {
        let fl = mul3_vec(&self.rot, &f.fixed_rows::<3>(3).into());
        let n = mul3_vec(&self.rot, &f.fixed_rows::<3>(0).into()) + self.trans.cross(&fl);
        stack(&n, &fl)
    }

    /// Force vector given in a, expressed in b.
    #[inline]
    pub fn inv_act_force(&self, f: &Vector6<f64>) -> Vector6<f64> {
        let na: Vector3<f64> = f.fixed_rows::<3>(0).into();
        let fa: Vector3<f64> = f.fixed_rows::<3>(3).into();
        let r = &self.rot;
        stack(
            &mul3_tr_vec(r, &(na - self.trans.cross(&fa))),
            &mul3_tr_vec(r, &fa),
        )
    }

    /// The 6×6 motion transform `bXa` (coordinates in a → coordinates in b).
    pub fn inv_motion_matrix(&self) -> Matrix6<f64> {
        let rt = self.rot.transpose();
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-rt * skew(&self.trans)));
        x
    }
}

/// `a b` for 3×3 matrices, written out over the column-major storage: nalgebra's generic
/// product does not always inline, and this is the inner loop of forward kinematics.
#[inline]
pub fn mul3(a: &Matrix3<f64>, b: &Matrix3<f64>) -> Matrix3<f64> {
    let (a, b) = (a.as_slice(), b.as_slice());
    let mut out = [0.0; 9];
    for c in 0..3 {
        for r in 0..3 {
            out[3 * c + r] = a[r] * b[3 * c] + a[3 + r] * b[3 * c + 1] + a[6 + r] * b[3 * c + 2];
        }
    }
    Matrix3::from_column_slice(&out)
}

/// `a v` for a 3×3 matrix, written out.
#[inline]
pub fn mul3_vec(a: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let a = a.as_slice();
    Vector3::new(
        a[0] * v.x + a[3] * v.y + a[6] * v.z,
        a[1] * v.x + a[4] * v.y + a[7] * v.z,
        a[2] * v.x + a[5] * v.y + a[8] * v.z,
    )
}

/// `aᵀ v` for a 3×3 matrix, written out.
#[inline]
pub fn mul3_tr_vec(a: &Matrix3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let a = a.as_slice();
    Vector3::new(
        a[0] * v.x + a[1] * v.y + a[2] * v.z,
        a[3] * v.x + a[4] * v.y + a[5] * v.z,
        a[6] * v.x + a[7] * v.y + a[8] * v.z,
    )
}

/// `m v` for a 6×6 matrix, written out over the column-major storage (vectorises).
#[inline]
pub fn mul6_vec(m: &Matrix6<f64>, v: &Vector6<f64>) -> Vector6<f64> {
    let a = m.as_slice();
    let mut out = [0.0; 6];
    for c in 0..6 {
        let x = v[c];
        let col = &a[6 * c..6 * c + 6];
        for r in 0..6 {
            out[r] += col[r] * x;
        }
    }
    Vector6::from(out)
}

#[inline]
pub fn stack(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector6<f64> {
    Vector6::new(a.x, a.y, a.z, b.x, b.y, b.z)
}

#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Motion cross product `v × m`.
#[inline]
pub fn cross_motion(v: &Vector6<f64>, m: &Vector6<f64>) -> Vector6<f64> {
    let w: Vector3<f64> = v.fixed_rows::<3>(0).into();
    let vl: Vector3<f64> = v.fixed_rows::<3>(3).into();
    let mw: Vector3<f64> = m.fixed_rows::<3>(0).into();
    let mv: Vector3<f64> = m.fixed_rows::<3>(3).into();
    stack(&w.cross(&mw), &(w.cross(&mv) + vl.cross(&mw)))
}

/// Force cross product `v ×* f`.
#[inline]
pub fn cross_force(v: &Vector6<f64>, f: &Vector6<f64>) -> Vector6<f64> {
    let w: Vector3<f64> = v.fixed_rows::<3>(0).into();
    let vl: Vector3<f64> = v.fixed_rows::<3>(3).into();
    let n: Vector3<f64> = f.fixed_rows::<3>(0).into();
    let fl: Vector3<f64> = f.fixed_rows::<3>(3).into();
    stack(&(w.cross(&n) + vl.cross(&fl)), &w.cross(&fl))
}

/// Spatial inertia of a rigid body: mass, centre of mass `com` and rotational inertia about the
/// centre of mass `inertia_com`, all in the body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia_com: Matrix3<f64>,
}

impl Inertia {
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia_com: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// `I v`: momentum of the body moving with spatial velocity `v`.
    #[inline]
    pub fn mul_motion(&self, v: &Vector6<f64>) -> Vector6<f64> {
        let w: Vector3<f64> = v.fixed_rows::<3>(0).into();
        let vl: Vector3<f64> = v.fixed_rows::<3>(3).into();
        let h = self.mass * (vl - self.com.cross(&w));
        let n = self.inertia_com * w + self.com.cross(&h);
        stack(&n, &h)
    }

    /// The inertia expressed in frame a, given `aMb` and the inertia in b.
    #[inline]
    pub fn transformed(&self, a_m_b: &Pose) -> Inertia {
        Inertia {
            mass: self.mass,
            com: a_m_b.act_point(&self.com),
            inertia_com: mul3(&mul3(&a_m_b.rot, &self.inertia_com), &a_m_b.rot.transpose()),
        }
    }

    /// Sum of two inertias expressed in the same frame (parallel-axis theorem).
    pub fn add(&self, o: &Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia::ZERO;
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let shift = |i: &Inertia| {
            let d = i.com - com;
            i.inertia_com + i.mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose())
        };
        Inertia {
            mass,
            com,
            inertia_com: shift(self) + shift(o),
        }
    }

    /// The 6×6 matrix form `[Ic + m cx cxᵀ, m cx; m cxᵀ, m 1]`, filled entry by entry
    /// (`cx cxᵀ = (c·c) 1 − c cᵀ`): it is built for every body in every ABA call.
    #[inline]
    pub fn matrix(&self) -> Matrix6<f64> {
        let (m, c, ic) = (self.mass, &self.com, &self.inertia_com);
        let cc = c.dot(c);
        let mut out = Matrix6::zeros();
        for col in 0..3 {
            for row in 0..3 {
                let diag = if row == col { cc } else { 0.0 };
                out[(row, col)] = ic[(row, col)] + m * (diag - c[row] * c[col]);
            }
            out[(col + 3, col + 3)] = m;
        }
        let (mx, my, mz) = (m * c.x, m * c.y, m * c.z);
        // Upper right m [c]×, lower left its transpose.
        let mcx = [[0.0, -mz, my], [mz, 0.0, -mx], [-my, mx, 0.0]];
        for (row, r) in mcx.iter().enumerate() {
            for (col, x) in r.iter().enumerate() {
                out[(row, col + 3)] = *x;
                out[(col + 3, row)] = *x;
            }
        }
        out
    }
}

/// Spatial inertia expressed at the WORLD origin in world axes: mass `m`, first moment
/// `h = m c` and rotational inertia about the origin `I_O = I_c + m [c]×[c]×ᵀ`
/// (Featherstone 2008, eq 2.63). In this form the inertias of bodies add without any change
/// of frame, which is what world-frame recursions (CRBA's composite bodies) want.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OriginInertia {
    pub mass: f64,
    pub h: Vector3<f64>,
    pub i_o: Matrix3<f64>,
}

impl OriginInertia {
    pub const ZERO: OriginInertia = OriginInertia {
        mass: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        i_o: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// The body inertia `b` (body frame) of a body whose pose in the world is `o_m_b`.
    #[inline]
    pub fn from_body(b: &Inertia, o_m_b: &Pose) -> OriginInertia {
        let c = o_m_b.act_point(&b.com);
        // R Ic Rᵀ is symmetric: form T = R Ic, then the upper triangle of T Rᵀ only.
        let t = mul3(&o_m_b.rot, &b.inertia_com);
        let (t, r) = (t.as_slice(), o_m_b.rot.as_slice());
        let m = b.mass;
        let cc = c.dot(&c);
        let mut i_o = Matrix3::zeros();
        for col in 0..3 {
            for row in 0..=col {
                // (T Rᵀ)(row, col) = Σ_k T(row, k) R(col, k), column-major storage.
                let x = t[row] * r[col] + t[3 + row] * r[3 + col] + t[6 + row] * r[6 + col];
                let diag = if row == col { cc } else { 0.0 };
                let v = x + m * (diag - c[row] * c[col]);
                i_o[(row, col)] = v;
                i_o[(col, row)] = v;
            }
        }
        OriginInertia {
            mass: m,
            h: c * m,
            i_o,
        }
    }

    /// `I v` for a motion `v = [ω; v_O]` at the origin: `[I_O ω + h × v_O; m v_O + ω × h]`.
    #[inline]
    pub fn mul_motion(&self, v: &Vector6<f64>) -> Vector6<f64> {
        let w = Vector3::new(v[0], v[1], v[2]);
        let vo = Vector3::new(v[3], v[4], v[5]);
        stack(
            &(mul3_vec(&self.i_o, &w) + self.h.cross(&vo)),
            &(vo * self.mass + w.cross(&self.h)),
        )
    }

    #[inline]
    pub fn add_assign(&mut self, o: &OriginInertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.i_o += o.i_o;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose() -> Pose {
        Pose::from_xyz_rpy([0.3, -0.2, 0.5], [0.4, -1.1, 2.0])
    }

    #[test]
    fn inverse_round_trips() {
        let p = pose();
        let i = p.compose(&p.inverse());
        assert!((i.rot - Matrix3::identity()).norm() < 1e-14);
        assert!(i.trans.norm() < 1e-14);
    }

    #[test]
    fn motion_and_force_actions_match_matrices() {
        let p = pose();
        let m = Vector6::new(0.1, -0.4, 0.7, 1.0, 2.0, -3.0);
        let back = p.inv_act_motion(&p.act_motion(&m));
        assert!((back - m).norm() < 1e-13);
        assert!((p.inv_motion_matrix() * m - p.inv_act_motion(&m)).norm() < 1e-13);
        // Power is frame invariant: fᵀv is the same in both frames.
        let f = Vector6::new(0.5, 0.2, -0.1, 3.0, -1.0, 0.25);
        let pa = p.act_force(&f).dot(&p.act_motion(&m));
        assert!((pa - f.dot(&m)).abs() < 1e-12);
        assert!((p.inv_act_force(&p.act_force(&f)) - f).norm() < 1e-13);
    }

    #[test]
    fn inertia_matrix_matches_mul_and_transform() {
        let i = Inertia {
            mass: 1.3,
            com: Vector3::new(0.1, 0.02, -0.05),
            inertia_com: Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.03, 0.002, 0.0, 0.002, 0.04),
        };
        let v = Vector6::new(0.3, -0.2, 0.1, 0.5, 0.7, -0.9);
        assert!((i.matrix() * v - i.mul_motion(&v)).norm() < 1e-14);
        // I_a = bXaᵀ I_b bXa
        let p = pose();
        let xa = p.inv_motion_matrix();
        let ia = xa.transpose() * i.matrix() * xa;
        assert!((i.transformed(&p).matrix() - ia).norm() < 1e-12);
        // Adding two halves gives the whole.
        let half = Inertia {
            mass: 0.65,
            com: i.com,
            inertia_com: i.inertia_com / 2.0,
        };
        let sum = half.add(&half);
        assert!((sum.matrix() - i.matrix()).norm() < 1e-14);
    }

    #[test]
    fn origin_inertia_is_the_transformed_inertia() {
        let i = Inertia {
            mass: 1.3,
            com: Vector3::new(0.1, 0.02, -0.05),
            inertia_com: Matrix3::new(0.02, 0.001, 0.0, 0.001, 0.03, 0.002, 0.0, 0.002, 0.04),
        };
        let p = pose();
        let v = Vector6::new(0.3, -0.2, 0.1, 0.5, 0.7, -0.9);
        let world = i.transformed(&p);
        let o = OriginInertia::from_body(&i, &p);
        assert!((o.mul_motion(&v) - world.mul_motion(&v)).norm() < 1e-14);
        assert!((o.mul_motion(&v) - world.matrix() * v).norm() < 1e-14);
        let mut sum = OriginInertia::ZERO;
        sum.add_assign(&o);
        sum.add_assign(&OriginInertia::from_body(&i, &Pose::IDENTITY));
        let expect = world.add(&i);
        assert!((sum.mul_motion(&v) - expect.mul_motion(&v)).norm() < 1e-13);
    }
}
