//! The relative-pose ("between") residual, g2o's convention:
//! `e = toVector(Z^-1 (Xi^-1 Xj)) = [R(dth)^T (R_i^T (t_j - t_i) - dt) ; wrap(th_j - th_i - dth)]`.
//! A unary prior is the same residual with `Xi` the identity. `chi2 = sum e^T Omega e` (no 1/2).
use crate::variables::{wrap_angle, Pose2};
use nalgebra::{Matrix3, Vector3};

/// Jacobians of `e` with respect to the tangent spaces `(dx, dy, dtheta)` of `Xi` and `Xj`.
#[derive(Clone, Copy, Debug)]
pub struct EdgeJacobians {
    /// The error `e`.
    pub e: Vector3<f64>,
    /// `de / dXi` (zero for a prior).
    pub d_xi: Matrix3<f64>,
    /// `de / dXj`.
    pub d_xj: Matrix3<f64>,
}

/// The error of measurement `z` between `xi` (or the origin, for a prior) and `xj`.
#[inline]
pub fn edge_error(xi: Option<&Pose2>, xj: &Pose2, z: &Pose2) -> Vector3<f64> {
    edge_error_and_jacobians(xi, xj, z).e
}

/// The error and its analytic Jacobians (the angle wrap has derivative 1).
#[inline]
pub fn edge_error_and_jacobians(xi: Option<&Pose2>, xj: &Pose2, z: &Pose2) -> EdgeJacobians {
    let xi = xi.copied().unwrap_or(Pose2::IDENTITY);
    let (si, ci) = xi.theta.sin_cos();
    let (sz, cz) = z.theta.sin_cos();
    let dx = xj.x - xi.x;
    let dy = xj.y - xi.y;
    // a = R_i^T (t_j - t_i)
    let ax = ci * dx + si * dy;
    let ay = -si * dx + ci * dy;
    let ux = ax - z.x;
    let uy = ay - z.y;
    let e = Vector3::new(
        cz * ux + sz * uy,
        -sz * ux + cz * uy,
        wrap_angle(xj.theta - xi.theta - z.theta),
    );
    // R_z^T R_i^T, and R_z^T d(R_i^T)/dth_i (t_j - t_i).
    let m00 = cz * ci - sz * si;
    let m01 = cz * si + sz * ci;
    let m10 = -sz * ci - cz * si;
    let m11 = -sz * si + cz * ci;
    // d a / d th_i = [-si dx + ci dy ; -ci dx - si dy] = [ay ; -ax]
    let dth0 = cz * ay + sz * (-ax);
    let dth1 = -sz * ay + cz * (-ax);
    let d_xj = Matrix3::new(
        m00, m01, 0.0, //
        m10, m11, 0.0, //
        0.0, 0.0, 1.0,
    );
    let d_xi = Matrix3::new(
        -m00, -m01, dth0, //
        -m10, -m11, dth1, //
        0.0, 0.0, -1.0,
    );
    EdgeJacobians { e, d_xi, d_xj }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hand-computed case: Xi = (1, 2, pi/2), Xj = (1, 5, pi/2 + 0.3), Z = (2.5, 0.5, 0.25).
    /// R_i^T (t_j - t_i) = R(-pi/2) (0, 3) = (3, 0); minus dt = (0.5, -0.5); rotate by -0.25.
    #[test]
    fn residual_by_hand() {
        let xi = Pose2::new(1.0, 2.0, std::f64::consts::FRAC_PI_2);
        let xj = Pose2::new(1.0, 5.0, std::f64::consts::FRAC_PI_2 + 0.3);
        let z = Pose2::new(2.5, 0.5, 0.25);
        let e = edge_error(Some(&xi), &xj, &z);
        let (s, c) = 0.25f64.sin_cos();
        let expect = Vector3::new(c * 0.5 + s * -0.5, -s * 0.5 + c * -0.5, 0.05);
        assert!((e - expect).norm() < 1e-12, "{e} vs {expect}");
    }

    #[test]
    fn prior_is_between_from_origin() {
        let xj = Pose2::new(3.0, -1.0, 0.4);
        let z = Pose2::new(2.0, -1.5, 0.1);
        let a = edge_error(None, &xj, &z);
        let b = edge_error(Some(&Pose2::IDENTITY), &xj, &z);
        assert_eq!(a, b);
        assert!(
            (a - Vector3::new(
                1.0 * 0.1f64.cos() + 0.5 * 0.1f64.sin(),
                -0.1f64.sin() + 0.5 * 0.1f64.cos(),
                0.3
            ))
            .norm()
                < 1e-12
        );
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let xi = Pose2::new(0.3, -1.2, 2.7);
        let xj = Pose2::new(2.1, 0.4, -2.9);
        let z = Pose2::new(1.1, 0.9, 0.6);
        let j = edge_error_and_jacobians(Some(&xi), &xj, &z);
        let h = 1e-6;
        for k in 0..3 {
            let mut a = xi.to_array();
            let mut b = xi.to_array();
            a[k] += h;
            b[k] -= h;
            let fd = (edge_error(Some(&Pose2::from_array(a)), &xj, &z)
                - edge_error(Some(&Pose2::from_array(b)), &xj, &z))
                / (2.0 * h);
            assert!(
                (fd - j.d_xi.column(k)).norm() < 1e-7,
                "d_xi col {k}: {fd} vs {}",
                j.d_xi.column(k)
            );
            let mut a = xj.to_array();
            let mut b = xj.to_array();
            a[k] += h;
            b[k] -= h;
            let fd = (edge_error(Some(&xi), &Pose2::from_array(a), &z)
                - edge_error(Some(&xi), &Pose2::from_array(b), &z))
                / (2.0 * h);
            assert!((fd - j.d_xj.column(k)).norm() < 1e-7, "d_xj col {k}");
        }
    }
}
