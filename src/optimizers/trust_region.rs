//! The minimisers' shared state (point, linearisation, Jacobi scaling, summary, termination tests) and
//! the trust-region loop, state for state as Ceres's `TrustRegionMinimizer`: a [`Strategy`]
//! (Levenberg–Marquardt or dogleg) proposes each step and moves the radius.
use super::normal_equations::{Linearization, Problem, Tangent};
use super::{IterationLog, SolveSummary, SolverOptions, Termination};
use crate::error::{Error, Result};
use crate::linear::NormalSolver;
use crate::variables::Pose2;
use std::time::Instant;

/// Consecutive invalid steps tolerated before giving up (Ceres's default).
pub(super) const MAX_CONSECUTIVE_INVALID_STEPS: usize = 5;

/// Ceres's `Plus` on every free pose.
pub(super) fn plus<P: Tangent<D>, const D: usize>(
    x: &[P],
    free: &[usize],
    dx: &[f64],
    out: &mut [P],
) {
    out.copy_from_slice(x);
    for (b, &v) in free.iter().enumerate() {
        out[v] = x[v].retract(&dx[D * b..D * b + D]);
    }
}

pub(super) fn free_norm<P: Tangent<D>, const D: usize>(x: &[P], free: &[usize]) -> f64 {
    free.iter().map(|&v| x[v].norm_sq()).sum::<f64>().sqrt()
}

pub(super) fn free_distance<P: Tangent<D>, const D: usize>(
    a: &[P],
    b: &[P],
    free: &[usize],
) -> f64 {
    free.iter()
        .map(|&v| a[v].distance_sq(&b[v]))
        .sum::<f64>()
        .sqrt()
}

/// What one iteration did.
pub(super) struct Step {
    pub cost: f64,
    pub cost_change: f64,
    pub step_norm: f64,
    pub relative_decrease: f64,
    pub successful: bool,
}

impl Step {
    pub fn rejected(cost: f64) -> Self {
        Step {
            cost,
            cost_change: 0.0,
            step_norm: 0.0,
            relative_decrease: 0.0,
            successful: false,
        }
    }
}

/// A trust-region strategy: Ceres's `TrustRegionStrategy`.
pub(super) trait Strategy<P: Tangent<D> = Pose2, const D: usize = 3> {
    /// The step `dx` (unscaled) at the current linearisation; `None` when the linear solve fails.
    fn compute_step(
        &mut self,
        core: &mut Core<'_, P, D>,
        a: &mut [f64],
        dx: &mut [f64],
    ) -> Option<()>;
    fn step_accepted(&mut self, quality: f64, options: &SolverOptions);
    fn step_rejected(&mut self);
    fn step_invalid(&mut self);
    fn radius(&self) -> f64;
}

/// The state every minimiser shares.
pub(super) struct Core<'a, P: Tangent<D> = Pose2, const D: usize = 3> {
    pub p: &'a Problem<P, D>,
    pub solver: Box<dyn NormalSolver>,
    pub o: &'a SolverOptions,
    pub x: Vec<P>,
    /// Norm of the current point; -1 until the first accepted step, as in Ceres.
    pub x_norm: f64,
    pub lin: Linearization<D>,
    pub scaling: Vec<f64>,
    pub summary: SolveSummary,
    pub start: Instant,
}

impl<'a, P: Tangent<D>, const D: usize> Core<'a, P, D> {
    pub fn new(
        p: &'a Problem<P, D>,
        solver: Box<dyn NormalSolver>,
        o: &'a SolverOptions,
        x: Vec<P>,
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
        Core {
            lin: Linearization::new(p),
            scaling: vec![1.0; p.dim()],
            p,
            solver,
            o,
            x,
            x_norm: -1.0,
            summary,
            start: Instant::now(),
        }
    }

    pub fn fail(&self, message: String) -> Error {
        Error::Solve {
            backend: "rust",
            message,
        }
    }

    pub fn linearize(&mut self) -> Result<()> {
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

    /// The cost at `candidate`, timed as residual evaluation.
    pub fn cost_at(&mut self, candidate: &[P]) -> f64 {
        let rt = Instant::now();
        let c = self.p.cost(candidate);
        self.summary.timings.residual_evaluation_seconds += rt.elapsed().as_secs_f64();
        c
    }

    /// `max |x - Plus(x, -g)|`.
    pub fn gradient_max_norm(&self) -> f64 {
        let g = &self.lin.g;
        let mut m: f64 = 0.0;
        for (b, &v) in self.p.free.iter().enumerate() {
            m = m.max(self.x[v].gradient_max_norm(&g[D * b..D * b + D]));
        }
        m
    }

    /// Records an iteration, as Ceres's `IterationSummary`, after the radius was updated.
    pub fn log(&mut self, iteration: usize, step: Step, radius: f64, t: Instant) {
        self.summary.iterations_log.push(IterationLog {
            iteration,
            cost: step.cost,
            cost_change: step.cost_change,
            gradient_max_norm: self.gradient_max_norm(),
            step_norm: step.step_norm,
            relative_decrease: step.relative_decrease,
            trust_region_radius: radius,
            step_is_successful: step.successful,
            iteration_seconds: t.elapsed().as_secs_f64(),
        });
        if step.successful {
            self.summary.successful_steps += 1;
        } else {
            self.summary.unsuccessful_steps += 1;
        }
    }

    pub fn converge(&mut self, termination: Termination, message: String) {
        self.summary.termination = Some(termination);
        self.summary.message = message;
    }

    /// After each iteration: time, iteration count, gradient (successful steps only), radius.
    pub fn can_continue(&mut self, iteration: usize, successful: bool, radius: f64) -> bool {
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
        if radius <= self.o.min_trust_region_radius {
            self.converge(
                Termination::Convergence,
                format!(
                    "Minimum trust region radius reached. Trust region radius: {radius:e} <= {:e}",
                    self.o.min_trust_region_radius
                ),
            );
            return false;
        }
        true
    }

    /// The parameter-tolerance test on a candidate `step_norm` away; true (and converged) when met.
    pub fn parameter_tolerance_reached(&mut self, step_norm: f64) -> bool {
        let o = self.o;
        if step_norm <= o.parameter_tolerance * (self.x_norm + o.parameter_tolerance) {
            let rel = step_norm / (self.x_norm + o.parameter_tolerance);
            self.converge(
                Termination::Convergence,
                format!(
                    "Parameter tolerance reached. Relative step_norm: {rel:e} <= {:e}.",
                    o.parameter_tolerance
                ),
            );
            return true;
        }
        false
    }

    /// The function-tolerance test on a candidate's cost change; true (and converged) when met.
    pub fn function_tolerance_reached(&mut self, cost: f64, cost_change: f64) -> bool {
        if cost_change.abs() <= self.o.function_tolerance * cost {
            self.converge(
                Termination::Convergence,
                format!(
                    "Function tolerance reached. |cost_change|/cost: {:e} <= {:e}",
                    cost_change.abs() / cost,
                    self.o.function_tolerance
                ),
            );
            return true;
        }
        false
    }

    /// Evaluates the start; false when there is nothing to optimise (the summary says so).
    pub fn begin(&mut self) -> Result<bool> {
        self.start = Instant::now();
        let t0 = Instant::now();
        self.linearize()?;
        self.summary.initial_cost = self.lin.cost;
        if self.p.dim() == 0 {
            self.summary.final_cost = self.lin.cost;
            self.converge(
                Termination::Convergence,
                "No free vertices: nothing to optimise.".into(),
            );
            return Ok(false);
        }
        // Jacobi scaling from the first Jacobian's column norms.
        for k in 0..self.p.dim() {
            self.scaling[k] = 1.0 / (1.0 + self.lin.h[self.p.pattern.diagonal_index(k)].sqrt());
        }
        let cost = self.lin.cost;
        self.log(
            0,
            Step {
                successful: true,
                ..Step::rejected(cost)
            },
            self.o.initial_trust_region_radius,
            t0,
        );
        Ok(true)
    }

    pub fn finish(&mut self, minimizer_start: Instant) {
        self.summary.timings.minimizer_seconds = minimizer_start.elapsed().as_secs_f64();
        self.summary.final_cost = self.lin.cost;
        self.summary.iterations = self.summary.successful_steps + self.summary.unsuccessful_steps;
    }

    /// Factorises `H + mu * D` (`D` the diagonal of the Jacobi-scaled `J^T J` clamped to
    /// [`SolverOptions::diagonal_bounds`], unscaled again)
    /// and solves for `-g`; `None` when the factorisation fails or the step is not finite.
    pub fn damped_step(&mut self, mu: f64, a: &mut [f64], dx: &mut [f64]) -> Option<()> {
        let pat = &self.p.pattern;
        let (min, max) = self.o.diagonal_bounds();
        a.copy_from_slice(&self.lin.h);
        for k in 0..self.p.dim() {
            let d = pat.diagonal_index(k);
            let s = self.scaling[k];
            let diag = (s * s * self.lin.h[d]).clamp(min, max);
            a[d] += mu * diag / (s * s);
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
}

/// A step whose cost fell by more than this many times the model's prediction is tried longer.
const EXTEND_ABOVE: f64 = 1.5;
/// The longest extension, in steps.
const EXTEND_AT_MOST: f64 = 10.0;

/// Where the cost fell by `quality` times the model's prediction, the cost's curvature along the
/// step is `2 - quality` times the model's (a quadratic along the line), so the line's minimum is
/// `1 / (2 - quality)` steps away. Tries it; on a lower cost, puts it in `candidate` and returns its
/// cost and the longer step.
fn extend<P: Tangent<D>, const D: usize>(
    core: &mut Core<'_, P, D>,
    dx: &[f64],
    quality: f64,
    candidate: &mut [P],
    candidate_cost: f64,
) -> Option<(f64, Vec<f64>)> {
    let alpha = (1.0 / (2.0 - quality).max(1.0 / EXTEND_AT_MOST)).min(EXTEND_AT_MOST);
    let longer: Vec<f64> = dx.iter().map(|d| alpha * d).collect();
    let mut far = core.x.clone();
    plus(&core.x, &core.p.free, &longer, &mut far);
    let c = core.cost_at(&far);
    (c < candidate_cost).then(|| {
        candidate.copy_from_slice(&far);
        (c, longer)
    })
}

/// Ceres's trust-region loop with `strategy`.
pub(super) fn minimize<P: Tangent<D>, const D: usize>(
    core: &mut Core<'_, P, D>,
    strategy: &mut dyn Strategy<P, D>,
) -> Result<()> {
    if !core.begin()? {
        return Ok(());
    }
    let n = core.p.dim();
    let mut a = vec![0.0; core.p.pattern.nnz()];
    let mut dx = vec![0.0; n];
    let mut candidate = core.x.clone();
    let mut iteration = 0;
    let mut successful = true;
    let mut invalid_steps = 0;
    let minimizer_start = Instant::now();
    while core.can_continue(iteration, successful, strategy.radius()) {
        iteration += 1;
        let it_start = Instant::now();
        let cost = core.lin.cost;
        let ls = Instant::now();
        let step = strategy.compute_step(core, &mut a, &mut dx);
        core.summary.timings.linear_solver_seconds += ls.elapsed().as_secs_f64();
        let model_change = step.map(|_| core.lin.model_cost_change(core.p, &dx));
        let Some(model_change) = model_change.filter(|m| *m > 0.0) else {
            invalid_steps += 1;
            if invalid_steps >= MAX_CONSECUTIVE_INVALID_STEPS {
                return Err(core.fail(format!(
                    "Number of consecutive invalid steps more than Solver::Options::max_num_consecutive_invalid_steps: {MAX_CONSECUTIVE_INVALID_STEPS}"
                )));
            }
            strategy.step_invalid();
            successful = false;
            core.log(iteration, Step::rejected(cost), strategy.radius(), it_start);
            continue;
        };
        invalid_steps = 0;
        plus(&core.x, &core.p.free, &dx, &mut candidate);
        let candidate_cost = core.cost_at(&candidate);
        let step_norm = free_distance(&core.x, &candidate, &core.p.free);
        if core.parameter_tolerance_reached(step_norm) {
            break;
        }
        let cost_change = cost - candidate_cost;
        if core.function_tolerance_reached(cost, cost_change) {
            break;
        }
        let quality = cost_change / model_change;
        // An extended step is logged by its own numbers; the radius follows the model's quality on
        // the step it proposed (well above 1 here, so it grows as for any very good step).
        let mut logged = (cost_change, step_norm, quality);
        if P::EXTEND_STEPS && quality > EXTEND_ABOVE {
            if let Some((c, longer)) = extend(core, &dx, quality, &mut candidate, candidate_cost) {
                let model = core.lin.model_cost_change(core.p, &longer);
                let norm = free_distance(&core.x, &candidate, &core.p.free);
                logged = (cost - c, norm, (cost - c) / model);
            }
        }
        let (cost_change, step_norm, relative_decrease) = logged;
        if quality > core.o.min_relative_decrease {
            std::mem::swap(&mut core.x, &mut candidate);
            core.x_norm = free_norm(&core.x, &core.p.free);
            core.linearize()?;
            strategy.step_accepted(quality, core.o);
            successful = true;
            let step = Step {
                cost: core.lin.cost,
                cost_change,
                step_norm,
                relative_decrease,
                successful: true,
            };
            core.log(iteration, step, strategy.radius(), it_start);
        } else {
            strategy.step_rejected();
            successful = false;
            let step = Step {
                cost: candidate_cost,
                cost_change,
                step_norm,
                relative_decrease: quality,
                successful: false,
            };
            core.log(iteration, step, strategy.radius(), it_start);
        }
    }
    core.finish(minimizer_start);
    Ok(())
}
