//! The trust stage (beyond the paper): after the solve, the WiFi and turning loops held out a fold at a
//! time (`crate::stages::trust`); an estimate they do not confirm is replaced by dead reckoning.
use super::diagnostics::Diagnostics;
use super::optimization::solver_options;
use super::result::Solve;
use crate::config::{Config, EdgeGroup};
use crate::error::Result;
use crate::stages::trust::{held_out_cost, HeldOut, TrustReport};
use rfslam_graph::optimizers;

/// The groups the check holds out: loops claimed from WiFi and turns. Track links, anchors and chain
/// links stay in every solve: they are the protocol's dead reckoning.
const TESTED: [EdgeGroup; 2] = [EdgeGroup::FingerprintLoop, EdgeGroup::TurningLoop];

/// Checks `solved` against its held-out loops; with `trust.fallback`, an estimate not trusted becomes
/// dead reckoning: the solve with no WiFi or turning loop, the walks joined where the start protocol
/// puts them (the solve's summary kept, a warning saying so).
pub(super) fn check(
    mut solved: Solve,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Result<(Solve, TrustReport)> {
    let t = &cfg.trust;
    let graph = &solved.graph;
    let ids: Vec<_> = (TESTED.iter())
        .filter_map(|g| graph.group_id(g.name()))
        .collect();
    let tested: Vec<usize> = (graph.edges().iter().enumerate())
        .filter(|(_, e)| ids.contains(&e.group))
        .map(|(i, _)| i)
        .collect();
    let folds = t.folds.min(tested.len());
    let report = |held, dead, trusted, reason: String| TrustReport {
        loops: tested.len(),
        folds,
        held_out_cost: held,
        dead_reckoning_cost: dead,
        trusted,
        fell_back: false,
        reason,
    };
    if tested.is_empty() {
        let why = "no WiFi or turning loop: the estimate is the protocol's dead reckoning";
        return Ok((solved, report(None, None, Some(true), why.into())));
    }
    if graph.vertices().len() > t.max_nodes {
        let why = format!(
            "not checked: {} nodes, over trust.max_nodes ({})",
            graph.vertices().len(),
            t.max_nodes
        );
        warnings.push(format!("trust: {why}"));
        return Ok((solved, report(None, None, None, why)));
    }
    let backend = rfslam_graph::backends::by_name(&cfg.solver.backend)?;
    let opts = solver_options(cfg);
    let mut solve = |g: &rfslam_graph::graph::PoseGraph| {
        optimizers::solve(g, backend.as_ref(), &opts).map(|s| s.poses)
    };
    let link_group = graph.group_id(EdgeGroup::TrackLink.name());
    let links: Vec<usize> = (graph.edges().iter().enumerate())
        .filter(|(_, e)| Some(e.group) == link_group)
        .map(|(i, _)| i)
        .collect();
    let loss = cfg.loop_loss();
    let rho = |s: f64| loss.map_or(s, |l| l.evaluate(s)[0]);
    let h = held_out_cost(graph, &tested, &links, folds, &rho, &mut solve)?;
    let (held, dead) = (h.cost, h.dead_reckoning_cost);
    // A single loop has no others to be tested against: the safer estimate is kept.
    let trusted = folds >= 2 && held <= dead - t.min_gain;
    let why = match folds {
        1 => "one loop: no other to test it against".to_string(),
        _ => format!(
            "the {} loops, held out in {folds} folds, cost {held:.1} at the solves without them and \
             {dead:.1} at dead reckoning; trusted when at least {} lower",
            tested.len(),
            crate::dataset::limits::shown(t.min_gain)
        ),
    };
    let mut r = report(Some(held), Some(dead), Some(trusted), why);
    if !trusted {
        r.fell_back = t.falls_back();
        let then = match t.falls_back() {
            true => "the estimate written is the protocol's dead reckoning (trust.fallback)",
            false => "the estimate is kept (trust.fallback = false)",
        };
        warnings.push(format!(
            "trust: the loops do not confirm each other ({}), so the estimate may be worse than dead \
             reckoning; {then}",
            r.reason
        ));
        if t.falls_back() {
            fall_back(&mut solved, &tested, h, cfg)?;
        }
    }
    Ok((solved, r))
}

/// `solved` made dead reckoning: its poses, its marginals (when asked for) of the dead-reckoning
/// graph, and a weight of 0 on every tested loop, so that graph_edges.csv says they were set aside.
fn fall_back(solved: &mut Solve, tested: &[usize], h: HeldOut, cfg: &Config) -> Result<()> {
    if solved.marginals.is_some() {
        let backend = rfslam_graph::backends::by_name(&cfg.solver.backend)?;
        let m = optimizers::marginals(
            &h.dead_reckoning,
            &h.dead_reckoning_poses,
            backend.as_ref(),
            &solver_options(cfg),
        )?;
        solved.marginals = Some(m);
    }
    let summary = &mut solved.solution.summary;
    let mut weights = std::mem::take(&mut summary.edge_weights);
    weights.resize(solved.graph.edges().len(), 1.0);
    for &i in tested {
        weights[i] = 0.0;
    }
    summary.edge_weights = weights;
    summary.warnings.push(
        "trust: the positions written are dead reckoning; chi2 and cost above are of the solve not trusted"
            .into(),
    );
    solved.solution.poses = h.dead_reckoning_poses;
    Ok(())
}
