//! What a solve is asked to do: the linear solver, the minimiser, and every option with its default
//! (`SolverOptions`), checked before anything runs.
use super::InitialGuess;
use crate::error::{Error, Result};
pub use crate::linear::FillOrdering;
use crate::robust::RobustPolicy;
use serde::{Deserialize, Serialize};

/// The most threads a solve takes (Ceres's own checks refuse more).
pub const MAX_THREADS: usize = 1024;
/// The most iterations a solve takes: Ceres counts them in an `int`.
pub const MAX_ITERATIONS: usize = i32::MAX as usize;

/// The linear solver used for each Levenberg–Marquardt step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinearSolver {
    /// Sparse Cholesky of the normal equations (Ceres: SuiteSparse CHOLMOD; Rust: faer's supernodal LLT,
    /// or a block simplicial LLT where the fill is light).
    SparseNormalCholesky,
    /// Dense Cholesky of the normal equations: only for small graphs.
    DenseNormalCholesky,
    /// Dense QR of the Jacobian (Ceres only).
    DenseQr,
    /// Conjugate gradients on the normal equations (Ceres only; inexact steps).
    Cgnr,
}

crate::names!(LinearSolver, "linear solver" {
    SparseNormalCholesky => "sparse_normal_cholesky",
    DenseNormalCholesky => "dense_normal_cholesky",
    DenseQr => "dense_qr",
    Cgnr => "cgnr",
});

/// The minimiser: how each step is chosen from the normal equations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Minimizer {
    /// Levenberg–Marquardt under Ceres's trust-region rules (Ceres: `TRUST_REGION` with
    /// `LEVENBERG_MARQUARDT`, its default), step for step on both backends.
    #[serde(rename = "lm")]
    LevenbergMarquardt,
    /// Powell's dogleg (Ceres: `TRUST_REGION` with `DOGLEG`, `TRADITIONAL_DOGLEG`): the Gauss–Newton
    /// step when it fits the trust region, so near the optimum it is Gauss–Newton; a rejected step
    /// only shrinks the region and reuses the factorisation.
    #[default]
    #[serde(rename = "dogleg")]
    Dogleg,
    /// Gauss–Newton with a backtracking (Armijo) line search: the cheapest iteration. Rust backend
    /// only: Ceres has no Gauss–Newton minimiser (its trust-region strategies are `lm` and `dogleg`, its
    /// line-search directions quasi-Newton), so the Ceres backend rejects it with an error naming
    /// `dogleg`, which takes the same steps near the optimum.
    #[serde(rename = "gn")]
    GaussNewton,
}

crate::names!(Minimizer, "minimizer" {
    LevenbergMarquardt => "lm",
    Dogleg => "dogleg",
    GaussNewton => "gn",
});

impl Minimizer {
    /// As the summary reports it, in Ceres's words where Ceres has it.
    pub fn describe(self) -> &'static str {
        match self {
            Minimizer::LevenbergMarquardt => "TRUST_REGION (LEVENBERG_MARQUARDT)",
            Minimizer::Dogleg => "TRUST_REGION (DOGLEG, TRADITIONAL)",
            Minimizer::GaussNewton => "LINE_SEARCH (GAUSS_NEWTON, ARMIJO)",
        }
    }
}

/// Solver options. The stopping rules, trust-region parameters and iteration limit are Ceres 2.1's
/// `Solver::Options` defaults, so both backends stop under the same rules; the minimiser (dogleg) and
/// the initial guess (LAGO) differ from Ceres's (Levenberg–Marquardt from the given poses), so that a
/// default solve reaches the optimum of every standard graph within those 50 iterations (MITb needs
/// 373 Levenberg–Marquardt iterations from its odometry, 19 dogleg iterations from LAGO).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolverOptions {
    /// Maximum number of iterations (successful plus unsuccessful steps). Ceres: 50.
    pub max_iterations: usize,
    /// How each step is chosen. Ceres: Levenberg–Marquardt.
    #[serde(default)]
    pub minimizer: Minimizer,
    /// Where the minimiser starts. Ceres: the given poses (`odometry`).
    #[serde(default)]
    pub init: InitialGuess,
    /// Threads for evaluation and factorisation. Ceres: 1.
    pub threads: usize,
    /// Stop when `|cost change| <= function_tolerance * cost`. Ceres: 1e-6.
    pub function_tolerance: f64,
    /// Stop when `max |x - Plus(x, -gradient)| <= gradient_tolerance`. Ceres: 1e-10.
    pub gradient_tolerance: f64,
    /// Stop when `|dx| <= parameter_tolerance * (|x| + parameter_tolerance)`. Ceres: 1e-8.
    pub parameter_tolerance: f64,
    /// Initial trust region radius (the inverse of LM's initial damping). Ceres: 1e4.
    pub initial_trust_region_radius: f64,
    /// Ceres: 1e16.
    pub max_trust_region_radius: f64,
    /// Stop when the radius falls below this. Ceres: 1e-32.
    pub min_trust_region_radius: f64,
    /// A step is accepted when actual/predicted decrease exceeds this. Ceres: 1e-3.
    pub min_relative_decrease: f64,
    /// Clamp of the LM diagonal `diag(J^T J)`. Ceres: 1e-6 and 1e32.
    pub min_lm_diagonal: f64,
    /// See `min_lm_diagonal`.
    pub max_lm_diagonal: f64,
    /// The least damping of the dogleg's and Gauss–Newton's step, relative to the Jacobi-scaled
    /// diagonal: they solve `(J^T J + mu D^2) dx = -g` with Ceres's fixed `mu >= 1e-8`, and `D^2` is
    /// clamped at `gauss_newton_damping / 1e-8` (on both backends, so Ceres's dogleg takes the same
    /// steps). Ceres's own dogleg is `1e-8`; at that damping ill-conditioned graphs crawl (ais2klinik:
    /// 41 iterations, stopped 9.5e-5 above its optimum), at 1e-12 they take Gauss–Newton's steps
    /// (ais2klinik: 5 iterations to rel 1e-7).
    #[serde(default = "default_gauss_newton_damping")]
    pub gauss_newton_damping: f64,
    /// Wall-clock limit for the minimiser. Ceres: 1e9 s.
    pub max_solver_time_seconds: f64,
    /// The linear solver of each step.
    pub linear_solver: LinearSolver,
    /// Fill-reducing ordering of the sparse Cholesky. Ceres: AMD; here `auto` (nested dissection when its
    /// factor has under 0.6 of AMD's nonzeros), decided once for both backends.
    #[serde(default)]
    pub ordering: FillOrdering,
    /// Robust loss per edge kind.
    pub robust: RobustPolicy,
    /// Under rejecting losses only (DCS, GNC: [`RobustLoss::rejects`]), solve without them first, and
    /// keep that optimum when no edge is an outlier there by its own loss: no edge's weight below
    /// [`super::REJECTED_BELOW`], and the edges the robust solve rejects consistent with the rest by a
    /// chi-square test (docs/SOLVER.md). Else the robust solution stands. Without it DCS ends at its
    /// own minimum, which on CSAIL, FR079 and MITb leaves true loops out. Default true.
    ///
    /// [`RobustLoss::rejects`]: crate::robust::RobustLoss::rejects
    #[serde(default = "default_plain_first")]
    pub plain_first: bool,
}

fn default_plain_first() -> bool {
    true
}

fn default_gauss_newton_damping() -> f64 {
    1e-12
}

/// Ceres's dogleg's least `mu` (`kMinMu`), which the dogleg and Gauss–Newton share.
pub(crate) const MIN_GAUSS_NEWTON_MU: f64 = 1e-8;

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            max_iterations: 50,
            minimizer: Minimizer::default(),
            init: InitialGuess::default(),
            threads: 1,
            function_tolerance: 1e-6,
            gradient_tolerance: 1e-10,
            parameter_tolerance: 1e-8,
            initial_trust_region_radius: 1e4,
            max_trust_region_radius: 1e16,
            min_trust_region_radius: 1e-32,
            min_relative_decrease: 1e-3,
            min_lm_diagonal: 1e-6,
            max_lm_diagonal: 1e32,
            gauss_newton_damping: default_gauss_newton_damping(),
            max_solver_time_seconds: 1e9,
            linear_solver: LinearSolver::SparseNormalCholesky,
            ordering: FillOrdering::Auto,
            robust: RobustPolicy::none(),
            plain_first: default_plain_first(),
        }
    }
}

impl SolverOptions {
    /// The clamp `[min, max]` of the diagonal `D^2` that damps each step: the LM diagonal for
    /// Levenberg–Marquardt, capped at `gauss_newton_damping / 1e-8` for the dogleg and Gauss–Newton.
    pub fn diagonal_bounds(&self) -> (f64, f64) {
        let max = match self.minimizer {
            Minimizer::LevenbergMarquardt => self.max_lm_diagonal,
            Minimizer::Dogleg | Minimizer::GaussNewton => self
                .max_lm_diagonal
                .min(self.gauss_newton_damping / MIN_GAUSS_NEWTON_MU),
        };
        (self.min_lm_diagonal, max)
    }

    /// Rejects options no backend can act on, before anything crosses into C++.
    pub fn validate(&self) -> Result<()> {
        self.robust.check().map_err(Error::Options)?;
        let positive = [
            (
                "initial_trust_region_radius",
                self.initial_trust_region_radius,
            ),
            ("max_trust_region_radius", self.max_trust_region_radius),
            ("min_trust_region_radius", self.min_trust_region_radius),
            ("min_lm_diagonal", self.min_lm_diagonal),
            ("max_lm_diagonal", self.max_lm_diagonal),
            ("max_solver_time_seconds", self.max_solver_time_seconds),
            ("gauss_newton_damping", self.gauss_newton_damping),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::Options(format!(
                    "{name} must be positive and finite, got {v}"
                )));
            }
        }
        let non_negative = [
            ("function_tolerance", self.function_tolerance),
            ("gradient_tolerance", self.gradient_tolerance),
            ("parameter_tolerance", self.parameter_tolerance),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::Options(format!(
                    "{name} must be non-negative and finite, got {v}"
                )));
            }
        }
        if !(self.min_relative_decrease > 0.0 && self.min_relative_decrease < 1.0) {
            return Err(Error::Options(format!(
                "min_relative_decrease must lie in (0, 1), got {}",
                self.min_relative_decrease
            )));
        }
        if self.initial_trust_region_radius > self.max_trust_region_radius
            || self.min_trust_region_radius > self.initial_trust_region_radius
        {
            return Err(Error::Options(
                "need min_trust_region_radius <= initial_trust_region_radius <= max_trust_region_radius".into(),
            ));
        }
        if self.min_lm_diagonal > self.max_lm_diagonal {
            return Err(Error::Options(
                "min_lm_diagonal must not exceed max_lm_diagonal".into(),
            ));
        }
        let (min, max) = self.diagonal_bounds();
        if min > max {
            return Err(Error::Options(format!(
                "gauss_newton_damping {:e} is below min_lm_diagonal * 1e-8 = {:e}",
                self.gauss_newton_damping,
                min * MIN_GAUSS_NEWTON_MU
            )));
        }
        if !(1..=MAX_THREADS).contains(&self.threads) {
            return Err(Error::Options(format!(
                "threads must be in 1..={MAX_THREADS}, got {}",
                self.threads
            )));
        }
        if self.max_iterations > MAX_ITERATIONS {
            return Err(Error::Options("max_iterations is too large".into()));
        }
        Ok(())
    }
}
