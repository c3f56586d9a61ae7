//! The floor plan stage (beyond the paper; `floor_plan.path`): each anchored walk of the solve matched
//! on the plan's walkable area (`crate::stages::floor_plan`), the matched positions added to the graph
//! as position priors (`floor_plan` group, heading free), and the graph solved again from the first
//! solve's poses (moved by the refit, when on), so the WiFi loops and the plan agree in one estimate.
use super::diagnostics::Diagnostics;
use super::motion::Walks;
use super::optimization::solver_options;
use super::result::Solve;
use crate::config::{Config, EdgeGroup, StartProtocol};
use crate::dataset::plan_areas::read_plan_areas;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::stages::floor_plan::distance::{linearise, WallPrior};
use crate::stages::floor_plan::{
    match_walk, share_inside, DistanceReport, FloorPlanReport, MatchOptions, Matched, WalkableArea,
};
use rfslam_graph::graph::EdgeKind;
use rfslam_graph::noise::Information;
use rfslam_graph::optimizers::{self, InitialGuess};
use rfslam_graph::variables::Pose2;
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The least share of the anchored starts a plan must hold in its walkable area to be used (on the
/// shared floors 97-100 % of all waypoints lie in it).
const MIN_STARTS_INSIDE: f64 = 0.5;

/// A plan read and rasterised.
pub(super) struct Plan {
    pub path: PathBuf,
    pub area: WalkableArea,
}

/// The plan `floor_plan.path` names ("auto": the dataset's own `geojson_map.json`), as its walkable
/// area.
pub(super) fn load(ds: &Dataset, cfg: &Config) -> Result<Option<Plan>> {
    let fp = &cfg.floor_plan;
    let Some(given) = fp.path.as_deref() else {
        return Ok(None);
    };
    let path = match given {
        "auto" => {
            let p = ds.source.join("geojson_map.json");
            if !p.is_file() {
                return Err(Error::Options(format!(
                    "floor_plan.path = \"auto\" takes an ILC floor's own plan, and {} has none",
                    p.display()
                )));
            }
            p
        }
        p => PathBuf::from(p),
    };
    let size = ds.floor_plan.as_ref().map(|p| (p.width, p.height));
    let areas = read_plan_areas(&path, size, &fp.walkable_rooms)?;
    let area = WalkableArea::new(&areas, fp.cell, fp.tolerance);
    if area.share_of_outline() <= 0.0 {
        return Err(Error::Invalid(format!(
            "{}: the floor plan leaves nothing walkable (its rooms cover the whole outline; mark open areas with \"walkable\": true or list them in floor_plan.walkable_rooms)",
            path.display()
        )));
    }
    Ok(Some(Plan { path, area }))
}

/// Where the second solve starts: the poses per track (moved by the refit, when on), and whether the
/// trust check fell back to dead reckoning.
pub(super) struct Start<'a> {
    pub poses: &'a [Vec<Pose2>],
    pub fell_back: bool,
}

/// Puts the plan in the graph (`floor_plan.method`: the matched positions as priors, the distance
/// residual, or both in turn) and solves again.
pub(super) fn apply(
    plan: &Plan,
    ds: &Dataset,
    walks: &Walks,
    mut solved: Solve,
    start: Start,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Result<(Solve, FloorPlanReport)> {
    let logs = walks.logs(ds);
    let anchored: Vec<bool> = logs.iter().map(|l| !l.ground_truth.is_empty()).collect();
    let truth = logs
        .iter()
        .flat_map(|l| l.ground_truth.iter().map(|g| [g.x, g.y]));
    let mut report = FloorPlanReport {
        path: plan.path.display().to_string(),
        walkable_share: plan.area.share_of_outline(),
        ground_truth_inside: share_inside(&plan.area, truth),
        ..Default::default()
    };
    if cfg.start.protocol != StartProtocol::Anchored {
        let why = "the plan is used only under anchored starts (a walk's start places it)";
        warnings.push(format!("floor_plan: {why}"));
        report.not_used = Some(why.into());
        return Ok((solved, report));
    }
    // The anchors are the walks' given starts: a plan that holds few of them is in another frame or
    // unit (a lon/lat outline read as the wrong floor, a plan in feet), and matching on it would pull
    // every walk off its start.
    let starts: Vec<[f64; 2]> = (logs.iter())
        .filter_map(|l| l.ground_truth.first().map(|g| [g.x, g.y]))
        .collect();
    let inside = starts.iter().filter(|&&p| plan.area.contains(p)).count();
    if (inside as f64) < MIN_STARTS_INSIDE * starts.len() as f64 {
        let why = format!(
            "only {inside} of the {} walks' anchored starts lie in its walkable area (at least {:.0} % \
             must): the plan and the walks are in different frames or units",
            starts.len(),
            100.0 * MIN_STARTS_INSIDE
        );
        warnings.push(format!(
            "floor_plan: {}: {why}; not used",
            plan.path.display()
        ));
        report.not_used = Some(why);
        return Ok((solved, report));
    }
    let graph = &mut solved.graph;
    // A fallen-back estimate is dead reckoning: its second solve keeps the loops out too.
    if start.fell_back {
        let held: Vec<_> = [EdgeGroup::FingerprintLoop, EdgeGroup::TurningLoop]
            .iter()
            .filter_map(|g| graph.group_id(g.name()))
            .collect();
        graph.retain_edges(|_, e| !held.contains(&e.group));
    }
    let mut poses: Vec<Pose2> = start.poses.iter().flatten().copied().collect();
    let mut sopts = solver_options(cfg);
    sopts.init = InitialGuess::Odometry;
    let solve = Resolve {
        backend: rfslam_graph::backends::by_name(&cfg.solver.backend)?,
        options: sopts,
    };
    let method = cfg.floor_plan.method;
    if method.matches() {
        let (s, p, r) = (&mut solved, &mut poses, &mut report);
        match_rounds(plan, walks, &anchored, s, p, cfg, &solve, r, warnings)?;
    }
    if method.distance() {
        let d = distance_rounds(plan, &mut solved, &mut poses, cfg, &solve, warnings)?;
        if d.rounds == 0 && !method.matches() {
            // Nothing outside: the estimate is still this stage's solve, from the refit's poses.
            solve.run(&mut solved, &mut poses, warnings)?;
        }
        report.distance = Some(d);
    }
    if solved.marginals.take().is_some() {
        warnings.push("floor_plan: the marginals were of the solve before the plan: none written");
    }
    Ok((solved, report))
}

/// The second solve's backend and options.
struct Resolve {
    backend: Box<dyn optimizers::Backend>,
    options: optimizers::SolverOptions,
}

impl Resolve {
    /// Solves `solved`'s graph from `poses`, and takes its poses.
    fn run(&self, solved: &mut Solve, poses: &mut Vec<Pose2>, w: &mut Diagnostics) -> Result<()> {
        solved.graph.set_poses(poses);
        solved.solution = optimizers::solve(&solved.graph, self.backend.as_ref(), &self.options)?;
        w.extend(solved.solution.summary.warnings.iter().cloned());
        poses.clone_from(&solved.solution.poses);
        Ok(())
    }
}

/// The map matching (`stages::floor_plan::map_match`): each anchored walk matched on the plan where
/// the last solve put it, its matched nodes as position priors, and solved again, `floor_plan.rounds`
/// times.
#[allow(clippy::too_many_arguments)]
fn match_rounds(
    plan: &Plan,
    walks: &Walks,
    anchored: &[bool],
    solved: &mut Solve,
    poses: &mut Vec<Pose2>,
    cfg: &Config,
    solve: &Resolve,
    report: &mut FloorPlanReport,
    warnings: &mut Diagnostics,
) -> Result<()> {
    let fp = &cfg.floor_plan;
    let opts = MatchOptions {
        particles: fp.particles,
        scale_sigma: fp.scale_sigma,
        heading_sigma: fp.heading_sigma,
        step_sigma: fp.step_sigma,
        start_sigma: fp.start_sigma,
        seed: fp.seed,
    };
    let invalid = |e: &dyn std::fmt::Display| Error::Invalid(format!("floor plan prior: {e}"));
    let info = Information::from_variances([fp.prior_sigma.powi(2), fp.prior_sigma.powi(2), 1e6])
        .map_err(|e| invalid(&e))?;
    let group = (solved.graph)
        .add_group("floor_plan", EdgeKind::Prior)
        .map_err(|e| invalid(&e))?;
    for round in 0..fp.rounds {
        // Each round matches the last solve's walks and replaces the priors before it.
        let graph = &mut solved.graph;
        graph.retain_edges(|_, e| e.group != group);
        let mut matched = Vec::new();
        for (t, tr) in walks.tracks.iter().enumerate() {
            if !anchored[t] {
                continue;
            }
            let first = solved.first_vertex[t];
            let world = &poses[first..first + tr.nodes.len()];
            let (m, at_node, from_dr) = match_one(plan, tr, world, &opts, t, fp.dead_reckoning);
            if round == 0 {
                report.walks_matched += 1;
                report.lost_steps += m.lost_steps;
                report.walks_from_dead_reckoning += usize::from(from_dr);
            }
            for (k, &i) in at_node.iter().enumerate().skip(1) {
                let v = &graph.vertices()[first + k];
                let (id, theta) = (v.id, world[k].theta);
                let p = m.positions[i];
                let [x, y] = plan.area.snap(p, fp.snap).unwrap_or(p);
                matched.push([x, y]);
                graph
                    .add_edge_in(group, None, id, Pose2::new(x, y, theta), info)
                    .map_err(|e| invalid(&e))?;
            }
        }
        report.matched_inside = share_inside(&plan.area, matched);
        solve.run(solved, poses, warnings)?;
    }
    Ok(())
}

/// One walk matched where the last solve put it; with `dead_reckoning`, its own dead reckoning from
/// the solved start is matched too and taken when it loses fewer steps (the loops moved the walk
/// through walls). With the index of each node in the matched path, and whether it was the dead
/// reckoning.
fn match_one(
    plan: &Plan,
    tr: &crate::stages::motion::Track,
    world: &[Pose2],
    opts: &MatchOptions,
    t: usize,
    dead_reckoning: bool,
) -> (Matched, Vec<usize>, bool) {
    let (path, at_node) = dense_path(tr, world);
    let m = match_walk(&plan.area, &path, opts, t as u64);
    if !dead_reckoning || m.lost_steps == 0 {
        return (m, at_node, false);
    }
    let first = tr.nodes[0].pose;
    let dr: Vec<Pose2> = (tr.nodes.iter())
        .map(|n| world[0].compose(&first.between(&n.pose)))
        .collect();
    let (dr_path, dr_at_node) = dense_path(tr, &dr);
    let d = match_walk(&plan.area, &dr_path, opts, t as u64);
    if d.lost_steps < m.lost_steps {
        (d, dr_at_node, true)
    } else {
        (m, at_node, false)
    }
}

/// The distance residual (`stages::floor_plan::distance`) on every node: linearised at the last
/// solve's poses and solved again, until no node has a term, the terms are the last solve's, or
/// `floor_plan.distance_rounds` solves are done.
fn distance_rounds(
    plan: &Plan,
    solved: &mut Solve,
    poses: &mut Vec<Pose2>,
    cfg: &Config,
    solve: &Resolve,
    warnings: &mut Diagnostics,
) -> Result<DistanceReport> {
    let fp = &cfg.floor_plan;
    let invalid = |e: &dyn std::fmt::Display| Error::Invalid(format!("floor plan distance: {e}"));
    let group = (solved.graph)
        .add_group("floor_plan_distance", EdgeKind::Prior)
        .map_err(|e| invalid(&e))?;
    let mut report = DistanceReport::default();
    let mut held: BTreeMap<usize, WallPrior> = BTreeMap::new();
    loop {
        let outside = (poses.iter())
            .filter(|p| !plan.area.contains([p.x, p.y]))
            .count();
        report.outside.push(outside);
        if report.rounds == fp.distance_rounds {
            break;
        }
        // A node outside gets a fresh term; one a solve put at its wall line keeps its term until a
        // solve moves it further in (the active set).
        let mut next = BTreeMap::new();
        for (k, p) in poses.iter().enumerate() {
            if let Some(lin) = linearise(&plan.area, [p.x, p.y], p.theta, fp.distance_sigma) {
                next.insert(k, lin.map_err(|e| invalid(&e))?);
            } else if let Some(w) = held.get(&k).filter(|w| w.holds([p.x, p.y])) {
                next.insert(k, *w);
            }
        }
        let same = next.len() == held.len()
            && (next.iter().zip(&held))
                .all(|((a, x), (b, y))| a == b && x.target == y.target && x.normal == y.normal);
        if next.is_empty() || same {
            break;
        }
        held = next;
        let graph = &mut solved.graph;
        graph.retain_edges(|_, e| e.group != group);
        for (&k, w) in &held {
            let id = graph.vertices()[k].id;
            let z = Pose2::new(w.target[0], w.target[1], w.heading);
            graph
                .add_edge_in(group, None, id, z, w.information)
                .map_err(|e| invalid(&e))?;
        }
        solve.run(solved, poses, warnings)?;
        report.rounds += 1;
    }
    Ok(report)
}

/// A walk's estimated path: its nodes' solved positions, and between two nodes the dense odometry
/// carried by the earlier node's solved pose (points closer than 0.5 m dropped); with the index of
/// each node in it.
fn dense_path(tr: &crate::stages::motion::Track, world: &[Pose2]) -> (Vec<[f64; 2]>, Vec<usize>) {
    let mut path: Vec<[f64; 2]> = Vec::new();
    let mut at_node = Vec::with_capacity(tr.nodes.len());
    let mut d = 0;
    for (k, node) in tr.nodes.iter().enumerate() {
        at_node.push(path.len());
        path.push([world[k].x, world[k].y]);
        let Some(next) = tr.nodes.get(k + 1) else {
            break;
        };
        while d < tr.dense.len() && tr.dense[d].0 <= node.t {
            d += 1;
        }
        let to_world = |p: &Pose2| world[k].compose(&node.pose.between(p));
        while d < tr.dense.len() && tr.dense[d].0 < next.t {
            let w = to_world(&tr.dense[d].1);
            let last = path[path.len() - 1];
            if (w.x - last[0]).hypot(w.y - last[1]) >= 0.5 {
                path.push([w.x, w.y]);
            }
            d += 1;
        }
    }
    (path, at_node)
}

/// The share of the estimate's nodes in the walkable area.
pub(super) fn estimate_inside(plan: &Plan, poses: &[Vec<Pose2>]) -> Option<f64> {
    share_inside(&plan.area, poses.iter().flatten().map(|p| [p.x, p.y]))
}
