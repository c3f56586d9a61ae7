//! Solving with noise levels estimated from the data: solve, estimate each group's variance factor at
//! the solution ([`super::variance_factors`]), rescale the group's variances, and solve again
//! from there, until every factor of a round is within the tolerance of 1. A last solve from the given
//! poses with the final variances makes the returned summary a plain solve of the reweighted graph.
use super::variance_factors::{estimate, ComponentEstimate, Part, VarianceGroup};
use super::{require_positive, solve, Backend, InitialGuess, Solution, SolverOptions};
use crate::error::{Error, Result};
use crate::graph::PoseGraph;
use serde::{Deserialize, Serialize};

/// How variance components are estimated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarianceOptions {
    /// The groups whose variances are estimated; every other edge keeps its noise model.
    pub groups: Vec<VarianceGroup>,
    /// Estimation rounds at most (each one solve).
    pub max_rounds: usize,
    /// Stop when every factor of a round is within this of 1.
    pub tolerance: f64,
    /// Hutchinson probes per group for the redundancy.
    pub probes: usize,
    /// A group's total factor is clamped to `[1 / max_factor, max_factor]`.
    pub max_factor: f64,
}

impl Default for VarianceOptions {
    fn default() -> Self {
        VarianceOptions {
            groups: Vec::new(),
            max_rounds: 10,
            tolerance: 0.05,
            probes: 64,
            max_factor: 1e3,
        }
    }
}

/// What the estimation did: every round's estimates and the total factor per group.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarianceReport {
    /// Each round's estimates, in `groups` order.
    pub rounds: Vec<Vec<ComponentEstimate>>,
    /// Each group's total variance factor (the product over rounds), in `groups` order.
    pub factors: Vec<(VarianceGroup, f64)>,
    /// Whether the last round's factors were all within the tolerance.
    pub converged: bool,
    /// Groups left at their noise model because their edges have a robust loss: the loss's weights and
    /// the factor feed each other (a smaller variance makes more edges outliers, whose small weights
    /// make the variance smaller still).
    pub skipped_robust: Vec<VarianceGroup>,
}

impl VarianceReport {
    /// A small table: group, rows, redundancy and total factor.
    pub fn table(&self) -> String {
        let mut s = String::from(
            "| edges | part | rows | redundancy | variance factor |\n|---|---|---|---|---|\n",
        );
        let last = self.rounds.last();
        for (i, (g, f)) in self.factors.iter().enumerate() {
            let est = last.and_then(|r| r.get(i));
            s += &format!(
                "| {} | {} | {} | {} | {:.3} |\n",
                g.group,
                g.part.name(),
                est.map_or(0, |e| e.rows),
                est.map_or("-".into(), |e| format!("{:.1}", e.redundancy)),
                f
            );
        }
        s
    }
}

/// Solves `graph` with the groups' variances estimated; returns the solution, the reweighted graph
/// (its poses the given ones) and the report.
pub fn solve_estimating_variances(
    graph: &PoseGraph,
    backend: &dyn Backend,
    options: &SolverOptions,
    vopts: &VarianceOptions,
) -> Result<(Solution, PoseGraph, VarianceReport)> {
    solve_estimating_variances_from(graph, None, backend, options, vopts)
}

/// As [`solve_estimating_variances`], with `first` the solve of `graph` from its poses when the caller
/// already has it (it is done here otherwise).
pub fn solve_estimating_variances_from(
    graph: &PoseGraph,
    first: Option<Solution>,
    backend: &dyn Backend,
    options: &SolverOptions,
    vopts: &VarianceOptions,
) -> Result<(Solution, PoseGraph, VarianceReport)> {
    require_positive("variance-component tolerance", vopts.tolerance)?;
    if !(vopts.max_factor.is_finite() && vopts.max_factor > 1.0) {
        return Err(Error::Options(format!(
            "variance-component max_factor must exceed 1, got {}",
            vopts.max_factor
        )));
    }
    let (groups, skipped_robust): (Vec<VarianceGroup>, Vec<VarianceGroup>) =
        vopts.groups.iter().cloned().partition(|g| {
            let kind = graph.group_id(&g.group).map(|id| graph.group(id).kind);
            kind.is_none_or(|k| options.robust.loss(&g.group, k).is_none())
        });
    let vopts = &VarianceOptions {
        groups,
        ..vopts.clone()
    };
    let mut factors: Vec<f64> = vec![1.0; vopts.groups.len()];
    let mut rounds = Vec::new();
    let mut converged = vopts.groups.is_empty();
    let mut current = graph.clone();
    // A warm start is already better than any initial guess.
    let warm_options = SolverOptions {
        init: InitialGuess::Odometry,
        ..options.clone()
    };
    let mut solution = match first {
        Some(s) => s,
        None => solve(&current, backend, options)?,
    };
    for _ in 0..vopts.max_rounds {
        if converged {
            break;
        }
        let est = estimate(
            &current,
            &solution.poses,
            &options.robust,
            &vopts.groups,
            vopts.probes,
        )
        .map_err(|message| Error::Solve {
            backend: backend.name(),
            message: format!("variance-component estimation: {message}"),
        })?;
        converged = true;
        for (f, e) in factors.iter_mut().zip(&est) {
            if let Some(round) = e.factor {
                let total = (*f * round).clamp(1.0 / vopts.max_factor, vopts.max_factor);
                converged &= (total / *f - 1.0).abs() <= vopts.tolerance;
                *f = total;
            }
        }
        rounds.push(est);
        current = reweighted(graph, &vopts.groups, &factors)?;
        if converged {
            break;
        }
        // Warm start: the next round begins where this one ended.
        let mut warm = current.clone();
        warm.set_poses(&solution.poses);
        solution = solve(&warm, backend, &warm_options)?;
    }
    if !rounds.is_empty() {
        solution = solve(&current, backend, options)?;
    }
    let report = VarianceReport {
        rounds,
        factors: vopts.groups.iter().cloned().zip(factors).collect(),
        converged,
        skipped_robust,
    };
    Ok((solution, current, report))
}

/// `graph` with each group's variances multiplied by its factor.
fn reweighted(graph: &PoseGraph, groups: &[VarianceGroup], factors: &[f64]) -> Result<PoseGraph> {
    let mut g = graph.clone();
    for (k, e) in graph.edges().iter().enumerate() {
        let factor = |part: Part| {
            groups
                .iter()
                .zip(factors)
                .find(|(g, _)| g.part == part && g.group == graph.group(e.group).name)
                .map_or(1.0, |(_, f)| *f)
        };
        let (p, h) = (factor(Part::Position), factor(Part::Heading));
        if p != 1.0 || h != 1.0 {
            let info = e
                .information
                .with_variances_scaled(p, h)
                .map_err(|err| Error::Invalid(format!("reweighting edge {k}: {err}")))?;
            g.set_information(k, info);
        }
    }
    Ok(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::graph::EdgeKind;
    use crate::optimizers::RustBackend;
    use crate::synth::GridWorld;

    /// A grid world whose odometry variances are stated 4x too small and whose loop variances 4x too
    /// large: the estimation must find factors near 4 and 1/4 for both parts.
    #[test]
    fn recovers_misstated_noise_levels() {
        let world = GridWorld {
            poses: 800,
            correlation: 0.0,
            loop_probability: 0.8,
            seed: 3,
            ..Default::default()
        };
        let generated = world.generate();
        let mut g = generated.graph.clone();
        for (k, e) in generated.graph.edges().iter().enumerate() {
            let f = if e.kind == EdgeKind::Odometry {
                0.25
            } else {
                4.0
            };
            g.set_information(k, e.information.with_variances_scaled(f, f).unwrap());
        }
        let groups: Vec<VarianceGroup> = ["odometry", "loop"]
            .into_iter()
            .flat_map(|group| {
                [Part::Position, Part::Heading].map(|part| VarianceGroup {
                    group: group.into(),
                    part,
                })
            })
            .collect();
        let vopts = VarianceOptions {
            groups,
            ..Default::default()
        };
        let options = SolverOptions::default();
        let (solution, reweighted, report) =
            solve_estimating_variances(&g, &RustBackend, &options, &vopts).unwrap();
        assert!(report.converged, "{report:?}");
        for (group, f) in &report.factors {
            let want = if group.group == "odometry" { 4.0 } else { 0.25 };
            assert!(
                (f / want - 1.0).abs() < 0.3,
                "{group:?}: factor {f}, want about {want}\n{}",
                report.table()
            );
        }
        // The returned graph carries the estimated variances, and the solution solves it.
        assert_eq!(reweighted.edges().len(), g.edges().len());
        assert_eq!(solution.poses.len(), g.vertices().len());
        // Deterministic: the same input gives the same factors, bit for bit.
        let (_, _, again) = solve_estimating_variances(&g, &RustBackend, &options, &vopts).unwrap();
        assert_eq!(again, report);
    }

    #[test]
    fn groups_under_a_robust_loss_keep_their_model() {
        let g = GridWorld {
            poses: 200,
            correlation: 0.0,
            ..Default::default()
        }
        .generate()
        .graph;
        let mut options = SolverOptions::default();
        options = SolverOptions {
            robust: crate::robust::RobustPolicy::on_loops(crate::robust::RobustLoss::Cauchy(1.0)),
            ..options
        };
        let vopts = VarianceOptions {
            groups: vec![
                VarianceGroup {
                    group: "odometry".into(),
                    part: Part::Position,
                },
                VarianceGroup {
                    group: "loop".into(),
                    part: Part::Position,
                },
            ],
            ..Default::default()
        };
        let (_, _, report) =
            solve_estimating_variances(&g, &RustBackend, &options, &vopts).unwrap();
        assert_eq!(report.factors.len(), 1);
        assert_eq!(report.factors[0].0.group, "odometry");
        assert_eq!(report.skipped_robust, vec![vopts.groups[1].clone()]);
    }

    #[test]
    fn rejects_bad_options() {
        let g = GridWorld {
            poses: 50,
            ..Default::default()
        }
        .generate()
        .graph;
        let bad = VarianceOptions {
            tolerance: 0.0,
            ..Default::default()
        };
        assert!(
            solve_estimating_variances(&g, &RustBackend, &SolverOptions::default(), &bad).is_err()
        );
    }
}
