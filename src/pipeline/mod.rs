//! The C-SLAM-RF pipeline as a short sequence of named stages:
//! motion -> fingerprints -> model training -> loop detection -> turning matching -> graph -> solve ->
//! evaluation. `outputs` writes the results.
pub mod outputs;
pub(crate) mod progress;

use crate::chain::ChainLink;
use crate::config::{Config, MotionSource, StartProtocol, Unanchored};
use crate::dataset::{Dataset, UserLog};
use crate::error::{Error, Result};
use crate::evaluate::{accuracy, Accuracy};
use crate::fingerprint::Fingerprint;
use crate::graph::{EdgeKind, PoseGraph};
use crate::loops::{self, LoopEdge, LoopKind};
use crate::model::{training_samples, VarianceModel};
use crate::motion::{tango, BuildingAxes, Pdr, Track};
use crate::noise::Information;
use crate::optimizers::{
    self, ScaleOptions, ScaleReport, Solution, SolverOptions, VarianceOptions, VarianceReport,
};
use crate::placement::Placement;
use crate::robust::RobustPolicy;
use crate::turning::Turn;
use crate::variables::Pose2;
use progress::Stage;
use rayon::prelude::*;
use serde::Serialize;
use std::time::Instant;

/// Seconds per stage (the paper's "computational time" table has training, loop detection, turning
/// matching and optimisation).
#[derive(Clone, Debug, Default, Serialize)]
pub struct StageTimes {
    pub motion: f64,
    pub fingerprints: f64,
    pub training: f64,
    pub frames: f64,
    pub placement: f64,
    pub loop_detection: f64,
    pub turning_matching: f64,
    pub graph: f64,
    pub optimization: f64,
    pub refit: f64,
    /// Placing the walks with no waypoint on the anchored walks' map (`start.unanchored`).
    pub localization: f64,
    pub evaluation: f64,
    pub total: f64,
}

/// Counts for the report.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Counts {
    pub users: usize,
    pub nodes: usize,
    pub scans: usize,
    pub mean_aps_per_fingerprint: f64,
    pub loop_candidates: usize,
    pub fingerprint_loops: usize,
    pub turning_loops: usize,
    pub track_links: usize,
    /// Links between one phone's consecutive walks (`[chain]`).
    pub chain_links: usize,
    /// Walks with no waypoint placed on the anchored walks' map (not in the graph).
    pub localized_walks: usize,
    pub turns_detected: usize,
    pub training_pairs: usize,
}

/// Everything the pipeline produced.
pub struct PipelineResult {
    pub tracks: Vec<Track>,
    /// Index into the dataset's users of each track.
    pub user_of_track: Vec<usize>,
    pub fingerprints: Vec<Vec<Fingerprint>>,
    pub model: VarianceModel,
    pub turns: Vec<Vec<Turn>>,
    pub loops: Vec<LoopEdge>,
    /// Track links `(from track, to track, xy variance)` between first nodes: every track to track 0
    /// under the common start, placed walks to each other under unknown starts.
    pub links: Vec<(usize, usize, f64)>,
    /// Links from the end of one walk to the start of the same phone's next walk (`[chain]`).
    pub chain: Vec<ChainLink>,
    /// Under unknown starts, how the walks were placed (track indices of the dataset's usable users,
    /// before the unplaced ones were left out) and the names of those left unplaced.
    pub placement: Option<Placement>,
    pub unplaced: Vec<String>,
    /// Under unknown starts with ground truth: how the walks overlap (evaluation only), the bound on how
    /// many walks one frame can hold.
    pub overlap: Option<crate::evaluate::Overlap>,
    pub graph: PoseGraph,
    /// First vertex of each track (its nodes are consecutive vertices).
    pub first_vertex: Vec<usize>,
    pub solution: Solution,
    /// With `solver.estimate_variances`: the estimated variance factors (`graph` is then reweighted).
    pub variances: Option<VarianceReport>,
    /// With `motion.estimate_scale`: each track's odometry scale (`graph`'s odometry is then rescaled).
    pub scales: Option<ScaleReport>,
    /// With `refit.enabled`: how each walk was moved after the solve (`estimate` is then the moved one).
    pub refit: Option<crate::refit::RefitReport>,
    /// Anchored starts: the walks with no waypoint, placed on the anchored walks' map after the solve
    /// (`start.unanchored = "localize"`); not part of the graph, the estimate or the radio map.
    pub localized: Vec<crate::localize::LocalizedWalk>,
    /// With `frames.enabled` (common start): the yaw each track's frame was turned by.
    pub frames: Option<crate::frames::FrameAlignment>,
    /// With `motion.building_axes`: the walking directions the headings were snapped to.
    pub axes: Option<BuildingAxes>,
    /// The start protocol run with, and why when `start.protocol = "auto"` chose it.
    pub protocol: StartProtocol,
    pub protocol_reason: Option<&'static str>,
    /// Optimised node poses per track.
    pub estimate: Vec<Vec<Pose2>>,
    pub accuracy: Option<Accuracy>,
    pub counts: Counts,
    pub times: StageTimes,
    pub warnings: Vec<String>,
}

/// What to run with.
#[derive(Clone, Debug, Default)]
pub struct PipelineOptions {
    pub config: Config,
    /// A model trained elsewhere (`--model`), used instead of training on this dataset.
    pub model: Option<VarianceModel>,
    /// Show progress on a terminal.
    pub progress: bool,
}

/// The position a track's first node is anchored at: the first waypoint, carried to the node's time by
/// the track's own odometry (the walk between the two), so no other waypoint is used.
fn anchor(log: &UserLog, track: &Track) -> Option<[f64; 2]> {
    let g = log.ground_truth.first()?;
    let first = track.nodes.first()?;
    // Odometry at the waypoint's time; before or after the odometry's span, its first or last pose.
    let at = |t: f64| {
        crate::motion::interpolate_pose(&track.dense, t).or_else(|| {
            let (a, b) = (track.dense.first()?, track.dense.last()?);
            Some(if t < a.0 { a.1 } else { b.1 })
        })
    };
    let p = at(g.t).unwrap_or(first.pose);
    Some([g.x + first.pose.x - p.x, g.y + first.pose.y - p.y])
}

/// Whether a user's track comes from Tango-style poses (else from the step counter).
fn uses_tango(log: &UserLog, cfg: &Config) -> bool {
    match cfg.motion.source {
        MotionSource::Tango => true,
        MotionSource::Step => false,
        MotionSource::Auto => !log.odometry.is_empty(),
    }
}

/// The track of one user under `cfg` (motion source, step model, start protocol), its step-counter
/// headings snapped to `axes` when given.
pub fn user_track(log: &UserLog, cfg: &Config, axes: Option<&BuildingAxes>) -> Result<Track> {
    let m = &cfg.motion;
    let use_tango = uses_tango(log, cfg);
    let anchored = cfg.start.protocol == StartProtocol::Anchored;
    if anchored && log.ground_truth.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no ground-truth waypoint to anchor the track at",
            log.source.display()
        )));
    }
    let mut track = if use_tango {
        tango::track(log, &m.tango_noise)?
    } else {
        let pdr = Pdr {
            step_length: m.step_length,
            axes: axes.copied(),
            ..Default::default()
        };
        pdr.track(log, Pose2::IDENTITY, &m.pdr_noise)?
    };
    if anchored {
        // Move the whole track so its first node sits on the anchor (headings are kept: the compass's
        // for the step counter, the odometry's own for Tango-style tracks).
        if let (Some(first), Some(a)) = (track.nodes.first().copied(), anchor(log, &track)) {
            translate(&mut track, a[0] - first.pose.x, a[1] - first.pose.y);
        }
    }
    Ok(track)
}

fn translate(track: &mut Track, dx: f64, dy: f64) {
    for n in &mut track.nodes {
        n.pose = Pose2::new(n.pose.x + dx, n.pose.y + dy, n.pose.theta);
    }
    for d in &mut track.dense {
        d.1 = Pose2::new(d.1.x + dx, d.1.y + dy, d.1.theta);
    }
}

/// Runs the pipeline on a dataset.
pub fn run(ds: &Dataset, opts: &PipelineOptions) -> Result<PipelineResult> {
    opts.config.validate().map_err(Error::Options)?;
    let (protocol, protocol_reason) = opts.config.start.protocol.resolve(ds);
    let mut resolved = opts.config.clone();
    resolved.start.protocol = protocol;
    let cfg = &resolved;
    let start = Instant::now();
    let mut times = StageTimes::default();
    let mut warnings = Vec::new();

    // Motion: one track per user with scans and motion.
    let stage = Stage::start(opts.progress, "motion");
    let t = Instant::now();
    let built: Vec<Result<Track>> = ds
        .users
        .par_iter()
        .map(|u| user_track(u, cfg, None))
        .collect();
    let mut tracks = Vec::new();
    let mut user_of_track = Vec::new();
    // Anchored starts: walks with no waypoint wait for the anchored walks' map.
    let mut unanchored = Vec::new();
    for (k, r) in built.into_iter().enumerate() {
        let u = &ds.users[k];
        if cfg.start.protocol == StartProtocol::Anchored
            && cfg.start.unanchored == Unanchored::Localize
            && u.ground_truth.is_empty()
        {
            unanchored.push(k);
            continue;
        }
        match r {
            Ok(tr) if tr.nodes.len() >= 2 => {
                warnings.extend(tr.warnings.iter().cloned());
                tracks.push(tr);
                user_of_track.push(k);
            }
            Ok(_) => warnings.push(format!(
                "{}: fewer than two scans with motion: user left out",
                ds.users[k].name
            )),
            Err(e) => warnings.push(format!("{}: user left out: {e}", ds.users[k].name)),
        }
    }
    // Their tracks from the origin, for the chain and the localisation.
    let built: Vec<Result<Option<Track>>> = unanchored
        .par_iter()
        .map(|&u| crate::localize::walk_track(&ds.users[u], cfg))
        .collect();
    let mut free: Vec<(usize, Track)> = Vec::new();
    for (&u, r) in unanchored.iter().zip(built) {
        match r {
            Ok(Some(tr)) => free.push((u, tr)),
            Ok(None) => warnings.push(format!(
                "{}: fewer than two scans with motion: not localised",
                ds.users[u].name
            )),
            Err(e) => warnings.push(format!("{}: not localised: {e}", ds.users[u].name)),
        }
    }
    if tracks.is_empty() && unanchored.len() == ds.users.len() {
        return Err(Error::Invalid(format!(
            "{}: start.protocol = \"anchored\", but none of the {} walk(s) has a ground-truth waypoint to anchor it at (walks without one are localised on the anchored walks' map, so some must have one; start.protocol = \"unknown\" places walks from WiFi alone)",
            ds.source.display(),
            unanchored.len()
        )));
    }
    if tracks.is_empty() {
        // Why the users were left out is the error's substance: the first reason, and how many more.
        let why = match warnings.as_slice() {
            [] => String::new(),
            [only] => format!(" ({only})"),
            [first, rest @ ..] => format!(" ({first}; and {} more user(s) left out)", rest.len()),
        };
        return Err(Error::Invalid(format!(
            "{}: no user has both WiFi scans and motion{why}",
            ds.source.display()
        )));
    }
    // The floor's walking directions (beyond the paper): learned from the step-counter tracks, which are
    // then rebuilt with their headings snapped; the tracks as measured stay for the raw baseline.
    let mut axes = None;
    let mut measured = None;
    if cfg.motion.building_axes {
        let pdr_tracks = tracks
            .iter()
            .zip(&user_of_track)
            .filter(|(_, &u)| !uses_tango(&ds.users[u], cfg))
            .map(|(t, _)| t);
        let m = &cfg.motion;
        match BuildingAxes::learn_checked(pdr_tracks, m.axis_gate, m.axis_min_strength) {
            Ok(a) => {
                let rebuilt: Result<Vec<Track>> = user_of_track
                    .par_iter()
                    .map(|&u| user_track(&ds.users[u], cfg, Some(&a)))
                    .collect();
                measured = Some(std::mem::replace(&mut tracks, rebuilt?));
                axes = Some(a);
            }
            Err(why) => warnings.push(format!("motion.building_axes: {why}")),
        }
    }
    times.motion = t.elapsed().as_secs_f64();
    stage.finish();

    // Fingerprints at every node.
    let stage = Stage::start(opts.progress, "fingerprints");
    let t = Instant::now();
    let mut fingerprints: Vec<Vec<Fingerprint>> = tracks
        .iter()
        .zip(&user_of_track)
        .map(|(tr, &u)| {
            tr.nodes
                .iter()
                .map(|n| Fingerprint::from_scan(&ds.users[u].scans[n.scan], &cfg.fingerprint))
                .collect()
        })
        .collect();
    times.fingerprints = t.elapsed().as_secs_f64();
    stage.finish();
    if let Some(w) = thin_fingerprints(&fingerprints, cfg.fingerprint.rss_threshold) {
        warnings.push(w);
    }

    // The variance model.
    let stage = Stage::start(opts.progress, "model training");
    let t = Instant::now();
    let model = match &opts.model {
        Some(m) => m.clone(),
        None => VarianceModel::train(
            &training_samples(&tracks, &fingerprints, &cfg.model),
            &cfg.model,
        )?,
    };
    let thin: Vec<String> = model
        .bins
        .iter()
        .filter(|b| b.borrowed_from.is_some())
        .map(|b| format!("[{:.2}, {:.2})", b.lo, b.hi))
        .collect();
    if !thin.is_empty() {
        warnings.push(format!(
            "variance model: {} bin(s) with fewer than {} samples borrow a neighbour's variance: {}",
            thin.len(),
            model.min_bin_samples,
            thin.join(" ")
        ));
    }
    times.training = t.elapsed().as_secs_f64();
    stage.finish();

    // Common start (beyond the paper): turn each Tango-style track's frame into the others'.
    let frames = if !cfg.frames.enabled {
        None
    } else if cfg.start.protocol != StartProtocol::Common {
        warnings.push(format!(
            "frames.enabled applies under start.protocol = \"common\" only: ignored under {}",
            cfg.start.protocol.name()
        ));
        None
    } else {
        let stage = Stage::start(opts.progress, "frame alignment");
        let t = Instant::now();
        let movable: Vec<bool> = user_of_track
            .iter()
            .map(|&u| uses_tango(&ds.users[u], cfg))
            .collect();
        let (a, why) =
            crate::frames::turn_tracks(&mut tracks, &fingerprints, &movable, &cfg.frames);
        warnings.extend(why);
        times.frames = t.elapsed().as_secs_f64();
        stage.finish();
        Some(a)
    };

    // Unknown starts: place the walks from WiFi, leave out those that cannot be linked.
    let mut placement = None;
    let mut unplaced = Vec::new();
    let mut placed_pairs = Vec::new();
    let mut overlap = None;
    if cfg.start.protocol == StartProtocol::Unknown {
        // Evaluation only (ground truth), so outside the placement's time.
        let logs: Vec<&UserLog> = user_of_track.iter().map(|&u| &ds.users[u]).collect();
        overlap = crate::evaluate::overlap_groups(
            &tracks,
            &logs,
            cfg.placement.consensus_radius,
            cfg.placement.min_inliers,
        );
        let stage = Stage::start(opts.progress, "placement");
        let t = Instant::now();
        let p = crate::placement::place(&tracks, &fingerprints, &cfg.placement);
        let mut new_index = vec![None; tracks.len()];
        let (mut kept_tracks, mut kept_users, mut kept_fps) = (Vec::new(), Vec::new(), Vec::new());
        for (k, ((mut tr, u), f)) in tracks
            .into_iter()
            .zip(user_of_track)
            .zip(fingerprints)
            .enumerate()
        {
            match p.offsets[k] {
                Some(o) => {
                    translate(&mut tr, o[0], o[1]);
                    new_index[k] = Some(kept_tracks.len());
                    kept_tracks.push(tr);
                    kept_users.push(u);
                    kept_fps.push(f);
                }
                None => unplaced.push(tr.user.clone()),
            }
        }
        if kept_tracks.is_empty() {
            return Err(Error::Invalid(format!(
                "{}: no walk could be placed from WiFi (no two walks share enough similar fingerprints; see [placement] in rfslam config --print)",
                ds.source.display()
            )));
        }
        (tracks, user_of_track, fingerprints) = (kept_tracks, kept_users, kept_fps);
        placed_pairs = p
            .links
            .iter()
            .filter(|q| q.used)
            .filter_map(|q| Some((new_index[q.a]?, new_index[q.b]?)))
            .collect();
        if !unplaced.is_empty() {
            // A crowd can leave hundreds out: name a few, report.json lists them all.
            const SHOWN: usize = 10;
            let more = unplaced.len().saturating_sub(SHOWN);
            warnings.push(format!(
                "{} of {} walks could not be placed from WiFi and are left out: {}{}",
                unplaced.len(),
                p.offsets.len(),
                unplaced[..unplaced.len().min(SHOWN)].join(" "),
                if more > 0 {
                    format!(" and {more} more (all in report.json, \"unplaced\")")
                } else {
                    String::new()
                }
            ));
        }
        placement = Some(p);
        times.placement = t.elapsed().as_secs_f64();
        stage.finish();
    }

    // Walk chains (beyond the paper): one phone's walks recorded back to back. The walks to be localised
    // take part, so no link skips one; a link between an anchored walk and one of them holds the latter
    // in its localisation (`free_links`, indices past the graph's tracks), not in the graph.
    let mut free_links = Vec::new();
    let chain = if !cfg.chain.enabled {
        Vec::new()
    } else if cfg.start.protocol == StartProtocol::Anchored {
        let users: Vec<usize> = user_of_track
            .iter()
            .copied()
            .chain(free.iter().map(|(u, _)| *u))
            .collect();
        let devices: Vec<Option<&str>> = users
            .iter()
            .map(|&u| ds.users[u].device.as_deref())
            .collect();
        let all: Vec<&Track> = tracks.iter().chain(free.iter().map(|(_, t)| t)).collect();
        let (links, why) = crate::chain::chain_links(&all, &devices, &cfg.chain);
        warnings.extend(why);
        if links.is_empty() {
            warnings.push(format!(
                "chain.enabled: no two walks of one phone are within {} s of each other (walks need their phone: ILC headers or user.toml)",
                cfg.chain.max_gap
            ));
        }
        let n = tracks.len();
        let (graph_links, rest): (Vec<ChainLink>, Vec<ChainLink>) =
            links.into_iter().partition(|l| l.from < n && l.to < n);
        // Two walks both to be localised hold neither.
        free_links = rest
            .into_iter()
            .filter(|l| l.from < n || l.to < n)
            .collect();
        graph_links
    } else {
        warnings.push(format!(
            "chain.enabled applies under start.protocol = \"anchored\" only: ignored under {}",
            cfg.start.protocol.name()
        ));
        Vec::new()
    };

    // Loop candidates.
    let stage = Stage::start(opts.progress, "loop detection");
    let t = Instant::now();
    let candidates = loops::find_candidates(&tracks, &fingerprints, &cfg.loops);
    times.loop_detection = t.elapsed().as_secs_f64();
    stage.finish();

    // Turning matching.
    let stage = Stage::start(opts.progress, "turning matching");
    let t = Instant::now();
    let turns = loops::detect_turns(&tracks, &cfg.turning);
    let mut loop_edges = loops::classify(&candidates, &tracks, &turns, &model, &cfg.turning);
    if let Some(cap) = cfg.pair_cap() {
        loops::share_pair_information(&mut loop_edges, cap);
    }
    times.turning_matching = t.elapsed().as_secs_f64();
    stage.finish();
    if loop_edges.is_empty() {
        warnings.push(
            "no loop closure was found: the estimate is the odometry joined by the track links"
                .into(),
        );
    }

    // The pose graph.
    let t = Instant::now();
    let logs: Vec<&UserLog> = user_of_track.iter().map(|&u| &ds.users[u]).collect();
    let (graph, first_vertex, links, odometry_edges) = build_graph(
        &tracks,
        &logs,
        &fingerprints,
        Joins {
            loops: &loop_edges,
            placed_pairs: &placed_pairs,
            chain: &chain,
        },
        &model,
        cfg,
    )?;
    // Under anchored and unknown starts each walk's first node has a compass heading prior.
    if cfg.start.protocol == StartProtocol::Common {
        let weak = weakly_oriented_tracks(&tracks, &loop_edges, &links);
        let tango = user_of_track.iter().any(|&u| uses_tango(&ds.users[u], cfg));
        if !weak.is_empty() && tango && !cfg.frames.enabled {
            warnings.push(
                "if the users' odometry frames may face different ways (a VIO session starts in a yaw of its own), `[frames] enabled = true` turns them into one frame by WiFi before the loops are gated".into(),
            );
        }
        warnings.extend(weak);
    }
    times.graph = t.elapsed().as_secs_f64();

    // Solve.
    let stage = Stage::start(opts.progress, "optimization");
    let t = Instant::now();
    let backend = optimizers::backend_by_name(&cfg.solver.backend)?;
    let solver_options = SolverOptions {
        max_iterations: cfg.solver.max_iterations,
        threads: cfg.solver.threads,
        ordering: cfg.solver.ordering,
        robust: cfg
            .loop_loss()
            .map(RobustPolicy::on_loops)
            .unwrap_or_default(),
        ..Default::default()
    };
    // Odometry scales first (they change the odometry), then variance components on the rescaled graph.
    let (scaled, graph, scales) = if cfg.motion.estimate_scale {
        let sopts = ScaleOptions {
            sigma: cfg.motion.scale_sigma,
            // Anchors measure positions; otherwise the loops cannot tell all tracks' common scale.
            mean_fixed: cfg.start.protocol != StartProtocol::Anchored,
            ..Default::default()
        };
        let (solution, graph, report) = optimizers::solve_estimating_scales(
            &graph,
            &odometry_edges,
            backend.as_ref(),
            &solver_options,
            &sopts,
        )?;
        (Some(solution), graph, Some(report))
    } else {
        (None, graph, None)
    };
    let groups = cfg.variance_groups();
    let (solution, graph, variances) = if groups.is_empty() {
        let solution = match scaled {
            Some(s) => s,
            None => optimizers::solve(&graph, backend.as_ref(), &solver_options)?,
        };
        (solution, graph, None)
    } else {
        // The scale stage's last solve is the rescaled graph's solve from its poses: reused.
        let vopts = VarianceOptions {
            groups,
            ..Default::default()
        };
        let (solution, graph, report) = optimizers::solve_estimating_variances_from(
            &graph,
            scaled,
            backend.as_ref(),
            &solver_options,
            &vopts,
        )?;
        if !report.skipped_robust.is_empty() {
            let names: Vec<&str> = report
                .skipped_robust
                .iter()
                .map(|g| g.kind.name())
                .collect();
            warnings.push(format!(
                "solver.estimate_variances: {} keep their learned variances because they have a robust loss (set solver.loop_loss = {{loss = \"none\"}} to estimate them)",
                names.join(", ")
            ));
        }
        (solution, graph, Some(report))
    };
    warnings.extend(solution.summary.warnings.iter().cloned());
    times.optimization = t.elapsed().as_secs_f64();
    stage.finish();
    let estimate: Vec<Vec<Pose2>> = tracks
        .iter()
        .zip(&first_vertex)
        .map(|(tr, &v)| solution.poses[v..v + tr.nodes.len()].to_vec())
        .collect();

    // Walk refit (beyond the paper).
    let (estimate, refit) = if cfg.refit.enabled {
        let stage = Stage::start(opts.progress, "walk refit");
        let t = Instant::now();
        let ties = crate::chain::refit_ties(&tracks, &chain);
        let (moved, report) =
            crate::refit::refit(&tracks, &estimate, &fingerprints, &ties, &cfg.refit);
        times.refit = t.elapsed().as_secs_f64();
        stage.finish();
        (moved, Some(report))
    } else {
        (estimate, None)
    };

    // Walks with no waypoint (anchored starts): placed on the map of the anchored walks, each held by its
    // chain links to them at their solved ends.
    let mut localized = Vec::new();
    if !free.is_empty() {
        let stage = Stage::start(opts.progress, "localisation");
        let t = Instant::now();
        let scans = |t: usize| ds.users[user_of_track[t]].scans.as_slice();
        let map = crate::localize::RadioMap::of_walks(&tracks, &estimate, scans, cfg);
        let n = tracks.len();
        let ties_of = |k: usize, track: &Track| -> Vec<crate::localize::PlaceTie> {
            let me = n + k;
            let at = |t: usize, node: usize| [estimate[t][node].x, estimate[t][node].y];
            free_links
                .iter()
                .filter_map(|l| {
                    if l.to == me {
                        let last = tracks[l.from].nodes.len() - 1;
                        Some((0, at(l.from, last), l.sigma))
                    } else if l.from == me {
                        Some((track.nodes.len() - 1, at(l.to, 0), l.sigma))
                    } else {
                        None
                    }
                })
                .map(|(node, position, sigma)| crate::localize::PlaceTie {
                    node,
                    position,
                    sigma,
                })
                .collect()
        };
        let placed: Vec<Result<crate::localize::LocalizedWalk>> = free
            .into_par_iter()
            .enumerate()
            .map(|(k, (u, track))| {
                let ties = ties_of(k, &track);
                crate::localize::localize_track(u, &ds.users[u], track, &map, &ties, cfg).map_err(
                    |e| Error::Invalid(format!("{}: not localised: {e}", ds.users[u].name)),
                )
            })
            .collect();
        for p in placed {
            match p {
                Ok(w) => localized.push(w),
                Err(e) => warnings.push(e.to_string()),
            }
        }
        let unsure: Vec<&str> = localized
            .iter()
            .filter(|w| w.placed.fit.margin < crate::localize::UNSURE_MARGIN)
            .map(|w| w.track.user.as_str())
            .collect();
        if !unsure.is_empty() {
            warnings.push(format!(
                "{} of {} localised walks fit a place {} m or more away almost as well (margin under {}: report.json's fit_margin), so they may be placed in the wrong corridor: {}",
                unsure.len(),
                localized.len(),
                crate::localize::AMBIGUITY_DISTANCE,
                crate::localize::UNSURE_MARGIN,
                unsure.join(" ")
            ));
        }
        times.localization = t.elapsed().as_secs_f64();
        stage.finish();
    }

    // Evaluation against ground truth, when there is some.
    let t = Instant::now();
    let align = cfg.start.protocol != StartProtocol::Anchored;
    let mut accuracy = accuracy(&tracks, &estimate, &logs, align);
    // With snapped headings, the raw baseline with the compass as measured too (walks placed under
    // unknown starts were moved, so there only the snapped one).
    if let (Some(acc), Some(m)) = (accuracy.as_mut(), &measured) {
        if cfg.start.protocol != StartProtocol::Unknown {
            acc.odometry_measured_headings =
                crate::evaluate::accuracy(m, &estimate, &logs, align).map(|a| a.odometry);
        }
    }
    if let Some(acc) = accuracy.as_mut() {
        acc.odometry_frames_aligned = frames.as_ref().is_some_and(|f| f.aligned() > 0);
    }
    times.evaluation = t.elapsed().as_secs_f64();
    times.total = start.elapsed().as_secs_f64();

    let n_fp: usize = fingerprints.iter().map(|f| f.len()).sum();
    let counts = Counts {
        users: tracks.len(),
        nodes: n_fp,
        scans: ds.num_scans(),
        mean_aps_per_fingerprint: fingerprints
            .iter()
            .flatten()
            .map(|f| f.len())
            .sum::<usize>() as f64
            / n_fp.max(1) as f64,
        loop_candidates: candidates.len(),
        fingerprint_loops: loop_edges
            .iter()
            .filter(|e| e.kind == LoopKind::Fingerprint)
            .count(),
        turning_loops: loop_edges
            .iter()
            .filter(|e| e.kind == LoopKind::Turning)
            .count(),
        track_links: links.len(),
        chain_links: chain.len(),
        localized_walks: localized.len(),
        turns_detected: turns.iter().map(|t| t.len()).sum(),
        training_pairs: model.training_pairs,
    };
    Ok(PipelineResult {
        tracks,
        user_of_track,
        fingerprints,
        model,
        turns,
        loops: loop_edges,
        links,
        chain,
        placement,
        unplaced,
        overlap,
        graph,
        first_vertex,
        solution,
        variances,
        scales,
        refit,
        localized,
        frames,
        axes,
        protocol,
        protocol_reason,
        estimate,
        accuracy,
        counts,
        times,
        warnings,
    })
}

/// Below this many access points per fingerprint on average, similarities say little.
const MIN_MEAN_APS: f64 = 3.0;

/// A warning when the fingerprints hold too few access points above the threshold: the cosine of two
/// one-AP fingerprints is 1 wherever that AP is heard, so such loops join places far apart (measured: a
/// simulated building of 3 APs, 0.3 per fingerprint at -70 dBm, ends at 28 m against 15 m raw odometry).
fn thin_fingerprints(fingerprints: &[Vec<Fingerprint>], rss_threshold: f64) -> Option<String> {
    let all: Vec<&Fingerprint> = fingerprints.iter().flatten().collect();
    let mean = all.iter().map(|f| f.len()).sum::<usize>() as f64 / all.len().max(1) as f64;
    (mean < MIN_MEAN_APS).then(|| {
        let empty = all.iter().filter(|f| f.is_empty()).count();
        format!(
            "fingerprints hold {mean:.1} access points on average above theta_r = {rss_threshold} dBm \
             ({empty} of {} hold none): similarities of so few APs say little about place, so loops may \
             join distant places; a lower fingerprint.rss_threshold keeps more",
            all.len()
        )
    })
}

/// Above this standard deviation (rad, ~17 degrees) a track's heading relative to the others is called
/// unobserved.
const MAX_RELATIVE_HEADING_SIGMA: f64 = 0.3;

/// Tracks whose rotation relative to the other tracks the graph barely constrains, as warnings. Loops and
/// links fix positions only (their heading variance is the paper's 1000), so a track is turned against the
/// others only through the spread of its constraints to them: as a rigid body held at points `p_k` with
/// variances `v_k`, its rotation's information is `sum |p_k - p_mean|^2 / v_k` (weighted mean). When all of
/// them sit in one place, such as a common start and nothing else, the zero-transform loops there can
/// turn the whole track at no cost elsewhere.
fn weakly_oriented_tracks(
    tracks: &[Track],
    loops: &[LoopEdge],
    links: &[(usize, usize, f64)],
) -> Vec<String> {
    let mut held: Vec<Vec<([f64; 2], f64)>> = vec![Vec::new(); tracks.len()];
    let mut hold = |t: usize, node: usize, var: f64| {
        let p = tracks[t].nodes[node].pose;
        held[t].push(([p.x, p.y], var));
    };
    for l in loops.iter().filter(|l| l.a.track != l.b.track) {
        hold(l.a.track, l.a.node, l.xy_variance);
        hold(l.b.track, l.b.node, l.xy_variance);
    }
    for &(a, b, var) in links {
        hold(a, 0, var);
        hold(b, 0, var);
    }
    let mut out = Vec::new();
    for (t, pts) in held.iter().enumerate() {
        if pts.is_empty() {
            continue;
        }
        let w: f64 = pts.iter().map(|(_, v)| 1.0 / v).sum();
        let c = pts.iter().fold([0.0, 0.0], |c, (p, v)| {
            [c[0] + p[0] / (v * w), c[1] + p[1] / (v * w)]
        });
        let info: f64 = pts
            .iter()
            .map(|(p, v)| ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)) / v)
            .sum();
        // No spread at all gives an infinite deviation, shown as 180 degrees.
        let sigma = info.sqrt().recip();
        if sigma > MAX_RELATIVE_HEADING_SIGMA {
            let spread = pts
                .iter()
                .map(|(p, _)| (p[0] - c[0]).hypot(p[1] - c[1]))
                .fold(0.0, f64::max);
            out.push(format!(
                "{}: its heading relative to the other users is barely observed (+-{:.0} deg): its {} \
                 constraints to other users all lie within {spread:.1} m of one place, so the solve may \
                 turn the whole track; evaluate it with care or give it loops elsewhere",
                tracks[t].user,
                sigma.to_degrees().min(180.0),
                pts.len()
            ));
        }
    }
    out
}

/// Loop-edge information: the position variance given, the heading nearly unknown.
fn loop_information(xy_variance: f64, orientation_variance: f64) -> Result<Information> {
    Information::from_variances([xy_variance, xy_variance, orientation_variance])
        .map_err(|e| Error::Invalid(format!("loop edge variance {xy_variance} m^2: {e}")))
}

/// What joins the tracks besides their odometry: the loops, the placement's pairs of walks (unknown
/// starts) and the chain links (anchored starts).
struct Joins<'a> {
    loops: &'a [LoopEdge],
    placed_pairs: &'a [(usize, usize)],
    chain: &'a [ChainLink],
}

/// Vertices are the nodes, track after track; edges the odometry, the loops and the track links (the
/// first node of every track joined to the first node of track 0, the paper's common start; under
/// anchored starts the anchors and the chain links; under unknown ones the placement's links). Also
/// returns each track's first vertex, the links and each track's odometry edges (edge indices).
#[allow(clippy::type_complexity)]
fn build_graph(
    tracks: &[Track],
    logs: &[&UserLog],
    fingerprints: &[Vec<Fingerprint>],
    joins: Joins,
    model: &VarianceModel,
    cfg: &Config,
) -> Result<(
    PoseGraph,
    Vec<usize>,
    Vec<(usize, usize, f64)>,
    Vec<std::ops::Range<usize>>,
)> {
    let Joins {
        loops,
        placed_pairs,
        chain,
    } = joins;
    let mut g = PoseGraph::new();
    let mut first = Vec::with_capacity(tracks.len());
    for tr in tracks {
        first.push(g.vertices().len());
        for n in &tr.nodes {
            let id = g.vertices().len() as u64;
            g.add_vertex(id, n.pose)
                .map_err(|e| Error::Invalid(format!("{}: {e}", tr.user)))?;
        }
    }
    let vid = |track: usize, node: usize| (first[track] + node) as u64;
    let mut odometry = Vec::with_capacity(tracks.len());
    for (t, tr) in tracks.iter().enumerate() {
        let begin = g.edges().len();
        for e in &tr.edges {
            g.add_edge(
                Some(vid(t, e.from)),
                vid(t, e.from + 1),
                e.measurement,
                e.information,
                EdgeKind::Odometry,
            )
            .map_err(|err| Error::Invalid(format!("{}: {err}", tr.user)))?;
        }
        odometry.push(begin..g.edges().len());
    }
    let orient = cfg.loops.orientation_variance;
    for l in loops {
        let kind = match l.kind {
            LoopKind::Fingerprint => EdgeKind::FingerprintLoop,
            LoopKind::Turning => EdgeKind::TurningLoop,
        };
        g.add_edge(
            Some(vid(l.a.track, l.a.node)),
            vid(l.b.track, l.b.node),
            Pose2::IDENTITY,
            loop_information(l.xy_variance, orient)?,
            kind,
        )
        .map_err(|e| Error::Invalid(format!("loop edge: {e}")))?;
    }
    let mut links = Vec::new();
    if cfg.start.protocol == StartProtocol::Anchored {
        let s = &cfg.start;
        let info = Information::from_variances([
            s.anchor_xy_variance,
            s.anchor_xy_variance,
            s.anchor_heading_variance,
        ])
        .map_err(|e| Error::Invalid(format!("anchor prior: {e}")))?;
        // `user_track` moved each track onto its anchor: the prior holds its first node there.
        for (t, tr) in tracks.iter().enumerate() {
            if !logs[t].ground_truth.is_empty() {
                g.add_edge(None, vid(t, 0), tr.nodes[0].pose, info, EdgeKind::Prior)
                    .map_err(|e| Error::Invalid(format!("anchor prior: {e}")))?;
            }
        }
        // One walk's end at the next walk's start: a position, the heading free like a loop's.
        for c in chain {
            let last = tracks[c.from].nodes.len() - 1;
            g.add_edge(
                Some(vid(c.from, last)),
                vid(c.to, 0),
                Pose2::IDENTITY,
                loop_information(c.sigma * c.sigma, orient)?,
                EdgeKind::ChainLink,
            )
            .map_err(|e| Error::Invalid(format!("chain link: {e}")))?;
        }
    } else if cfg.start.protocol == StartProtocol::Unknown {
        // The compass on each walk's first node (its position left free: a 100 m deviation), and the
        // placement's pair offsets as edges between first nodes.
        let compass = Information::from_variances([1e4, 1e4, cfg.start.anchor_heading_variance])
            .map_err(|e| Error::Invalid(format!("compass prior: {e}")))?;
        for (t, tr) in tracks.iter().enumerate() {
            g.add_edge(None, vid(t, 0), tr.nodes[0].pose, compass, EdgeKind::Prior)
                .map_err(|e| Error::Invalid(format!("compass prior: {e}")))?;
        }
        let var = cfg.placement.link_xy_variance;
        for &(a, b) in placed_pairs {
            g.add_edge(
                Some(vid(a, 0)),
                vid(b, 0),
                tracks[a].nodes[0].pose.between(&tracks[b].nodes[0].pose),
                loop_information(var, orient)?,
                EdgeKind::TrackLink,
            )
            .map_err(|e| Error::Invalid(format!("placement link: {e}")))?;
            links.push((a, b, var));
        }
    } else if cfg.loops.link_tracks {
        for t in 1..tracks.len() {
            // The variance the model gives the two first fingerprints' similarity.
            let s = fingerprints[0][0].similarity(&fingerprints[t][0]);
            let var = model.variance(s);
            g.add_edge(
                Some(vid(0, 0)),
                vid(t, 0),
                Pose2::IDENTITY,
                loop_information(var, orient)?,
                EdgeKind::TrackLink,
            )
            .map_err(|e| Error::Invalid(format!("track link: {e}")))?;
            links.push((0, t, var));
        }
    }
    Ok((g, first, links, odometry))
}
