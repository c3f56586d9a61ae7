//! The information matrix `Omega` (inverse covariance) of a 3-dof planar measurement, and the square-root
//! factor that weights residuals.
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Why a matrix is not a valid information matrix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InformationError {
    #[error("information matrix has a non-finite entry")]
    /// A NaN or infinite entry.
    NonFinite,
    #[error("information matrix is not symmetric (entry ({0},{1}) differs from ({1},{0}))")]
    /// Entries `(i, j)` and `(j, i)` differ.
    NotSymmetric(usize, usize),
    #[error("information matrix is not positive definite")]
    /// Not positive definite (no Cholesky factor).
    NotPositiveDefinite,
}

/// A symmetric positive definite 3x3 information matrix over `(x, y, theta)`.
///
/// Constructed only through validating constructors, so every `Information` has a Cholesky factor.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "[[f64; 3]; 3]", into = "[[f64; 3]; 3]")]
pub struct Information {
    m: Matrix3<f64>,
    /// Upper factor `U = L^T` with `Omega = L L^T = U^T U`; residuals are weighted as `r = U e`.
    sqrt: Matrix3<f64>,
}

impl Information {
    /// Validates a full matrix: finite, symmetric (to a relative 1e-9), positive definite.
    pub fn new(m: Matrix3<f64>) -> Result<Self, InformationError> {
        if m.iter().any(|v| !v.is_finite()) {
            return Err(InformationError::NonFinite);
        }
        let scale = m.abs().max().max(f64::MIN_POSITIVE);
        for i in 0..3 {
            for j in (i + 1)..3 {
                if (m[(i, j)] - m[(j, i)]).abs() > 1e-9 * scale {
                    return Err(InformationError::NotSymmetric(i, j));
                }
            }
        }
        let sym = (m + m.transpose()) * 0.5;
        let chol = sym
            .cholesky()
            .ok_or(InformationError::NotPositiveDefinite)?;
        let l = chol.l();
        if (0..3).any(|i| l[(i, i)] <= 0.0 || !l[(i, i)].is_finite()) {
            return Err(InformationError::NotPositiveDefinite);
        }
        Ok(Information {
            m: sym,
            sqrt: l.transpose(),
        })
    }

    /// From the upper triangle in g2o order `I11 I12 I13 I22 I23 I33`.
    pub fn from_upper_triangle(u: [f64; 6]) -> Result<Self, InformationError> {
        Self::new(Matrix3::new(
            u[0], u[1], u[2], //
            u[1], u[3], u[4], //
            u[2], u[4], u[5],
        ))
    }

    /// A diagonal information from standard variances `(var_x, var_y, var_theta)`.
    pub fn from_variances(var: [f64; 3]) -> Result<Self, InformationError> {
        if var.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(InformationError::NotPositiveDefinite);
        }
        Self::new(Matrix3::from_diagonal(&Vector3::new(
            1.0 / var[0],
            1.0 / var[1],
            1.0 / var[2],
        )))
    }

    /// Unit information.
    pub fn identity() -> Self {
        Self::new(Matrix3::identity()).expect("identity is SPD")
    }

    /// The information matrix `Omega`.
    pub fn matrix(&self) -> &Matrix3<f64> {
        &self.m
    }

    /// The upper-triangular square root `U` (`Omega = U^T U`).
    pub fn sqrt_upper(&self) -> &Matrix3<f64> {
        &self.sqrt
    }

    /// Upper triangle in g2o order `I11 I12 I13 I22 I23 I33`.
    pub fn upper_triangle(&self) -> [f64; 6] {
        let m = &self.m;
        [
            m[(0, 0)],
            m[(0, 1)],
            m[(0, 2)],
            m[(1, 1)],
            m[(1, 2)],
            m[(2, 2)],
        ]
    }

    /// The same noise with the position variances multiplied by `position` and the heading variance by
    /// `heading`: `S Omega S` with `S = diag(p, p, h)^(-1/2)` (exact for information block-diagonal
    /// between position and heading).
    pub fn with_variances_scaled(
        &self,
        position: f64,
        heading: f64,
    ) -> Result<Self, InformationError> {
        if !(position.is_finite() && position > 0.0 && heading.is_finite() && heading > 0.0) {
            return Err(InformationError::NotPositiveDefinite);
        }
        let s = Vector3::new(position, position, heading).map(|v| 1.0 / v.sqrt());
        let d = Matrix3::from_diagonal(&s);
        Self::new(d * self.m * d)
    }

    /// `e^T Omega e`.
    pub fn mahalanobis_sq(&self, e: &Vector3<f64>) -> f64 {
        (self.sqrt * e).norm_squared()
    }
}

impl TryFrom<[[f64; 3]; 3]> for Information {
    type Error = InformationError;
    fn try_from(rows: [[f64; 3]; 3]) -> Result<Self, Self::Error> {
        Self::new(Matrix3::from_fn(|i, j| rows[i][j]))
    }
}

impl From<Information> for [[f64; 3]; 3] {
    fn from(info: Information) -> Self {
        let m = info.m;
        [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upper_factor_reproduces_information() {
        let info = Information::from_upper_triangle([4.0, 1.0, 0.5, 3.0, 0.2, 2.0]).unwrap();
        let u = info.sqrt_upper();
        // U is upper triangular and U^T U = Omega.
        assert_eq!(u[(1, 0)], 0.0);
        assert_eq!(u[(2, 0)], 0.0);
        assert_eq!(u[(2, 1)], 0.0);
        assert!((u.transpose() * u - info.matrix()).abs().max() < 1e-12);
        // The lower factor (Ceres example's bug) gives a different weighting on anisotropic matrices.
        let l = *u;
        let e = Vector3::new(1.0, -2.0, 0.3);
        let right = info.mahalanobis_sq(&e);
        let by_hand = e.dot(&(info.matrix() * e));
        assert!((right - by_hand).abs() < 1e-12);
        assert!(((l.transpose() * e).norm_squared() - by_hand).abs() > 1e-3);
    }

    #[test]
    fn rejects_bad_matrices() {
        assert_eq!(
            Information::from_upper_triangle([1.0, 0.0, 0.0, -1.0, 0.0, 1.0]),
            Err(InformationError::NotPositiveDefinite)
        );
        assert_eq!(
            Information::from_upper_triangle([1.0, f64::NAN, 0.0, 1.0, 0.0, 1.0]),
            Err(InformationError::NonFinite)
        );
        assert_eq!(
            Information::new(Matrix3::new(1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)),
            Err(InformationError::NotSymmetric(0, 1))
        );
        assert!(Information::from_variances([1.0, 0.0, 1.0]).is_err());
    }

    #[test]
    fn scaling_variances_scales_the_diagonal_covariance() {
        let info = Information::from_variances([2.0, 2.0, 0.1]).unwrap();
        let s = info.with_variances_scaled(4.0, 10.0).unwrap();
        let cov = s.matrix().try_inverse().unwrap();
        assert!((cov[(0, 0)] - 8.0).abs() < 1e-12);
        assert!((cov[(1, 1)] - 8.0).abs() < 1e-12);
        assert!((cov[(2, 2)] - 1.0).abs() < 1e-12);
        assert!(info.with_variances_scaled(0.0, 1.0).is_err());
    }
}
