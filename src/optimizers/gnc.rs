//! GNC's outer loop, once above every backend: each round is a backend solve of the graph with every
//! GNC edge's information scaled by its weight (its group's loss switched off), warm-started where
//! the last round ended; between rounds the weights follow [`crate::robust::gnc`]'s schedule.
//! Residuals are normalised by each group's threshold (`q = s / c2`), so groups with different
//! thresholds share one `mu`.
use super::{Analysis, Backend, Solution, SolverOptions};
use crate::error::{Error, Result};
use crate::graph::{edge_chi2, PoseGraph};
use crate::noise::Information;
use crate::robust::gnc::{GncKind, Schedule, MAX_ROUNDS, MIN_WEIGHT};
use crate::robust::RobustLoss;

/// A GNC solve: the last round's solution, every edge's weight (1 for an edge without GNC) and the
/// number of rounds.
pub(super) struct GncSolve {
    pub solution: Solution,
    pub weights: Vec<f64>,
    pub rounds: usize,
}

/// Runs GNC on `g` (gauge fixed, at its initial guess) with `backend`.
pub(super) fn solve(
    g: &PoseGraph,
    backend: &dyn Backend,
    options: &SolverOptions,
    analysis: Option<Analysis>,
) -> Result<GncSolve> {
    let losses = options.robust.per_group(g);
    let mut inner = options.clone();
    // The first round, where GNC's paper solves least squares: DCS, whose bounded loss the false
    // loops cannot drag far from where the start is (least squares with 1000 random false loops on
    // M3500 ended 26 m off, and GNC stayed there).
    let mut first = options.clone();
    let mut kind = None;
    for (grp, loss) in g.groups().iter().zip(&losses) {
        let k = match loss {
            Some(RobustLoss::GncTls(_)) => GncKind::Tls,
            Some(RobustLoss::GncGm(_)) => GncKind::Gm,
            _ => continue,
        };
        if kind.is_some_and(|other| other != k) {
            return Err(Error::Options(
                "gnc:tls and gnc:gm cannot be mixed in one solve (one schedule runs them)".into(),
            ));
        }
        kind = Some(k);
        inner.robust.set_group(&grp.name, Some(RobustLoss::Trivial));
        first
            .robust
            .set_group(&grp.name, Some(RobustLoss::Dcs(1.0)));
    }
    let kind = kind.expect("solve_gnc needs a GNC loss");
    // (edge, threshold) of every GNC edge.
    let gnc_edges: Vec<(usize, f64)> = g
        .edges()
        .iter()
        .enumerate()
        .filter_map(|(k, e)| {
            losses[e.group.index()]
                .filter(|l| l.is_gnc())
                .map(|l| (k, l))
        })
        .map(|(k, l)| (k, l.scale().expect("GNC losses have a threshold")))
        .collect();
    let mut weights: Vec<f64> = vec![1.0; g.edges().len()];
    let mut weighted = g.clone();
    let mut schedule: Option<Schedule> = None;
    let mut total: Option<Solution> = None;
    for round in 1..=MAX_ROUNDS {
        for &(k, _) in &gnc_edges {
            let w = weights[k].max(MIN_WEIGHT);
            let info = Information::new(g.edges()[k].information.matrix() * w)
                .map_err(|e| Error::Invalid(format!("GNC weight {w} on edge {k}: {e}")))?;
            weighted.set_information(k, info);
        }
        let round_options = if round == 1 { &first } else { &inner };
        let sol = backend.solve_analysed(&weighted, round_options, analysis.clone())?;
        weighted.set_poses(&sol.poses);
        let q: Vec<f64> = gnc_edges
            .iter()
            .map(|&(k, c2)| edge_chi2(&g.edges()[k], &sol.poses) / c2)
            .collect();
        let total_sol = accumulate(total.take(), sol);
        match schedule.as_mut() {
            None => match Schedule::start(kind, 1.0, q.iter().copied().fold(0.0, f64::max)) {
                Some(s) => schedule = Some(s),
                // Every residual within its threshold: least squares is GNC's answer, once solved.
                None if round > 1 => return Ok(finish(total_sol, weights, round, kind)),
                None => {
                    total = Some(total_sol);
                    continue;
                }
            },
            Some(s) => s.advance(),
        }
        let s = schedule.expect("set above");
        let mut changed: f64 = 0.0;
        for (&(k, _), &q) in gnc_edges.iter().zip(&q) {
            let w = s.weight(q, 1.0);
            changed = changed.max((w - weights[k]).abs());
            weights[k] = w;
        }
        let binary = gnc_edges
            .iter()
            .all(|&(k, _)| weights[k] == 0.0 || weights[k] == 1.0);
        let settled = match kind {
            GncKind::Tls => binary,
            GncKind::Gm => s.at_loss(),
        };
        // The last solve used these weights already (the first used DCS, not weights): the answer.
        if settled && changed < 1e-9 && round > 1 {
            return Ok(finish(total_sol, weights, round, kind));
        }
        total = Some(total_sol);
    }
    let mut sol = total.expect("at least one round ran");
    sol.summary.warnings.push(format!(
        "GNC stopped after {MAX_ROUNDS} rounds before its weights settled"
    ));
    Ok(finish(sol, weights, MAX_ROUNDS, kind))
}

/// The rounds' summaries as one: counts and times added up, the first start and the last end.
fn accumulate(total: Option<Solution>, round: Solution) -> Solution {
    let Some(mut t) = total else {
        return round;
    };
    let (a, b) = (&mut t.summary, &round.summary);
    a.iterations += b.iterations;
    a.successful_steps += b.successful_steps;
    a.unsuccessful_steps += b.unsuccessful_steps;
    a.final_cost = b.final_cost;
    a.termination = b.termination;
    a.message.clone_from(&b.message);
    a.iterations_log.extend(b.iterations_log.iter().cloned());
    let (ta, tb) = (&mut a.timings, &b.timings);
    ta.preprocess_seconds += tb.preprocess_seconds;
    ta.residual_evaluation_seconds += tb.residual_evaluation_seconds;
    ta.jacobian_evaluation_seconds += tb.jacobian_evaluation_seconds;
    ta.linear_solver_seconds += tb.linear_solver_seconds;
    ta.minimizer_seconds += tb.minimizer_seconds;
    ta.postprocess_seconds += tb.postprocess_seconds;
    ta.solve_seconds += tb.solve_seconds;
    ta.total_seconds += tb.total_seconds;
    a.warnings.extend(b.warnings.iter().cloned());
    a.native_report.clone_from(&b.native_report);
    t.poses = round.poses;
    t
}

fn finish(mut solution: Solution, weights: Vec<f64>, rounds: usize, kind: GncKind) -> GncSolve {
    let name = match kind {
        GncKind::Tls => "tls",
        GncKind::Gm => "gm",
    };
    solution.summary.message = format!(
        "GNC ({name}): {rounds} rounds; the last: {}",
        solution.summary.message
    );
    GncSolve {
        solution,
        weights,
        rounds,
    }
}
