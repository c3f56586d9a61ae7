//! The information matrix `Omega` (inverse covariance) of a planar (3-dof) or 3-D (6-dof) measurement,
//! and the square-root factor that weights residuals.
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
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

/// A symmetric positive definite `N x N` information matrix: over `(x, y, theta)` for a planar
/// measurement ([`Information`]), over `(x, y, z, qx, qy, qz)` for a 3-D one ([`Information6`]).
///
/// Constructed only through validating constructors, so every one has a Cholesky factor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InformationOf<const N: usize> {
    m: SMatrix<f64, N, N>,
    /// Upper factor `U = L^T` with `Omega = L L^T = U^T U`; residuals are weighted as `r = U e`.
    sqrt: SMatrix<f64, N, N>,
}

/// The information of a planar measurement `(x, y, theta)`.
pub type Information = InformationOf<3>;
/// The information of a 3-D measurement `(x, y, z, qx, qy, qz)`, in g2o's order.
pub type Information6 = InformationOf<6>;

impl<const N: usize> InformationOf<N> {
    /// Validates a full matrix: finite, symmetric (to a relative 1e-9), positive definite.
    pub fn new(m: SMatrix<f64, N, N>) -> Result<Self, InformationError> {
        if m.iter().any(|v| !v.is_finite()) {
            return Err(InformationError::NonFinite);
        }
        let scale = m.abs().max().max(f64::MIN_POSITIVE);
        for i in 0..N {
            for j in (i + 1)..N {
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
        if (0..N).any(|i| l[(i, i)] <= 0.0 || !l[(i, i)].is_finite()) {
            return Err(InformationError::NotPositiveDefinite);
        }
        Ok(InformationOf {
            m: sym,
            sqrt: l.transpose(),
        })
    }

    /// From the upper triangle row by row (g2o's order: `I11 I12 .. I1N I22 ..`), `N (N + 1) / 2`
    /// entries; `None` when the count is wrong.
    pub fn from_upper_rows(u: &[f64]) -> Option<Result<Self, InformationError>> {
        if u.len() != N * (N + 1) / 2 {
            return None;
        }
        let mut m = SMatrix::<f64, N, N>::zeros();
        let mut k = 0;
        for i in 0..N {
            for j in i..N {
                m[(i, j)] = u[k];
                m[(j, i)] = u[k];
                k += 1;
            }
        }
        Some(Self::new(m))
    }

    /// The upper triangle row by row, g2o's order.
    pub fn upper_rows(&self) -> Vec<f64> {
        (0..N)
            .flat_map(|i| (i..N).map(move |j| (i, j)))
            .map(|(i, j)| self.m[(i, j)])
            .collect()
    }

    /// Unit information.
    pub fn identity() -> Self {
        Self::new(SMatrix::identity()).expect("identity is SPD")
    }

    /// The information matrix `Omega`.
    pub fn matrix(&self) -> &SMatrix<f64, N, N> {
        &self.m
    }

    /// The upper-triangular square root `U` (`Omega = U^T U`).
    pub fn sqrt_upper(&self) -> &SMatrix<f64, N, N> {
        &self.sqrt
    }

    /// `e^T Omega e`.
    pub fn mahalanobis_sq(&self, e: &SVector<f64, N>) -> f64 {
        (self.sqrt * e).norm_squared()
    }
}

impl InformationOf<3> {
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

// As its rows, validated on the way in.
impl Serialize for Information {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        <[[f64; 3]; 3]>::from(*self).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Information {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let rows = <[[f64; 3]; 3]>::deserialize(d)?;
        Self::try_from(rows).map_err(serde::de::Error::custom)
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
