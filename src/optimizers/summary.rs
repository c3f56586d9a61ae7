//! What a solve reports: Ceres's `Solver::Summary`, for every backend.
use super::InitSummary;
use serde::Serialize;
use std::fmt::Write;

/// Why the minimiser stopped. Failures are errors, not terminations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Termination {
    /// A tolerance was met (see the message for which).
    Convergence,
    /// The iteration or time limit was reached first.
    NoConvergence,
}

impl Termination {
    /// As Ceres prints it.
    pub fn name(self) -> &'static str {
        match self {
            Termination::Convergence => "CONVERGENCE",
            Termination::NoConvergence => "NO_CONVERGENCE",
        }
    }
}

/// One row of the minimiser's progress, as Ceres prints it.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct IterationLog {
    /// 0 is the initial point.
    pub iteration: usize,
    /// Ceres's cost, `1/2 sum rho(e^T Omega e)`.
    pub cost: f64,
    /// Decrease of the cost this iteration.
    pub cost_change: f64,
    /// `max |x - Plus(x, -g)|`.
    pub gradient_max_norm: f64,
    /// Norm of the step taken (or tried).
    pub step_norm: f64,
    /// Actual over predicted decrease.
    pub relative_decrease: f64,
    /// The radius after this iteration (Gauss–Newton: the line search's step length).
    pub trust_region_radius: f64,
    /// Whether the step was accepted.
    pub step_is_successful: bool,
    /// Time this iteration took, s.
    pub iteration_seconds: f64,
}

/// Time spent per phase, in seconds.
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct Timings {
    /// Building the problem: the fill-reducing ordering and symbolic factorisation (made once per solve,
    /// before the initial guess, which reuses it), plus the backend's own (Ceres: its preprocessor).
    pub preprocess_seconds: f64,
    /// Evaluating residuals.
    pub residual_evaluation_seconds: f64,
    /// Evaluating Jacobians and forming `J^T J`.
    pub jacobian_evaluation_seconds: f64,
    /// Factorising and solving.
    pub linear_solver_seconds: f64,
    /// The whole minimiser loop.
    pub minimizer_seconds: f64,
    /// After the minimiser (copying the result out).
    pub postprocess_seconds: f64,
    /// The ordering, the initial guess and the backend's own total (what `solve_seconds` reports).
    pub solve_seconds: f64,
    /// Everything from validation to the checked result (reading a file is added by the CLI).
    pub total_seconds: f64,
}

/// One edge group of a solved graph.
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct GroupSummary {
    /// The group's name.
    pub name: String,
    /// `odometry`, `loop` or `prior`.
    pub kind: String,
    /// How many edges it has.
    pub edges: usize,
    /// Its robust loss (`cauchy:1`), or `none`.
    pub loss: String,
    /// `sum e^T Omega e` over its edges before and after.
    pub initial_chi2: f64,
    /// See `initial_chi2`.
    pub final_chi2: f64,
    /// Edges whose final weight is below [`super::REJECTED_BELOW`] (0 without a loss).
    pub rejected: usize,
}

/// What the plain least-squares solve that [`super::SolverOptions::plain_first`] runs first found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case", tag = "outcome")]
pub enum PlainFirst {
    /// Not run: no loss, a loss that does not reject (Huber, Cauchy), or the option off.
    #[default]
    NotRun,
    /// No edge's weight below [`super::REJECTED_BELOW`] at the plain optimum, and the edges the robust
    /// solve rejected (if any) consistent with the rest: the plain optimum is the solution.
    Kept {
        /// The test of the robust solve's rejected edges; `None` when it rejected none.
        left_out: Option<LeftOut>,
    },
    /// So many edges below the bound at the plain solve's start, which was not solved from.
    RejectedAtStart {
        /// The edges below the bound.
        edges: usize,
    },
    /// So many edges below the bound at the plain optimum.
    Rejected {
        /// The edges below the bound.
        edges: usize,
    },
    /// None below the bound at the plain optimum, but the robust solve's rejected edges are not
    /// consistent with the rest: the robust solution stands.
    Inconsistent {
        /// The test that failed.
        left_out: LeftOut,
    },
    /// The plain solve (or the refit without the rejected edges) failed or did not converge.
    Failed,
}

/// The test of the edges a robust solve rejected against the rest: how much chi2 drops when they are
/// left out (the plain optimum's against the rest's own), and the chi-square 99.9 % quantile for
/// their degrees of freedom.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct LeftOut {
    /// Edges left out.
    pub edges: usize,
    /// The drop in chi2.
    pub chi2_drop: f64,
    /// Its bound.
    pub bound: f64,
}

impl PlainFirst {
    /// Whether it did not run (then the JSON report leaves it out).
    pub fn not_run(&self) -> bool {
        *self == PlainFirst::NotRun
    }
}

/// The summary of one solve.
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct SolveSummary {
    /// The backend that solved it.
    pub backend: String,
    /// The minimiser that ran, as Ceres names it (`TRUST_REGION (DOGLEG, TRADITIONAL)`).
    pub minimizer: String,
    /// Where the minimiser started, and why.
    pub init: InitSummary,
    /// The linear solver actually used, with its library.
    pub linear_solver: String,
    /// Threads used.
    pub threads: usize,
    /// The robust losses, as `--robust` takes them.
    pub robust: String,
    /// Vertices of the graph.
    pub vertices: usize,
    /// Those not held fixed.
    pub free_vertices: usize,
    /// Edges of the graph.
    pub edges: usize,
    /// Per edge group, in the graph's order: its edges, loss and chi2.
    pub groups: Vec<GroupSummary>,
    /// `sum e^T Omega e` at the graph's own poses and after, without robust losses (the g2o
    /// objective); the minimiser's start is `init.chi2`.
    pub initial_chi2: f64,
    /// See `initial_chi2`.
    pub final_chi2: f64,
    /// The backend's minimised cost, `1/2 sum rho(e^T Omega e)` (equals chi2/2 without robust losses), at
    /// the minimiser's start and end.
    pub initial_cost: f64,
    /// See `initial_cost`.
    pub final_cost: f64,
    /// Every edge's final weight, in edge order, when some edge has a robust loss (else empty): its
    /// loss's `rho'(e^T Omega e)` at the solution (DCS's `d^2`), or GNC's last weight (0 rejects).
    pub edge_weights: Vec<f64>,
    /// GNC's rounds (each a backend solve; 0 without GNC).
    pub robust_rounds: usize,
    /// The plain solve run first under rejecting losses, and what it found.
    #[serde(default, skip_serializing_if = "PlainFirst::not_run")]
    pub plain_first: PlainFirst,
    /// Successful plus unsuccessful steps (Ceres's "Iterations"; GNC: over all rounds).
    pub iterations: usize,
    /// Steps accepted.
    pub successful_steps: usize,
    /// Steps rejected.
    pub unsuccessful_steps: usize,
    /// Why it stopped; `None` before a solve.
    pub termination: Option<Termination>,
    /// The minimiser's own words on why it stopped.
    pub message: String,
    /// Time per phase.
    pub timings: Timings,
    /// Every iteration.
    pub iterations_log: Vec<IterationLog>,
    /// Vertex ids held fixed to remove the gauge freedom.
    pub gauge_fixed: Vec<u64>,
    /// What the caller should know about the result, as sentences.
    pub warnings: Vec<String>,
    /// The backend's own report, verbatim (Ceres's `FullReport()`); empty for the Rust backend.
    #[serde(skip)]
    pub native_report: String,
}

/// [`super::REJECTED_BELOW`], for the report's sentences.
const REJECTED: f64 = super::REJECTED_BELOW;

impl SolveSummary {
    /// A Ceres-like `FullReport()`.
    pub fn full_report(&self) -> String {
        let mut s = String::new();
        let t = &self.timings;
        let _ = writeln!(s, "rfslam solver summary ({} backend)", self.backend);
        let _ = writeln!(s);
        let _ = writeln!(s, "{:<34}{:>16}", "Vertices", self.vertices);
        let _ = writeln!(
            s,
            "{:<34}{:>16}",
            "  free (parameter blocks)", self.free_vertices
        );
        let _ = writeln!(
            s,
            "{:<34}{:>16}",
            "  fixed",
            self.vertices - self.free_vertices
        );
        let _ = writeln!(s, "{:<34}{:>16}", "Edges (residual blocks)", self.edges);
        let _ = writeln!(s, "{:<34}{:>16}", "Minimizer", self.minimizer);
        let init = &self.init;
        let _ = writeln!(
            s,
            "{:<34}{:>16}",
            "Initial guess",
            format!("{} (asked: {})", init.used, init.requested)
        );
        let _ = writeln!(s, "  {}", init.reason);
        let _ = writeln!(s, "{:<34}{:>16}", "Linear solver", self.linear_solver);
        let _ = writeln!(s, "{:<34}{:>16}", "Threads", self.threads);
        let _ = writeln!(s, "{:<34}{:>16}", "Robust losses", self.robust);
        for g in &self.groups {
            let rejected = if g.loss == "none" {
                String::new()
            } else {
                format!(", {} rejected", g.rejected)
            };
            // A space between, however long the group's name (the columns add up as elsewhere).
            let _ = writeln!(
                s,
                "{:<34} {:>15}",
                format!("  {} ({}, {})", g.name, g.kind, g.loss),
                format!("{} edges{rejected}", g.edges)
            );
        }
        let rejected: Vec<String> = self
            .edge_weights
            .iter()
            .enumerate()
            .filter(|(_, &w)| w < super::REJECTED_BELOW)
            .map(|(k, w)| format!("{k} ({w:.1e})"))
            .collect();
        if !rejected.is_empty() {
            let more = if rejected.len() > 8 { ", ..." } else { "" };
            let _ = writeln!(
                s,
                "  rejected edges (index, weight): {}{more}",
                rejected[..rejected.len().min(8)].join(", ")
            );
        }
        let plain = match self.plain_first {
            PlainFirst::NotRun => String::new(),
            PlainFirst::Kept { left_out: None } => {
                format!("kept (no edge below weight {REJECTED} at its optimum)")
            }
            PlainFirst::Kept { left_out: Some(t) } => format!(
                "kept (no edge below weight {REJECTED} at its optimum; leaving out the {} edges the robust solve rejected lowers chi2 by {:.3}, within {:.3})",
                t.edges, t.chi2_drop, t.bound
            ),
            PlainFirst::RejectedAtStart { edges } => format!(
                "{edges} edges below weight {REJECTED} at its start, so the robust solve ran"
            ),
            PlainFirst::Rejected { edges } => format!(
                "{edges} edges below weight {REJECTED} at its optimum, so the robust solve ran"
            ),
            PlainFirst::Inconsistent { left_out: t } => format!(
                "not kept: leaving out the {} edges the robust solve rejected lowers chi2 by {:.3}, beyond {:.3}",
                t.edges, t.chi2_drop, t.bound
            ),
            PlainFirst::Failed => "failed or did not converge, so the robust solve ran".into(),
        };
        if !plain.is_empty() {
            let _ = writeln!(s, "  plain least squares first: {plain}");
        }
        if self.robust_rounds > 0 {
            let _ = writeln!(s, "{:<34}{:>16}", "GNC rounds", self.robust_rounds);
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "{:<34}{:>16.9e}", "Initial chi2", self.initial_chi2);
        let _ = writeln!(s, "{:<34}{:>16.9e}", "  at the initial guess", init.chi2);
        let _ = writeln!(s, "{:<34}{:>16.9e}", "Final chi2", self.final_chi2);
        let _ = writeln!(
            s,
            "{:<34}{:>16.9e}",
            "Initial cost (1/2 sum rho)", self.initial_cost
        );
        let _ = writeln!(s, "{:<34}{:>16.9e}", "Final cost", self.final_cost);
        let _ = writeln!(
            s,
            "{:<34}{:>16.9e}",
            "Change",
            self.initial_cost - self.final_cost
        );
        let _ = writeln!(s);
        let _ = writeln!(s, "{:<34}{:>16}", "Iterations", self.iterations);
        let _ = writeln!(
            s,
            "{:<34}{:>16}",
            "  successful steps", self.successful_steps
        );
        let _ = writeln!(
            s,
            "{:<34}{:>16}",
            "  unsuccessful steps", self.unsuccessful_steps
        );
        let _ = writeln!(s);
        let _ = writeln!(s, "Time (in seconds):");
        let _ = writeln!(s, "{:<34}{:>16.6}", "Initial guess", init.seconds);
        let _ = writeln!(s, "{:<34}{:>16.6}", "Preprocessor", t.preprocess_seconds);
        let _ = writeln!(
            s,
            "{:<34}{:>16.6}",
            "  Residual evaluation", t.residual_evaluation_seconds
        );
        let _ = writeln!(
            s,
            "{:<34}{:>16.6}",
            "  Jacobian evaluation", t.jacobian_evaluation_seconds
        );
        let _ = writeln!(
            s,
            "{:<34}{:>16.6}",
            "  Linear solver", t.linear_solver_seconds
        );
        let _ = writeln!(s, "{:<34}{:>16.6}", "Minimizer", t.minimizer_seconds);
        let _ = writeln!(s, "{:<34}{:>16.6}", "Postprocessor", t.postprocess_seconds);
        let _ = writeln!(s, "{:<34}{:>16.6}", "Solve", t.solve_seconds);
        let _ = writeln!(s, "{:<34}{:>16.6}", "Total", t.total_seconds);
        let _ = writeln!(s);
        let term = self.termination.map(|t| t.name()).unwrap_or("NOT RUN");
        let _ = writeln!(s, "Termination: {:>24} ({})", term, self.message);
        if !self.gauge_fixed.is_empty() {
            let ids: Vec<String> = self
                .gauge_fixed
                .iter()
                .take(10)
                .map(|i| i.to_string())
                .collect();
            let more = if self.gauge_fixed.len() > 10 {
                ", ..."
            } else {
                ""
            };
            let _ = writeln!(s, "Gauge: held fixed vertex {}{}", ids.join(", "), more);
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        s
    }

    /// The per-iteration table, as Ceres's `minimizer_progress_to_stdout`.
    pub fn iteration_table(&self) -> String {
        let mut s = String::from(
            "iter      cost      cost_change  |gradient|   |step|    tr_ratio  tr_radius  iter_time\n",
        );
        for it in &self.iterations_log {
            let _ = writeln!(
                s,
                "{:>4} {:>12.6e} {:>12.2e} {:>10.2e} {:>9.2e} {:>9.2e} {:>10.2e} {:>9.2e}",
                it.iteration,
                it.cost,
                it.cost_change,
                it.gradient_max_norm,
                it.step_norm,
                it.relative_decrease,
                it.trust_region_radius,
                it.iteration_seconds
            );
        }
        s
    }
}
