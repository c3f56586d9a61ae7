//! Completing a solve, by one definition for every backend and both dimensions: chi2, timings,
//! weights, groups, gauge and warnings.
use super::initialization::InitSummary;
use super::{Backend, GroupSummary, Solution, SolverOptions, Termination, REJECTED_BELOW};
use crate::error::{Error, Result};
use crate::graph::PoseGraph;
use crate::residuals::Residual;
use std::time::Instant;

/// What preparing a graph found, for the summary.
pub(crate) struct Found {
    pub(crate) gauge: Vec<u64>,
    pub(crate) warnings: Vec<String>,
    pub(crate) initial_chi2: f64,
    pub(crate) analysis_seconds: f64,
}

/// Every edge's final weight: GNC's where it ran, else its loss's `rho'` at its chi2 (1 without one).
pub(crate) fn edge_weights<P: Residual>(
    g: &PoseGraph<P>,
    poses: &[P],
    options: &SolverOptions,
    gnc: Option<&[f64]>,
) -> Vec<f64> {
    let losses = options.robust.per_group(g);
    g.edges()
        .iter()
        .enumerate()
        .map(|(k, e)| match losses[e.group.index()] {
            Some(l) if l.is_gnc() => {
                gnc.map_or_else(|| l.weight(crate::graph::edge_chi2(e, poses)), |w| w[k])
            }
            Some(l) => l.weight(crate::graph::edge_chi2(e, poses)),
            None => 1.0,
        })
        .collect()
}

/// Each group's edges, loss, chi2 before and after, and edges rejected (weight below
/// [`REJECTED_BELOW`]).
fn group_summaries<P: Residual>(
    g: &PoseGraph<P>,
    poses: &[P],
    options: &SolverOptions,
    weights: &[f64],
) -> Vec<GroupSummary> {
    let losses = options.robust.per_group(g);
    let mut out: Vec<GroupSummary> = g
        .groups()
        .iter()
        .zip(&losses)
        .map(|(grp, loss)| GroupSummary {
            name: grp.name.clone(),
            kind: grp.kind.name().into(),
            loss: loss.map_or("none".into(), |l| l.to_string()),
            ..Default::default()
        })
        .collect();
    let initial = g.poses();
    for (k, e) in g.edges().iter().enumerate() {
        let s = &mut out[e.group.index()];
        s.edges += 1;
        if weights.get(k).is_some_and(|&w| w < REJECTED_BELOW) {
            s.rejected += 1;
        }
        s.initial_chi2 += crate::graph::edge_chi2(e, &initial);
        s.final_chi2 += crate::graph::edge_chi2(e, poses);
    }
    out.retain(|s| s.edges > 0);
    out
}

/// What [`solve`] and [`solve3`] learnt before the backend ran, for the summary.
pub(crate) struct Completion {
    pub(crate) found: Found,
    pub(crate) init: InitSummary,
    pub(crate) gnc_weights: Option<Vec<f64>>,
}

/// Ends a solve begun at `started`: puts `g` back at its `given` poses, checks the backend's solution
/// and completes its summary by one definition, whatever the backend minimised internally: chi2,
/// timings, weights, groups, gauge and warnings.
pub(crate) fn complete<P: Residual>(
    mut sol: Solution<P>,
    (g, given, started): (&mut PoseGraph<P>, &[P], Instant),
    backend: &dyn Backend,
    options: &SolverOptions,
    c: Completion,
) -> Result<Solution<P>> {
    g.set_poses(given);
    let Completion {
        found:
            Found {
                gauge,
                warnings,
                initial_chi2,
                analysis_seconds,
            },
        init,
        gnc_weights,
    } = c;
    if sol.poses.iter().any(|p| !p.is_finite()) {
        return Err(Error::Solve {
            backend: backend.name(),
            message: "the solution has non-finite poses".into(),
        });
    }
    // chi2 is computed here, by one definition, whatever the backend minimised internally.
    sol.summary.vertices = g.vertices().len();
    sol.summary.initial_chi2 = initial_chi2;
    // The ordering and the initial guess are part of the solve.
    sol.summary.timings.preprocess_seconds += analysis_seconds;
    sol.summary.timings.solve_seconds += analysis_seconds + init.seconds;
    sol.summary.init = init;
    sol.summary.final_chi2 = g.chi2_at(&sol.poses);
    if !options.robust.is_empty() {
        sol.summary.edge_weights = edge_weights(g, &sol.poses, options, gnc_weights.as_deref());
    }
    sol.summary.groups = group_summaries(g, &sol.poses, options, &sol.summary.edge_weights);
    sol.summary.gauge_fixed = gauge;
    sol.summary.warnings.extend(warnings);
    if sol.summary.termination == Some(Termination::NoConvergence) {
        sol.summary.warnings.push(format!(
            "the solve stopped before converging ({}): the estimate may not be the optimum; allow more iterations",
            sol.summary.message.trim_end_matches('.')
        ));
    }
    sol.summary.timings.total_seconds = started.elapsed().as_secs_f64();
    Ok(sol)
}
