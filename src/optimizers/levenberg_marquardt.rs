//! The pure-Rust backend and its Levenberg–Marquardt strategy, under Ceres's trust-region rules (step
//! quality, radius update, Jacobi scaling, LM diagonal clamping, the same termination tests in the same
//! order), so its iteration counts can be compared with the Ceres backend's one for one. The backend
//! runs the minimiser [`SolverOptions::minimizer`] names: this strategy, the dogleg, or Gauss–Newton.
use super::dogleg::Dogleg;
use super::normal_equations::{Problem, Tangent};
use super::trust_region::{minimize, Core, Strategy};
use super::{Analysis, Backend, LinearSolver, Minimizer, Solution, Solution3, SolverOptions};
use crate::error::{Error, Result};
use crate::graph::{PoseGraph, PoseGraph3};
use crate::linear::{DenseCholesky, NormalSolver, SparseCholesky};
use std::time::Instant;

/// The pure-Rust backend: Levenberg–Marquardt, dogleg or Gauss–Newton on faer's sparse Cholesky.
#[derive(Clone, Copy, Debug, Default)]
pub struct RustBackend;

impl Backend for RustBackend {
    fn name(&self) -> &'static str {
        "rust"
    }

    fn solve_analysed(
        &self,
        graph: &PoseGraph,
        options: &SolverOptions,
        analysis: Option<Analysis>,
    ) -> Result<Solution> {
        solve_on(graph, options, analysis)
    }

    fn solve3_analysed(
        &self,
        graph: &PoseGraph3,
        options: &SolverOptions,
        analysis: Option<Analysis>,
    ) -> Result<Solution3> {
        solve_on(graph, options, analysis)
    }

    fn marginals(&self, graph: &PoseGraph, options: &SolverOptions) -> Result<super::Marginals> {
        super::marginals::rust_marginals(graph, options)
    }
}

/// The pure-Rust solve of a graph of any pose type, from its own poses.
fn solve_on<P: Tangent<D>, const D: usize>(
    graph: &PoseGraph<P>,
    options: &SolverOptions,
    analysis: Option<Analysis>,
) -> Result<Solution<P>> {
    let start = Instant::now();
    if let Some(l) = options
        .robust
        .per_group(graph)
        .into_iter()
        .flatten()
        .find(|l| l.is_gnc())
    {
        return Err(super::gnc_outside_solve(l));
    }
    let problem = Problem::new(graph, options);
    let fail = |message| Error::Solve {
        backend: "rust",
        message,
    };
    let solver: Box<dyn NormalSolver> = match (options.linear_solver, analysis) {
        (LinearSolver::SparseNormalCholesky, Some(a)) => Box::new(
            SparseCholesky::from_analysis(problem.pattern.clone(), options.threads, a.0)
                .map_err(fail)?,
        ),
        (LinearSolver::SparseNormalCholesky, None) => Box::new(
            SparseCholesky::new(problem.pattern.clone(), options.threads, options.ordering)
                .map_err(fail)?,
        ),
        (LinearSolver::DenseNormalCholesky, _) => {
            Box::new(DenseCholesky::new(problem.pattern.clone()))
        }
        (other, _) => {
            return Err(Error::Options(format!(
            "the rust backend supports sparse_normal_cholesky and dense_normal_cholesky, not {}",
            other.name()
        )))
        }
    };
    let preprocess = start.elapsed().as_secs_f64();
    let mut core = Core::new(&problem, solver, options, graph.poses());
    core.summary.timings.preprocess_seconds = preprocess;
    match options.minimizer {
        Minimizer::LevenbergMarquardt => {
            minimize(&mut core, &mut LevenbergMarquardt::new(options))?
        }
        Minimizer::Dogleg => minimize(&mut core, &mut Dogleg::new(options))?,
        Minimizer::GaussNewton => super::gauss_newton::minimize(&mut core)?,
    }
    let Core { x, mut summary, .. } = core;
    summary.minimizer = options.minimizer.describe().into();
    summary.timings.solve_seconds = start.elapsed().as_secs_f64();
    summary.timings.total_seconds = summary.timings.solve_seconds;
    Ok(Solution { poses: x, summary })
}

/// Ceres's `LevenbergMarquardtStrategy`: `(J^T J + D / radius) dx = -g`, `D` the clamped diagonal of the
/// Jacobi-scaled `J^T J`.
pub(super) struct LevenbergMarquardt {
    radius: f64,
    decrease_factor: f64,
}

impl LevenbergMarquardt {
    pub(super) fn new(o: &SolverOptions) -> Self {
        LevenbergMarquardt {
            radius: o.initial_trust_region_radius,
            decrease_factor: 2.0,
        }
    }
}

impl<P: Tangent<D>, const D: usize> Strategy<P, D> for LevenbergMarquardt {
    fn compute_step(
        &mut self,
        core: &mut Core<'_, P, D>,
        a: &mut [f64],
        dx: &mut [f64],
    ) -> Option<()> {
        // Ceres damps by the clamped diagonal of the scaled J^T J over the trust region's radius.
        core.damped_step(1.0 / self.radius, a, dx)
    }

    fn step_accepted(&mut self, quality: f64, o: &SolverOptions) {
        self.radius /= (1.0f64 / 3.0).max(1.0 - (2.0 * quality - 1.0).powi(3));
        self.radius = self.radius.min(o.max_trust_region_radius);
        self.decrease_factor = 2.0;
    }

    fn step_rejected(&mut self) {
        self.radius /= self.decrease_factor;
        self.decrease_factor *= 2.0;
    }

    fn step_invalid(&mut self) {
        <Self as Strategy<P, D>>::step_rejected(self);
    }

    fn radius(&self) -> f64 {
        self.radius
    }
}
