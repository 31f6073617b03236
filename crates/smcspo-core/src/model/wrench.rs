//! The one wrench type: a force and a moment, with the frame they are expressed in as part of
//! the type, so that a world-frame wrench cannot be passed where a link-frame one is meant.
//!
//! Sign and point: a [`Wrench`] is what the environment exerts ON the body it acts on; the
//! force acts at the origin of that body's frame and the moment is about that origin, in both
//! frames (a change of frame rotates the vectors, it does not move the point).

use nalgebra::{Matrix3, Vector3};
use std::marker::PhantomData;

/// Expressed in the world frame (the URDF's root link, REP 103: z up).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WorldFrame;

/// Expressed in the frame of the link it acts on (for an arm's estimate: the tip link, the
/// end-effector frame).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkFrame;

/// Force (N) at a link's origin and moment (N·m) about it, both in frame `F`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench<F> {
    pub force: Vector3<f64>,
    pub torque: Vector3<f64>,
    frame: PhantomData<F>,
}

impl<F> Wrench<F> {
    pub const ZERO: Wrench<F> = Wrench {
        force: Vector3::new(0.0, 0.0, 0.0),
        torque: Vector3::new(0.0, 0.0, 0.0),
        frame: PhantomData,
    };

    pub const fn new(force: Vector3<f64>, torque: Vector3<f64>) -> Wrench<F> {
        Wrench {
            force,
            torque,
            frame: PhantomData,
        }
    }

    pub fn from_arrays(force: [f64; 3], torque: [f64; 3]) -> Wrench<F> {
        Wrench::new(Vector3::from(force), Vector3::from(torque))
    }

    pub fn is_finite(&self) -> bool {
        self.force
            .iter()
            .chain(self.torque.iter())
            .all(|x| x.is_finite())
    }

    /// `[fx, fy, fz, τx, τy, τz]`.
    pub fn to_array(&self) -> [f64; 6] {
        let (f, t) = (&self.force, &self.torque);
        [f.x, f.y, f.z, t.x, t.y, t.z]
    }

    /// This wrench scaled by `s`.
    pub fn scaled(&self, s: f64) -> Wrench<F> {
        Wrench::new(self.force * s, self.torque * s)
    }
}

impl<F> std::ops::Add for Wrench<F> {
    type Output = Wrench<F>;
    fn add(self, o: Wrench<F>) -> Wrench<F> {
        Wrench::new(self.force + o.force, self.torque + o.torque)
    }
}

impl<F> std::ops::AddAssign for Wrench<F> {
    fn add_assign(&mut self, o: Wrench<F>) {
        self.force += o.force;
        self.torque += o.torque;
    }
}

impl Wrench<WorldFrame> {
    /// The same wrench in the frame of a link whose orientation in the world is `rot`
    /// (`R = ᵒR_link`): `[Rᵀ F; Rᵀ N]`.
    pub fn in_link(&self, rot: &Matrix3<f64>) -> Wrench<LinkFrame> {
        Wrench::new(rot.tr_mul(&self.force), rot.tr_mul(&self.torque))
    }
}

impl Wrench<LinkFrame> {
    /// The same wrench in the world, the link's orientation there being `rot`: `[R F; R N]`.
    pub fn in_world(&self, rot: &Matrix3<f64>) -> Wrench<WorldFrame> {
        Wrench::new(rot * self.force, rot * self.torque)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn frames_round_trip_and_keep_norms() {
        let rot = Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
        let w = Wrench::<WorldFrame>::from_arrays([1.0, -2.0, 0.5], [0.1, 0.2, -0.3]);
        let local = w.in_link(&rot);
        let back = local.in_world(&rot);
        assert!((back.force - w.force).norm() < 1e-15);
        assert!((back.torque - w.torque).norm() < 1e-15);
        assert!((local.force.norm() - w.force.norm()).abs() < 1e-15);
        assert_eq!(w.to_array()[4], 0.2);
        assert_eq!((w + w).force, w.force * 2.0);
        assert!(!Wrench::<LinkFrame>::from_arrays([f64::NAN, 0.0, 0.0], [0.0; 3]).is_finite());
    }
}
