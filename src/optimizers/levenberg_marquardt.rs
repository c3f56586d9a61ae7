//! The pure-Rust backend: Levenberg–Marquardt under Ceres's trust-region rules (step quality, radius
//! update, Jacobi scaling, LM diagonal clamping, the same termination tests in the same order), so its
//! iteration counts can be compared with the Ceres backend's one for one.
use super::normal_equations::{Linearization, Problem};
use super::{
    Backend, IterationLog, LinearSolver, Solution, SolveSummary, SolverOptions, Termination,
};
use crate::error::{Error, Result};
use crate::graph::PoseGraph;
use crate::linear::{DenseCholesky, NormalSolver, SparseCholesky};
use crate::variables::{wrap_angle, Pose2};
use std::time::Instant;

/// Consecutive invalid steps tolerated before giving up (Ceres's default).
const MAX_CONSECUTIVE_INVALID_STEPS: usize = 5;

/// Levenberg–Marquardt in Rust with faer's sparse Cholesky.
#[derive(Clone, Copy, Debug, Default)]
pub struct RustBackend;

impl Backend for RustBackend {
    fn name(&self) -> &'static str {
        "rust"
    }

    fn solve(&self, graph: &PoseGraph, options: &SolverOptions) -> Result<Solution> {
        let start = Instant::now();
        let problem = Problem::new(graph, options);
        let solver: Box<dyn NormalSolver> = match options.linear_solver {
            LinearSolver::SparseNormalCholesky => Box::new(
                SparseCholesky::new(problem.pattern.clone(), options.threads, options.ordering)
                    .map_err(|message| Error::Solve { backend: "rust", message })?,
            ),
            LinearSolver::DenseNormalCholesky => Box::new(DenseCholesky::new(problem.pattern.clone())),
            other => {
                return Err(Error::Options(format!(
                    "the rust backend supports sparse_normal_cholesky and dense_normal_cholesky, not {}",
                    other.name()
                )))
            }
        };
        let preprocess = start.elapsed().as_secs_f64();
        let mut lm = Minimizer::new(&problem, solver, options, graph.poses());
        lm.summary.timings.preprocess_seconds = preprocess;
        lm.run()?;
        let Minimizer { x, mut summary, .. } = lm;
        summary.timings.solve_seconds = start.elapsed().as_secs_f64();
        summary.timings.total_seconds = summary.timings.solve_seconds;
        Ok(Solution { poses: x, summary })
    }

    fn marginals(&self, graph: &PoseGraph, options: &SolverOptions) -> Result<super::Marginals> {
        super::marginals::rust_marginals(graph, options)
    }
}

/// Ceres's `Plus` for our manifold: Euclidean in x, y; the angle wrapped.
fn plus(x: &[Pose2], free: &[usize], dx: &[f64], out: &mut [Pose2]) {
    out.copy_from_slice(x);
    for (b, &v) in free.iter().enumerate() {
        let p = &x[v];
        out[v] = Pose2::new(
            p.x + dx[3 * b],
            p.y + dx[3 * b + 1],
            wrap_angle(p.theta + dx[3 * b + 2]),
        );
    }
}

fn free_norm(x: &[Pose2], free: &[usize]) -> f64 {
    free.iter()
        .map(|&v| x[v].x * x[v].x + x[v].y * x[v].y + x[v].theta * x[v].theta)
        .sum::<f64>()
        .sqrt()
}

fn free_distance(a: &[Pose2], b: &[Pose2], free: &[usize]) -> f64 {
    free.iter()
        .map(|&v| {
            let (p, q) = (a[v], b[v]);
            (p.x - q.x).powi(2) + (p.y - q.y).powi(2) + (p.theta - q.theta).powi(2)
        })
        .sum::<f64>()
        .sqrt()
}

/// What one iteration did.
struct Step {
    cost: f64,
    cost_change: f64,
    step_norm: f64,
    relative_decrease: f64,
    successful: bool,
}

impl Step {
    fn rejected(cost: f64) -> Self {
        Step {
            cost,
            cost_change: 0.0,
            step_norm: 0.0,
            relative_decrease: 0.0,
            successful: false,
        }
    }
}

/// The trust-region loop, state for state as Ceres's `TrustRegionMinimizer` with the
/// `LevenbergMarquardtStrategy`.
struct Minimizer<'a> {
    p: &'a Problem,
    solver: Box<dyn NormalSolver>,
    o: &'a SolverOptions,
    x: Vec<Pose2>,
    /// Norm of the current point; -1 until the first accepted step, as in Ceres.
    x_norm: f64,
    lin: Linearization,
    scaling: Vec<f64>,
    radius: f64,
    decrease_factor: f64,
    summary: SolveSummary,
    start: Instant,
}

impl<'a> Minimizer<'a> {
    fn new(
        p: &'a Problem,
        solver: Box<dyn NormalSolver>,
        o: &'a SolverOptions,
        x: Vec<Pose2>,
    ) -> Self {
        let summary = SolveSummary {
            backend: "rust".into(),
            linear_solver: solver.describe(),
            threads: o.threads,
            robust: o.robust.describe(),
            free_vertices: p.free.len(),
            edges: p.num_edges(),
            ..Default::default()
        };
        Minimizer {
            lin: Linearization::new(p),
            scaling: vec![1.0; p.dim()],
            p,
            solver,
            o,
            x,
            x_norm: -1.0,
            radius: o.initial_trust_region_radius,
            decrease_factor: 2.0,
            summary,
            start: Instant::now(),
        }
    }

    fn fail(&self, message: String) -> Error {
        Error::Solve {
            backend: "rust",
            message,
        }
    }

    fn linearize(&mut self) -> Result<()> {
        let t = &mut self.summary.timings;
        let (mut rs, mut js) = (t.residual_evaluation_seconds, t.jacobian_evaluation_seconds);
        let ok = self.lin.evaluate(self.p, &self.x, &mut rs, &mut js);
        t.residual_evaluation_seconds = rs;
        t.jacobian_evaluation_seconds = js;
        if ok {
            Ok(())
        } else {
            Err(self.fail("residual and Jacobian evaluation gave non-finite values".into()))
        }
    }

    /// `max |x - Plus(x, -g)|`.
    fn gradient_max_norm(&self) -> f64 {
        let g = &self.lin.g;
        let mut m: f64 = 0.0;
        for (b, &v) in self.p.free.iter().enumerate() {
            let th = self.x[v].theta;
            m = m
                .max(g[3 * b].abs())
                .max(g[3 * b + 1].abs())
                .max((th - wrap_angle(th - g[3 * b + 2])).abs());
        }
        m
    }

    /// Records an iteration, as Ceres's `IterationSummary`, after the radius was updated.
    fn log(&mut self, iteration: usize, step: Step, t: Instant) {
        self.summary.iterations_log.push(IterationLog {
            iteration,
            cost: step.cost,
            cost_change: step.cost_change,
            gradient_max_norm: self.gradient_max_norm(),
            step_norm: step.step_norm,
            relative_decrease: step.relative_decrease,
            trust_region_radius: self.radius,
            step_is_successful: step.successful,
            iteration_seconds: t.elapsed().as_secs_f64(),
        });
        if step.successful {
            self.summary.successful_steps += 1;
        } else {
            self.summary.unsuccessful_steps += 1;
        }
    }

    fn converge(&mut self, termination: Termination, message: String) {
        self.summary.termination = Some(termination);
        self.summary.message = message;
    }

    /// After each iteration: time, iteration count, gradient (successful steps only), radius.
    fn can_continue(&mut self, iteration: usize, successful: bool) -> bool {
        let elapsed = self.start.elapsed().as_secs_f64() + self.summary.timings.preprocess_seconds;
        if elapsed >= self.o.max_solver_time_seconds {
            self.converge(
                Termination::NoConvergence,
                format!(
                    "Maximum solver time reached. Total solver time: {elapsed:e} >= {:e}.",
                    self.o.max_solver_time_seconds
                ),
            );
            return false;
        }
        if iteration >= self.o.max_iterations {
            self.converge(
                Termination::NoConvergence,
                format!("Maximum number of iterations reached. Number of iterations: {iteration}."),
            );
            return false;
        }
        let gmax = self
            .summary
            .iterations_log
            .last()
            .map_or(f64::INFINITY, |l| l.gradient_max_norm);
        if successful && gmax <= self.o.gradient_tolerance {
            self.converge(
                Termination::Convergence,
                format!(
                    "Gradient tolerance reached. Gradient max norm: {gmax:e} <= {:e}",
                    self.o.gradient_tolerance
                ),
            );
            return false;
        }
        if self.radius <= self.o.min_trust_region_radius {
            self.converge(
                Termination::Convergence,
                format!(
                    "Minimum trust region radius reached. Trust region radius: {:e} <= {:e}",
                    self.radius, self.o.min_trust_region_radius
                ),
            );
            return false;
        }
        true
    }

    fn step_accepted(&mut self, quality: f64) {
        self.radius /= (1.0f64 / 3.0).max(1.0 - (2.0 * quality - 1.0).powi(3));
        self.radius = self.radius.min(self.o.max_trust_region_radius);
        self.decrease_factor = 2.0;
    }

    fn step_rejected(&mut self) {
        self.radius /= self.decrease_factor;
        self.decrease_factor *= 2.0;
    }

    /// Solves the damped, Jacobi-scaled normal equations; `None` if the factorisation fails.
    fn compute_step(&mut self, a: &mut [f64], dx: &mut [f64]) -> Option<()> {
        let pat = &self.p.pattern;
        a.copy_from_slice(&self.lin.h);
        for k in 0..self.p.dim() {
            let d = pat.diagonal_index(k);
            let s = self.scaling[k];
            // Ceres clamps diag((J S)^T (J S)) and divides by the radius; undo S to stay unscaled.
            let diag =
                (s * s * self.lin.h[d]).clamp(self.o.min_lm_diagonal, self.o.max_lm_diagonal);
            a[d] += diag / self.radius / (s * s);
        }
        if !self.solver.factorize(a) {
            return None;
        }
        for (d, g) in dx.iter_mut().zip(&self.lin.g) {
            *d = -g;
        }
        self.solver.solve_in_place(dx);
        dx.iter().all(|v| v.is_finite()).then_some(())
    }

    fn run(&mut self) -> Result<()> {
        self.start = Instant::now();
        let n = self.p.dim();
        let t0 = Instant::now();
        self.linearize()?;
        let init_cost = self.lin.cost;
        self.summary.initial_cost = init_cost;
        if n == 0 {
            self.summary.final_cost = init_cost;
            self.converge(
                Termination::Convergence,
                "No free vertices: nothing to optimise.".into(),
            );
            return Ok(());
        }
        // Jacobi scaling from the first Jacobian's column norms.
        for k in 0..n {
            self.scaling[k] = 1.0 / (1.0 + self.lin.h[self.p.pattern.diagonal_index(k)].sqrt());
        }
        self.log(
            0,
            Step {
                successful: true,
                ..Step::rejected(init_cost)
            },
            t0,
        );
        let mut a = vec![0.0; self.p.pattern.nnz()];
        let mut dx = vec![0.0; n];
        let mut candidate = self.x.clone();
        let mut iteration = 0;
        let mut successful = true;
        let mut invalid_steps = 0;
        let minimizer_start = Instant::now();
        while self.can_continue(iteration, successful) {
            iteration += 1;
            let it_start = Instant::now();
            let cost = self.lin.cost;
            let ls = Instant::now();
            let step = self.compute_step(&mut a, &mut dx);
            self.summary.timings.linear_solver_seconds += ls.elapsed().as_secs_f64();
            let model_change = step.map(|_| self.lin.model_cost_change(self.p, &dx));
            let Some(model_change) = model_change.filter(|m| *m > 0.0) else {
                invalid_steps += 1;
                if invalid_steps >= MAX_CONSECUTIVE_INVALID_STEPS {
                    return Err(self.fail(format!(
                        "Number of consecutive invalid steps more than Solver::Options::max_num_consecutive_invalid_steps: {MAX_CONSECUTIVE_INVALID_STEPS}"
                    )));
                }
                self.step_rejected();
                successful = false;
                self.log(iteration, Step::rejected(cost), it_start);
                continue;
            };
            invalid_steps = 0;
            plus(&self.x, &self.p.free, &dx, &mut candidate);
            let rt = Instant::now();
            let candidate_cost = self.p.cost(&candidate);
            self.summary.timings.residual_evaluation_seconds += rt.elapsed().as_secs_f64();
            let step_norm = free_distance(&self.x, &candidate, &self.p.free);
            if step_norm <= self.o.parameter_tolerance * (self.x_norm + self.o.parameter_tolerance)
            {
                let rel = step_norm / (self.x_norm + self.o.parameter_tolerance);
                self.converge(
                    Termination::Convergence,
                    format!(
                        "Parameter tolerance reached. Relative step_norm: {rel:e} <= {:e}.",
                        self.o.parameter_tolerance
                    ),
                );
                break;
            }
            let cost_change = cost - candidate_cost;
            if cost_change.abs() <= self.o.function_tolerance * cost {
                self.converge(
                    Termination::Convergence,
                    format!(
                        "Function tolerance reached. |cost_change|/cost: {:e} <= {:e}",
                        cost_change.abs() / cost,
                        self.o.function_tolerance
                    ),
                );
                break;
            }
            let quality = cost_change / model_change;
            if quality > self.o.min_relative_decrease {
                std::mem::swap(&mut self.x, &mut candidate);
                self.x_norm = free_norm(&self.x, &self.p.free);
                self.linearize()?;
                self.step_accepted(quality);
                successful = true;
                let step = Step {
                    cost: self.lin.cost,
                    cost_change,
                    step_norm,
                    relative_decrease: quality,
                    successful: true,
                };
                self.log(iteration, step, it_start);
            } else {
                self.step_rejected();
                successful = false;
                let step = Step {
                    cost: candidate_cost,
                    cost_change,
                    step_norm,
                    relative_decrease: quality,
                    successful: false,
                };
                self.log(iteration, step, it_start);
            }
        }
        self.summary.timings.minimizer_seconds = minimizer_start.elapsed().as_secs_f64();
        self.summary.final_cost = self.lin.cost;
        self.summary.iterations = self.summary.successful_steps + self.summary.unsuccessful_steps;
        Ok(())
    }
}
