//! Poses in space: a position and a unit quaternion, composed as rigid SE(3) transforms. The tangent
//! space, shared by both backends, is `(dt, dw)`: `X + d = (t + dt, q * Exp(dw))`, the position moved in
//! the outer frame and the rotation perturbed on the right (`Exp(w)` turns by `|w|` about `w`).
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// A 3-D pose: position in metres, orientation as a unit quaternion (body to outer frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose3 {
    /// Position.
    pub t: Vector3<f64>,
    /// Orientation.
    pub q: UnitQuaternion<f64>,
}

impl Default for Pose3 {
    fn default() -> Self {
        Pose3::IDENTITY
    }
}

impl Pose3 {
    /// The origin, unrotated.
    pub const IDENTITY: Pose3 = Pose3 {
        t: Vector3::new(0.0, 0.0, 0.0),
        q: UnitQuaternion::new_unchecked(Quaternion::new(1.0, 0.0, 0.0, 0.0)),
    };

    /// From a position and a quaternion's `(qx, qy, qz, qw)`, normalised; `None` when either is not
    /// finite or the quaternion cannot be normalised (its norm is zero or overflows).
    pub fn from_xyz_quat(t: [f64; 3], q: [f64; 4]) -> Option<Self> {
        let raw = Quaternion::new(q[3], q[0], q[1], q[2]);
        let n = raw.norm();
        if !(n.is_finite() && n > 1e-12) || t.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(Pose3 {
            t: Vector3::from(t),
            q: UnitQuaternion::new_unchecked(raw / n),
        })
    }

    /// `[x, y, z, qx, qy, qz, qw]`: the quaternion in g2o's order, its scalar part non-negative.
    pub fn to_xyz_quat(&self) -> [f64; 7] {
        let q = if self.q.w < 0.0 {
            -*self.q.quaternion()
        } else {
            *self.q.quaternion()
        };
        [self.t.x, self.t.y, self.t.z, q.i, q.j, q.k, q.w]
    }

    /// Whether every number is finite.
    pub fn is_finite(&self) -> bool {
        self.t.iter().all(|v| v.is_finite()) && self.q.coords.iter().all(|v| v.is_finite())
    }

    /// `self * other`.
    pub fn compose(&self, other: &Pose3) -> Pose3 {
        Pose3 {
            t: self.t + self.q * other.t,
            q: self.q * other.q,
        }
    }

    /// `X^-1`.
    pub fn inverse(&self) -> Pose3 {
        let qi = self.q.inverse();
        Pose3 {
            t: -(qi * self.t),
            q: qi,
        }
    }

    /// `self^-1 * other`: what an odometry edge measures.
    pub fn between(&self, other: &Pose3) -> Pose3 {
        let qi = self.q.inverse();
        Pose3 {
            t: qi * (other.t - self.t),
            q: qi * other.q,
        }
    }

    /// `X + d` on the tangent space `(dt, dw)` (see the module doc).
    pub fn plus(&self, d: &[f64; 6]) -> Pose3 {
        let w = Vector3::new(d[3], d[4], d[5]);
        Pose3 {
            t: self.t + Vector3::new(d[0], d[1], d[2]),
            q: self.q * UnitQuaternion::from_scaled_axis(w),
        }
    }

    /// The planar part `(x, y, yaw)`, yaw the heading of the body's x axis in the outer xy plane.
    pub fn planar(&self) -> super::Pose2 {
        let r = self.q.to_rotation_matrix();
        super::Pose2::new(self.t.x, self.t.y, r[(1, 0)].atan2(r[(0, 0)]))
    }

    /// The squared norm of the ambient parameters `(t, q)` (Ceres's `x_norm` on a 7-double block).
    pub(crate) fn ambient_norm_sq(&self) -> f64 {
        self.t.norm_squared() + self.q.coords.norm_squared()
    }

    /// The squared ambient distance to `other`.
    pub(crate) fn ambient_distance_sq(&self, other: &Pose3) -> f64 {
        (self.t - other.t).norm_squared() + (self.q.coords - other.q.coords).norm_squared()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Pose3, b: &Pose3) -> bool {
        (a.t - b.t).norm() < 1e-12 && a.q.angle_to(&b.q) < 1e-9
    }

    #[test]
    fn between_inverts_compose() {
        let a = Pose3::from_xyz_quat([1.0, -2.0, 0.5], [0.1, 0.7, -0.2, 0.6]).unwrap();
        let b = Pose3::from_xyz_quat([-4.0, 0.5, 2.0], [-0.3, 0.1, 0.9, 0.2]).unwrap();
        assert!(close(&a.compose(&a.between(&b)), &b));
        assert!(close(&a.compose(&a.inverse()), &Pose3::IDENTITY));
        assert!(close(&a.inverse().compose(&b), &a.between(&b)));
    }

    #[test]
    fn plus_turns_on_the_right() {
        let a = Pose3::from_xyz_quat([0.0; 3], [0.0, 0.0, 0.3827, 0.9239]).unwrap();
        // A turn about the body's z axis adds to the yaw.
        let b = a.plus(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.25]);
        assert!((b.planar().theta - (a.planar().theta + 0.25)).abs() < 1e-9);
        assert_eq!(b.t, Vector3::new(1.0, 0.0, 0.0));
        assert!(Pose3::from_xyz_quat([0.0; 3], [0.0; 4]).is_none());
    }

    #[test]
    fn quaternion_sign_is_g2o_s() {
        let a = Pose3::from_xyz_quat([0.0; 3], [0.0, 0.0, 0.6, -0.8]).unwrap();
        let v = a.to_xyz_quat();
        assert!(v[6] > 0.0 && (v[5] + 0.6).abs() < 1e-12);
    }
}
