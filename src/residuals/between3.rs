//! The relative-pose residual in 3-D, g2o's `EdgeSE3` (`toVectorMQT`):
//!
//! `E = Z^-1 (Xi^-1 Xj)`, `e = [t(E) ; s vec(q(E))]` with `s = sign(w(E))` (g2o's quaternion has a
//! non-negative scalar part), `chi2 = sum e^T Omega e`. Written out,
//! `t(E) = Rz^T (Ri^T (tj - ti) - tz)` and `q(E) = qz^-1 qi^-1 qj`.
//! A unary prior is the same residual with `Xi` the identity. The Jacobians are with respect to the
//! tangent `(dt, dw)` of [`Pose3::plus`](crate::variables::Pose3::plus).
use crate::variables::Pose3;
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// The error and its Jacobians with respect to the tangent spaces of `Xi` and `Xj`.
#[derive(Clone, Copy, Debug)]
pub struct EdgeJacobians3 {
    /// The error `e`.
    pub e: Vector6<f64>,
    /// `de / dXi` (zero for a prior).
    pub d_xi: Matrix6<f64>,
    /// `de / dXj`.
    pub d_xj: Matrix6<f64>,
}

/// The error of measurement `z` between `xi` (or the origin, for a prior) and `xj`.
#[inline]
pub fn edge_error3(xi: Option<&Pose3>, xj: &Pose3, z: &Pose3) -> Vector6<f64> {
    let xi = xi.copied().unwrap_or(Pose3::IDENTITY);
    let u = xi.q.inverse() * (xj.t - xi.t);
    let et = z.q.inverse() * (u - z.t);
    let qe = z.q.inverse() * xi.q.inverse() * xj.q;
    let s = if qe.w < 0.0 { -1.0 } else { 1.0 };
    Vector6::new(et.x, et.y, et.z, s * qe.i, s * qe.j, s * qe.k)
}

/// `[v]x`, so that `[v]x a = v x a`.
#[inline]
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// The error and its analytic Jacobians:
/// `de_t/dti = -Rz^T Ri^T`, `de_t/dwi = Rz^T [u]x` (`u = Ri^T (tj - ti)`), `de_t/dtj = Rz^T Ri^T`;
/// `de_q/dwi = -s/2 (w I - [v]x) Rz^T`, `de_q/dwj = s/2 (w I + [v]x)` with `(w, v) = q(E)`.
#[inline]
pub fn edge_error_and_jacobians3(xi: Option<&Pose3>, xj: &Pose3, z: &Pose3) -> EdgeJacobians3 {
    let pi = xi.copied().unwrap_or(Pose3::IDENTITY);
    let ri_t = pi.q.inverse().to_rotation_matrix().into_inner();
    let rz_t = z.q.inverse().to_rotation_matrix().into_inner();
    let u = ri_t * (xj.t - pi.t);
    let qe = z.q.inverse() * pi.q.inverse() * xj.q;
    let s = if qe.w < 0.0 { -1.0 } else { 1.0 };
    let v = Vector3::new(qe.i, qe.j, qe.k);
    // The error by edge_error3's arithmetic, so a linearisation's cost is the cost's to the bit.
    let e = edge_error3(xi, xj, z);
    let m = rz_t * ri_t;
    let wi = Matrix3::identity() * qe.w;
    let mut d_xj = Matrix6::zeros();
    d_xj.fixed_view_mut::<3, 3>(0, 0).copy_from(&m);
    d_xj.fixed_view_mut::<3, 3>(3, 3)
        .copy_from(&((wi + skew(&v)) * (0.5 * s)));
    let mut d_xi = Matrix6::zeros();
    if xi.is_some() {
        d_xi.fixed_view_mut::<3, 3>(0, 0).copy_from(&-m);
        d_xi.fixed_view_mut::<3, 3>(0, 3)
            .copy_from(&(rz_t * skew(&u)));
        d_xi.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&((wi - skew(&v)) * rz_t * (-0.5 * s)));
    }
    EdgeJacobians3 { e, d_xi, d_xj }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(t: [f64; 3], q: [f64; 4]) -> Pose3 {
        Pose3::from_xyz_quat(t, q).unwrap()
    }

    #[test]
    fn zero_at_the_measurement() {
        let a = pose([1.0, 2.0, -0.5], [0.2, -0.1, 0.4, 0.9]);
        let b = pose([-3.0, 0.5, 1.5], [0.6, 0.1, -0.3, 0.7]);
        let e = edge_error3(Some(&a), &b, &a.between(&b));
        assert!(e.norm() < 1e-12, "{e}");
        // A prior is the edge from the origin.
        assert_eq!(
            edge_error3(None, &b, &a),
            edge_error3(Some(&Pose3::IDENTITY), &b, &a)
        );
    }

    #[test]
    fn the_quaternion_part_keeps_g2o_s_sign() {
        // A half turn and a bit: q(E)'s scalar part is negative before the flip.
        let a = Pose3::IDENTITY;
        let b = pose([0.0; 3], [0.0, 0.0, 0.9998, -0.02]);
        let e = edge_error3(Some(&a), &b, &Pose3::IDENTITY);
        assert!(e[5] < 0.0 && (e[5] + 0.9998 / (0.9998f64.hypot(0.02))).abs() < 1e-9);
    }

    #[test]
    fn jacobians_match_finite_differences() {
        let xi = pose([0.3, -1.2, 0.8], [0.3, 0.2, -0.5, 0.8]);
        let xj = pose([2.1, 0.4, -0.6], [-0.1, 0.6, 0.2, 0.75]);
        let z = pose([1.1, 0.9, 0.2], [0.05, 0.3, 0.4, 0.85]);
        for prior in [false, true] {
            let from = (!prior).then_some(&xi);
            let j = edge_error_and_jacobians3(from, &xj, &z);
            assert_eq!(j.e, edge_error3(from, &xj, &z));
            let h = 1e-6;
            for k in 0..6 {
                let mut d = [0.0; 6];
                d[k] = h;
                let mut m = [0.0; 6];
                m[k] = -h;
                let fd_i = (edge_error3(Some(&xi.plus(&d)), &xj, &z)
                    - edge_error3(Some(&xi.plus(&m)), &xj, &z))
                    / (2.0 * h);
                if !prior {
                    assert!(
                        (fd_i - j.d_xi.column(k)).norm() < 1e-7,
                        "d_xi col {k}: {fd_i} vs {}",
                        j.d_xi.column(k)
                    );
                } else {
                    assert_eq!(j.d_xi.column(k).norm(), 0.0);
                }
                let fd_j = (edge_error3(from, &xj.plus(&d), &z)
                    - edge_error3(from, &xj.plus(&m), &z))
                    / (2.0 * h);
                assert!(
                    (fd_j - j.d_xj.column(k)).norm() < 1e-7,
                    "d_xj col {k}: {fd_j} vs {}",
                    j.d_xj.column(k)
                );
            }
        }
    }
}
