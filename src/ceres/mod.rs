//! The Ceres Solver backend: the graph crosses into C++ (`cpp/bridge.cc`) in one call as one struct of
//! flat arrays (`Graph2d`), with shared enums for every choice, and
//! comes back as poses plus Ceres's `Solver::Summary`. C++ exceptions become `Err`; inputs Ceres would
//! abort on are rejected before the call.
use crate::error::{Error, Result};
use crate::graph::{PoseGraph, PoseGraph3};
use crate::linear::ordering::analyse;
use crate::linear::{BlockPattern, FillOrdering};
use crate::optimizers::{
    Backend, IterationLog, LinearSolver, Minimizer, Solution, Solution3, SolveSummary,
    SolverOptions, Termination, Timings,
};
use crate::variables::{wrap_angle, Pose, Pose2, Pose3};
use std::time::Instant;

mod flatten;

use flatten::{flatten, flatten3};

#[cxx::bridge(namespace = "rfslam::ffi")]
mod ffi {
    /// Ceres's linear solver.
    #[repr(u8)]
    enum LinearSolverKind {
        SparseNormalCholesky,
        DenseNormalCholesky,
        DenseQr,
        Cgnr,
    }

    /// Ceres's trust-region strategy (the dogleg is `TRADITIONAL_DOGLEG`).
    #[repr(u8)]
    enum StrategyKind {
        LevenbergMarquardt,
        Dogleg,
    }

    /// A loss function: `Trivial` is none (a null `LossFunction*`).
    #[repr(u8)]
    enum LossKind {
        Trivial,
        Huber,
        Cauchy,
        Dcs,
    }

    /// Ceres's `TerminationType`.
    #[repr(u8)]
    enum TerminationKind {
        Convergence,
        NoConvergence,
        Failure,
        UserSuccess,
        UserFailure,
    }

    struct CeresOptions {
        max_iterations: i32,
        threads: i32,
        function_tolerance: f64,
        gradient_tolerance: f64,
        parameter_tolerance: f64,
        initial_trust_region_radius: f64,
        max_trust_region_radius: f64,
        min_trust_region_radius: f64,
        min_relative_decrease: f64,
        min_lm_diagonal: f64,
        max_lm_diagonal: f64,
        max_solver_time_seconds: f64,
        linear_solver: LinearSolverKind,
        trust_region_strategy: StrategyKind,
    }

    struct LossSpec {
        kind: LossKind,
        scale: f64,
    }

    /// The whole graph, crossing in one call: 3 pose values per vertex; edge k joins `edge_from[k]`
    /// (ignored for a prior) to `edge_to[k]` with 3 measurement values and the 9 row-major values of the
    /// upper square-root information, and the loss `losses[edge_loss[k]]`.
    struct Graph2d {
        poses: Vec<f64>,
        fixed: Vec<bool>,
        edge_is_prior: Vec<bool>,
        edge_from: Vec<u32>,
        edge_to: Vec<u32>,
        measurements: Vec<f64>,
        sqrt_info: Vec<f64>,
        edge_loss: Vec<u32>,
        losses: Vec<LossSpec>,
    }

    /// A 3-D graph as [`Graph2d`] holds a 2-D one: 7 pose values per vertex and per measurement
    /// (`x y z qx qy qz qw`), and 36 row-major values of the upper square-root information per edge.
    struct Graph3d {
        poses: Vec<f64>,
        fixed: Vec<bool>,
        edge_is_prior: Vec<bool>,
        edge_from: Vec<u32>,
        edge_to: Vec<u32>,
        measurements: Vec<f64>,
        sqrt_info: Vec<f64>,
        edge_loss: Vec<u32>,
        losses: Vec<LossSpec>,
    }

    struct CeresIteration {
        iteration: i32,
        cost: f64,
        cost_change: f64,
        gradient_max_norm: f64,
        step_norm: f64,
        relative_decrease: f64,
        trust_region_radius: f64,
        step_is_successful: bool,
        iteration_seconds: f64,
    }

    struct CeresSummary {
        termination: TerminationKind,
        message: String,
        initial_cost: f64,
        final_cost: f64,
        successful_steps: i32,
        unsuccessful_steps: i32,
        free_parameter_blocks: i32,
        preprocessor_seconds: f64,
        minimizer_seconds: f64,
        postprocessor_seconds: f64,
        total_seconds: f64,
        residual_evaluation_seconds: f64,
        jacobian_evaluation_seconds: f64,
        linear_solver_seconds: f64,
        linear_solver: String,
        full_report: String,
        iterations: Vec<CeresIteration>,
    }

    unsafe extern "C++" {
        include!("rfslam-graph/cpp/bridge.h");

        fn solve_pose_graph_2d(
            graph: &mut Graph2d,
            options: &CeresOptions,
            elimination_group: &[i32],
        ) -> Result<CeresSummary>;

        fn solve_pose_graph_3d(
            graph: &mut Graph3d,
            options: &CeresOptions,
            elimination_group: &[i32],
        ) -> Result<CeresSummary>;

        fn pose_graph_2d_covariances(
            graph: &mut Graph2d,
            threads: i32,
            covariances: &mut [f64],
        ) -> Result<()>;
    }
}

/// Ceres 2.1+ (Debian's libceres-dev: SuiteSparse CHOLMOD) through the C++ bridge.
#[derive(Clone, Copy, Debug, Default)]
pub struct CeresBackend;

/// Consecutive pivots of a nested-dissection order that share one Ceres elimination group. Ceres 2.1
/// (it has no `NESDIS` option) orders the groups by constrained AMD, which with one pose per group took
/// 1.4 s of its 1.7 s preprocessing on the 100k crowd; runs of 16 take 0.3 s at the same fill.
const CERES_GROUP_PIVOTS: usize = 16;

/// The elimination group of each vertex for Ceres's `linear_solver_ordering` (empty: Ceres's own AMD).
/// `Auto` is decided by the analysis the Rust backend makes; a nested-dissection order is handed over as
/// groups of [`CERES_GROUP_PIVOTS`] consecutive pivots, each ordered within by Ceres's AMD.
fn ceres_ordering<P: Pose>(
    graph: &PoseGraph<P>,
    o: &SolverOptions,
    analysis: Option<crate::optimizers::Analysis>,
) -> Result<Vec<i32>> {
    if o.linear_solver != LinearSolver::SparseNormalCholesky || o.ordering == FillOrdering::Amd {
        return Ok(Vec::new());
    }
    // The pattern is built only when it is needed: on city10000 it cost 3 % of the Ceres solve.
    if analysis
        .as_ref()
        .is_some_and(|a| a.0.ordering == FillOrdering::Amd)
    {
        return Ok(Vec::new());
    }
    let (pattern, block_of, _) = BlockPattern::of_free_poses(graph);
    let analysis = match analysis {
        Some(a) => a.0,
        None => analyse(&pattern, o.ordering).map_err(|message| Error::Solve {
            backend: "ceres",
            message,
        })?,
    };
    if analysis.ordering == FillOrdering::Amd || pattern.n_blocks() >= i32::MAX as usize {
        return Ok(Vec::new());
    }
    // Fixed poses in group 0 (Ceres drops them), the free pose at elimination step k in group
    // k / CERES_GROUP_PIVOTS + 1.
    Ok(block_of
        .iter()
        .map(|b| {
            b.map_or(0, |b| {
                (analysis.blocks.perm_inv[b as usize] / CERES_GROUP_PIVOTS) as i32 + 1
            })
        })
        .collect())
}

fn ceres_options(o: &SolverOptions) -> Result<ffi::CeresOptions> {
    let trust_region_strategy = match o.minimizer {
        Minimizer::LevenbergMarquardt => ffi::StrategyKind::LevenbergMarquardt,
        Minimizer::Dogleg => ffi::StrategyKind::Dogleg,
        Minimizer::GaussNewton => {
            return Err(Error::Options(
                "the ceres backend has no Gauss-Newton minimiser (Ceres's trust-region strategies are lm and dogleg, its line searches quasi-Newton): use --minimizer dogleg, which takes the Gauss-Newton step whenever it fits its trust region, or the rust backend".into(),
            ))
        }
    };
    Ok(ffi::CeresOptions {
        trust_region_strategy,
        max_iterations: o.max_iterations as i32,
        threads: o.threads as i32,
        function_tolerance: o.function_tolerance,
        gradient_tolerance: o.gradient_tolerance,
        parameter_tolerance: o.parameter_tolerance,
        initial_trust_region_radius: o.initial_trust_region_radius,
        max_trust_region_radius: o.max_trust_region_radius,
        min_trust_region_radius: o.min_trust_region_radius,
        min_relative_decrease: o.min_relative_decrease,
        // Ceres's dogleg damps its Gauss-Newton step by `1e-8 D^2` with `D^2` in these bounds: the cap
        // sets the damping of SolverOptions::gauss_newton_damping.
        min_lm_diagonal: o.diagonal_bounds().0,
        max_lm_diagonal: o.diagonal_bounds().1,
        max_solver_time_seconds: o.max_solver_time_seconds,
        linear_solver: match o.linear_solver {
            LinearSolver::SparseNormalCholesky => ffi::LinearSolverKind::SparseNormalCholesky,
            LinearSolver::DenseNormalCholesky => ffi::LinearSolverKind::DenseNormalCholesky,
            LinearSolver::DenseQr => ffi::LinearSolverKind::DenseQr,
            LinearSolver::Cgnr => ffi::LinearSolverKind::Cgnr,
        },
    })
}

/// Ceres's report lists an ordering's group sizes one by one; a nested-dissection order handed over as one
/// group per pose makes that line as long as the graph: it is cut to its first groups and a count.
fn shorten_orderings(report: &str) -> String {
    report
        .lines()
        .map(|l| {
            let long = l.trim_start().starts_with("Linear solver ordering") && l.len() > 120;
            match (long, l.rfind(' ')) {
                (true, Some(k)) => {
                    let groups = l[k + 1..].split(',').count();
                    format!("{} ... ({groups} groups)", &l[..100.min(l.len())])
                }
                _ => l.to_string(),
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
        + if report.ends_with('\n') { "\n" } else { "" }
}

fn fail(message: String) -> Error {
    Error::Solve {
        backend: "ceres",
        message,
    }
}

/// Ceres's termination, or its message as the error of a failed solve.
fn termination(s: &ffi::CeresSummary) -> Result<Termination> {
    match s.termination {
        ffi::TerminationKind::Convergence | ffi::TerminationKind::UserSuccess => {
            Ok(Termination::Convergence)
        }
        ffi::TerminationKind::NoConvergence => Ok(Termination::NoConvergence),
        _ => Err(fail(s.message.clone())),
    }
}

/// The solution and summary from Ceres's report, for a graph of any pose type.
fn solution<P: Pose>(
    graph: &PoseGraph<P>,
    options: &SolverOptions,
    start: Instant,
    s: &ffi::CeresSummary,
    poses: Vec<P>,
) -> Result<Solution<P>> {
    let termination = termination(s)?;
    let solve_seconds = start.elapsed().as_secs_f64();
    let summary = SolveSummary {
        backend: "ceres".into(),
        minimizer: options.minimizer.describe().into(),
        linear_solver: s.linear_solver.clone(),
        threads: options.threads,
        robust: options.robust.describe(),
        vertices: graph.vertices().len(),
        free_vertices: graph.vertices().iter().filter(|v| !v.fixed).count(),
        edges: graph.edges().len(),
        initial_cost: s.initial_cost,
        final_cost: s.final_cost,
        iterations: (s.successful_steps + s.unsuccessful_steps) as usize,
        successful_steps: s.successful_steps as usize,
        unsuccessful_steps: s.unsuccessful_steps as usize,
        termination: Some(termination),
        message: s.message.clone(),
        timings: Timings {
            preprocess_seconds: s.preprocessor_seconds,
            residual_evaluation_seconds: s.residual_evaluation_seconds,
            jacobian_evaluation_seconds: s.jacobian_evaluation_seconds,
            linear_solver_seconds: s.linear_solver_seconds,
            minimizer_seconds: s.minimizer_seconds,
            postprocess_seconds: s.postprocessor_seconds,
            solve_seconds,
            total_seconds: solve_seconds,
        },
        iterations_log: s
            .iterations
            .iter()
            .map(|it| IterationLog {
                iteration: it.iteration as usize,
                cost: it.cost,
                cost_change: it.cost_change,
                gradient_max_norm: it.gradient_max_norm,
                step_norm: it.step_norm,
                relative_decrease: it.relative_decrease,
                trust_region_radius: it.trust_region_radius,
                step_is_successful: it.step_is_successful,
                iteration_seconds: it.iteration_seconds,
            })
            .collect(),
        native_report: shorten_orderings(&s.full_report),
        ..Default::default()
    };
    Ok(Solution { poses, summary })
}

impl Backend for CeresBackend {
    fn name(&self) -> &'static str {
        "ceres"
    }

    fn solve_analysed(
        &self,
        graph: &PoseGraph,
        options: &SolverOptions,
        analysis: Option<crate::optimizers::Analysis>,
    ) -> Result<Solution> {
        let start = Instant::now();
        let ceres_options = ceres_options(options)?;
        let mut flat = flatten(graph, options)?;
        let ordering = ceres_ordering(graph, options, analysis)?;
        let s = ffi::solve_pose_graph_2d(&mut flat, &ceres_options, &ordering)
            .map_err(|e| fail(e.what().to_string()))?;
        // The bridge's 2-D blocks have no manifold (cpp/bridge.cc, Build): the free poses' angles come
        // back unwrapped; the fixed ones stay as given, as in the Rust backend.
        let poses = flat
            .poses
            .chunks_exact(3)
            .zip(&flat.fixed)
            .map(|(c, &fixed)| {
                let theta = if fixed { c[2] } else { wrap_angle(c[2]) };
                Pose2::new(c[0], c[1], theta)
            })
            .collect();
        solution(graph, options, start, &s, poses)
    }

    fn solve3_analysed(
        &self,
        graph: &PoseGraph3,
        options: &SolverOptions,
        analysis: Option<crate::optimizers::Analysis>,
    ) -> Result<Solution3> {
        let start = Instant::now();
        let ceres_options = ceres_options(options)?;
        let mut flat = flatten3(graph, options)?;
        let ordering = ceres_ordering(graph, options, analysis)?;
        let s = ffi::solve_pose_graph_3d(&mut flat, &ceres_options, &ordering)
            .map_err(|e| fail(e.what().to_string()))?;
        // Ceres's own words first: a failed solve may leave poses that are not poses.
        termination(&s)?;
        let poses = flat
            .poses
            .chunks_exact(7)
            .map(|c| {
                Pose3::from_xyz_quat([c[0], c[1], c[2]], [c[3], c[4], c[5], c[6]])
                    .ok_or_else(|| fail("Ceres returned a quaternion of zero length".into()))
            })
            .collect::<Result<Vec<_>>>()?;
        solution(graph, options, start, &s, poses)
    }

    fn marginals(
        &self,
        graph: &PoseGraph,
        options: &SolverOptions,
    ) -> Result<crate::optimizers::Marginals> {
        let start = Instant::now();
        let mut flat = flatten(graph, options)?;
        let mut out = vec![0.0; 9 * graph.vertices().len()];
        ffi::pose_graph_2d_covariances(&mut flat, options.threads as i32, &mut out).map_err(
            |e| Error::Solve {
                backend: "ceres",
                message: e.what().to_string(),
            },
        )?;
        let covariances = graph
            .vertices()
            .iter()
            .zip(out.chunks_exact(9))
            .map(|(v, c)| (!v.fixed).then(|| nalgebra::Matrix3::from_row_slice(c)))
            .collect();
        Ok(crate::optimizers::Marginals {
            covariances,
            seconds: start.elapsed().as_secs_f64(),
        })
    }
}

#[cfg(test)]
mod tests;
