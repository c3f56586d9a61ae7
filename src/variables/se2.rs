//! Planar poses: a position and a heading, composed as rigid SE(2) transforms.
use super::so2::wrap_angle;
use serde::{Deserialize, Serialize};

/// A planar pose `(x, y, theta)`: position in metres, heading in radians (counter-clockwise from +x).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// Position, x.
    pub x: f64,
    /// Position, y.
    pub y: f64,
    /// Heading, rad (in [-pi, pi)).
    pub theta: f64,
}

impl Pose2 {
    /// The origin, facing x.
    pub const IDENTITY: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };

    /// A pose; `theta` is not wrapped.
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose2 { x, y, theta }
    }

    /// From `[x, y, theta]`.
    pub fn from_array(a: [f64; 3]) -> Self {
        Pose2::new(a[0], a[1], a[2])
    }

    /// As `[x, y, theta]`.
    pub fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.theta]
    }

    /// Whether all three are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }

    /// `self * other`: `other` expressed in the frame of `self`, brought to the outer frame.
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2::new(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )
    }

    /// `X^-1`.
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2::new(
            -c * self.x - s * self.y,
            s * self.x - c * self.y,
            wrap_angle(-self.theta),
        )
    }

    /// `self^-1 * other`: the pose of `other` seen from `self` (what an odometry edge measures).
    pub fn between(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        let dx = other.x - self.x;
        let dy = other.y - self.y;
        Pose2::new(
            c * dx + s * dy,
            -s * dx + c * dy,
            wrap_angle(other.theta - self.theta),
        )
    }

    /// Applies the transform to a point.
    pub fn transform_point(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [self.x + c * p[0] - s * p[1], self.y + s * p[0] + c * p[1]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Pose2, b: Pose2) -> bool {
        (a.x - b.x).abs() < 1e-12
            && (a.y - b.y).abs() < 1e-12
            && wrap_angle(a.theta - b.theta).abs() < 1e-12
    }

    #[test]
    fn compose_by_value() {
        let a = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let b = Pose2::new(3.0, 0.0, 0.5);
        // Rotating (3, 0) by 90 degrees gives (0, 3).
        assert!(close(
            a.compose(&b),
            Pose2::new(1.0, 5.0, std::f64::consts::FRAC_PI_2 + 0.5)
        ));
    }

    #[test]
    fn between_inverts_compose() {
        let a = Pose2::new(1.0, -2.0, 2.9);
        let b = Pose2::new(-4.0, 0.5, -2.8);
        assert!(close(a.compose(&a.between(&b)), b));
        assert!(close(a.compose(&a.inverse()), Pose2::IDENTITY));
        assert!(close(a.inverse().compose(&b), a.between(&b)));
    }
}
