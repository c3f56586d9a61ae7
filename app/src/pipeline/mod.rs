//! The C-SLAM-RF pipeline as a short sequence of named stages (`run`): motion -> fingerprints -> model
//! training -> [frame alignment | placement | walk chains] -> loop detection -> turning matching -> graph
//! -> optimisation -> [walk refit] -> [localisation of walks with no waypoint] -> evaluation. Each stage's
//! glue is in the file named after it; `outputs` writes the results.
mod joins;
mod pose_graph;
pub mod progress;
pub mod protocol;
mod radio;
mod solve;
pub use solve::{solver_options, Uncertainty};
mod summary;
mod tracks;
mod unanchored;

use crate::chain::ChainLink;
use crate::config::{Config, StartProtocol};
use crate::dataset::{Dataset, UserLog};
use crate::diagnostics::Diagnostics;
use crate::error::{Error, Result};
use crate::evaluate::{accuracy, Accuracy};
use crate::fingerprint::Fingerprint;
use crate::loops::{self, LoopEdge, LoopKind};
use crate::model::VarianceModel;
use crate::motion::{BuildingAxes, Track};
use crate::placement::Placement;
use crate::turning::Turn;
use progress::Stage;
use rfslam_graph::graph::PoseGraph;
use rfslam_graph::optimizers::{ScaleReport, Solution, VarianceReport};
use rfslam_graph::variables::Pose2;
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

impl Counts {
    /// The counts of a run of `scans` scans that found `loop_candidates` candidates.
    fn of(r: &PipelineResult, scans: usize, loop_candidates: usize) -> Counts {
        let nodes: usize = r.fingerprints.iter().map(|f| f.len()).sum();
        let readings: usize = r.fingerprints.iter().flatten().map(|f| f.len()).sum();
        let of_kind = |k: LoopKind| r.loops.iter().filter(|e| e.kind == k).count();
        Counts {
            users: r.tracks.len(),
            nodes,
            scans,
            mean_aps_per_fingerprint: readings as f64 / nodes.max(1) as f64,
            loop_candidates,
            fingerprint_loops: of_kind(LoopKind::Fingerprint),
            turning_loops: of_kind(LoopKind::Turning),
            track_links: r.links.len(),
            chain_links: r.chain.len(),
            localized_walks: r.localized.len(),
            turns_detected: r.turns.iter().map(|t| t.len()).sum(),
            training_pairs: r.model.training_pairs,
        }
    }
}

/// Everything the pipeline produced.
pub struct PipelineResult {
    /// The configuration as run: the options' config with every key the start protocol decides filled
    /// in (`Config::for_protocol`).
    pub config: Config,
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
    /// With `solver.marginals`: the poses' covariances at the solution, and per track each node's
    /// position covariance `[xx, xy, yy]` at the estimate (turned and stretched with its walk's refit).
    pub marginals: Option<rfslam_graph::optimizers::Marginals>,
    pub covariances: Option<Vec<Vec<[f64; 3]>>>,
    /// Their summary.
    pub uncertainty: Option<solve::Uncertainty>,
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
    /// The keys the config left unset that the protocol set otherwise than the paper
    /// (`Config::protocol_choices`), as `key = value`.
    pub protocol_choices: Vec<String>,
    /// What an optional stage the protocol turned on (not the config) found it could not do: said,
    /// not warned about.
    pub notes: Vec<String>,
    /// Optimised node poses per track.
    pub estimate: Vec<Vec<Pose2>>,
    pub accuracy: Option<Accuracy>,
    /// With ground truth: how far apart, in truth, the two ends of each kept loop are.
    pub loop_precision: Option<Vec<crate::evaluate::loops::LoopPrecision>>,
    pub counts: Counts,
    pub times: StageTimes,
    pub warnings: Vec<String>,
    /// Where the results come from: version, configuration and input hashes, host, times.
    pub provenance: crate::provenance::Provenance,
}

/// What to run with.
#[derive(Clone, Debug, Default)]
pub struct PipelineOptions {
    pub config: Config,
    /// A model trained elsewhere (`--model`), used instead of training on this dataset.
    pub model: Option<VarianceModel>,
    /// How to show progress.
    pub progress: progress::Progress,
}

/// The timed stages, each with its slot in `StageTimes`.
#[derive(Clone, Copy)]
enum Step {
    Motion,
    Fingerprints,
    Training,
    Frames,
    Placement,
    LoopDetection,
    TurningMatching,
    Graph,
    Optimization,
    Refit,
    Localization,
    Evaluation,
}

impl Step {
    /// The name shown on a terminal; none for the stages too quick to show.
    fn label(self) -> Option<&'static str> {
        Some(match self {
            Step::Motion => "motion",
            Step::Fingerprints => "fingerprints",
            Step::Training => "model training",
            Step::Frames => "frame alignment",
            Step::Placement => "placement",
            Step::LoopDetection => "loop detection",
            Step::TurningMatching => "turning matching",
            Step::Optimization => "optimization",
            Step::Refit => "walk refit",
            Step::Localization => "localisation",
            Step::Graph | Step::Evaluation => return None,
        })
    }

    fn slot(self, times: &mut StageTimes) -> &mut f64 {
        match self {
            Step::Motion => &mut times.motion,
            Step::Fingerprints => &mut times.fingerprints,
            Step::Training => &mut times.training,
            Step::Frames => &mut times.frames,
            Step::Placement => &mut times.placement,
            Step::LoopDetection => &mut times.loop_detection,
            Step::TurningMatching => &mut times.turning_matching,
            Step::Graph => &mut times.graph,
            Step::Optimization => &mut times.optimization,
            Step::Refit => &mut times.refit,
            Step::Localization => &mut times.localization,
            Step::Evaluation => &mut times.evaluation,
        }
    }
}

/// Times the stages, shows each one's progress and collects the warnings, in the order they arise.
struct Stages {
    progress: progress::Progress,
    times: StageTimes,
    warnings: Diagnostics,
}

impl Stages {
    /// Runs `f` as `step`: shown on a terminal, timed, given the warnings to add to.
    fn run<T>(&mut self, step: Step, f: impl FnOnce(&mut Diagnostics) -> T) -> T {
        let terminal = self.progress == progress::Progress::Terminal;
        let stage = step.label().map(|n| Stage::start(terminal, n));
        let t = Instant::now();
        let out = f(&mut self.warnings);
        let seconds = t.elapsed().as_secs_f64();
        *step.slot(&mut self.times) = seconds;
        if let Some(stage) = stage {
            stage.finish();
        }
        if let Some(name) = step.label() {
            self.progress.line(&format!("{name} {seconds:.3} s"));
        }
        out
    }
}

/// Runs the pipeline on a dataset.
pub fn run(ds: &Dataset, opts: &PipelineOptions) -> Result<PipelineResult> {
    opts.config.validate()?;
    let (protocol, protocol_reason) = protocol::resolve(opts.config.start.protocol, ds);
    let resolved = opts.config.for_protocol(protocol);
    resolved.validate().map_err(|e| match e {
        Error::Options(m) => Error::Options(format!(
            "{m} (with the keys left unset as start.protocol = \"{0}\" sets them: rfslam config --protocol {0})",
            protocol.name()
        )),
        other => other,
    })?;
    let cfg = &resolved;
    let start = Instant::now();
    let started_at = std::time::SystemTime::now();
    let mut s = Stages {
        progress: opts.progress.clone(),
        times: StageTimes::default(),
        warnings: Diagnostics::default(),
    };

    let walks = s.run(Step::Motion, |w| tracks::build(ds, cfg, w))?;
    let tracks::Walks {
        mut tracks,
        mut user_of_track,
        free,
        measured,
        axes,
    } = walks;
    let mut fingerprints = s.run(Step::Fingerprints, |w| {
        radio::fingerprints(ds, &tracks, &user_of_track, cfg, w)
    });
    // The fingerprints loops are found with (and var(d|s) is learned on).
    let mut loop_fps = radio::loop_fingerprints(&fingerprints, cfg);
    let model = s.run(Step::Training, |w| {
        let fps = loop_fps.as_ref().unwrap_or(&fingerprints);
        radio::model(ds, &tracks, fps, opts.model.as_ref(), cfg, w)
    })?;

    // What joins the walks besides the loops, by start protocol.
    let frames = joins::frames_apply(cfg, &mut s.warnings).then(|| {
        s.run(Step::Frames, |w| {
            joins::align_frames(ds, &mut tracks, &user_of_track, &fingerprints, cfg, w)
        })
    });
    let (mut placement, mut unplaced, mut placed_pairs, mut overlap) =
        (None, Vec::new(), Vec::new(), None);
    if cfg.start.protocol == StartProtocol::Unknown {
        // Evaluation only (ground truth), so outside the placement's time.
        let logs: Vec<&UserLog> = user_of_track.iter().map(|&u| &ds.users[u]).collect();
        overlap = crate::evaluate::overlap_groups(
            &tracks,
            &logs,
            cfg.placement.consensus_radius,
            cfg.placement.min_inliers,
        );
        let p = s.run(Step::Placement, |w| {
            joins::place_walks(
                ds,
                &mut tracks,
                &mut user_of_track,
                &mut fingerprints,
                cfg,
                w,
            )
        })?;
        (placement, unplaced, placed_pairs) = (Some(p.placement), p.unplaced, p.pairs);
        loop_fps = radio::loop_fingerprints(&fingerprints, cfg);
    }
    let (chain, free_links) =
        joins::chain_walks(ds, &tracks, &user_of_track, &free, cfg, &mut s.warnings);

    let candidates = s.run(Step::LoopDetection, |_| match &loop_fps {
        Some(fps) => loops::consensus_candidates(&tracks, fps, &cfg.loops),
        None => loops::find_candidates(&tracks, &fingerprints, &cfg.loops),
    });
    let (turns, loop_edges) = s.run(Step::TurningMatching, |w| {
        pose_graph::turning_loops(&candidates, &tracks, &model, cfg, w)
    });
    let joins = pose_graph::Joins {
        loops: &loop_edges,
        placed_pairs: &placed_pairs,
        chain: &chain,
    };
    let built = s.run(Step::Graph, |w| {
        pose_graph::build(
            ds,
            &tracks,
            &user_of_track,
            &fingerprints,
            joins,
            &model,
            cfg,
            w,
        )
    })?;
    let solved = s.run(Step::Optimization, |w| {
        solve::solve(built.graph, &built.odometry_edges, cfg, w)
    })?;
    let estimate = solve::per_track(&tracks, &built.first_vertex, &solved.solution);
    if s.progress.verbose() {
        for line in solved.solution.summary.iteration_table().lines() {
            s.progress.line(&format!("solver {line}"));
        }
    }

    // Beyond the paper: each walk moved as a whole to where its fingerprints agree best.
    let (estimate, refit) = if cfg.refit.is_enabled() {
        let (moved, report) = s.run(Step::Refit, |_| {
            solve::refit(
                &tracks,
                estimate,
                &fingerprints,
                &chain,
                &solved,
                &built.first_vertex,
                cfg,
            )
        });
        (moved, Some(report))
    } else {
        (estimate, None)
    };
    let covariances = solved.marginals.as_ref().map(|m| {
        let moves = refit.as_ref().map(|r| r.moves.as_slice());
        solve::per_track_covariances(&tracks, &built.first_vertex, m, moves)
    });
    let localized = if free.is_empty() {
        Vec::new()
    } else {
        s.run(Step::Localization, |w| {
            let anchored = unanchored::Anchored {
                tracks: &tracks,
                user_of_track: &user_of_track,
                estimate: &estimate,
                covariances: covariances.as_deref(),
            };
            unanchored::localize_walks(ds, anchored, free, &free_links, cfg, w)
        })
    };

    let logs: Vec<&UserLog> = user_of_track.iter().map(|&u| &ds.users[u]).collect();
    let (accuracy, loop_precision) = s.run(Step::Evaluation, |_| {
        (
            evaluate(
                &tracks,
                &estimate,
                &logs,
                measured.as_deref(),
                frames.as_ref(),
                cfg,
            ),
            crate::evaluate::loops::loop_precision(&loop_edges, &tracks, &logs),
        )
    });
    let mut times = s.times;
    times.total = start.elapsed().as_secs_f64();

    let (notes, warnings) = std::mem::take(&mut s.warnings).split(&opts.config);
    let mut result = PipelineResult {
        config: resolved.clone(),
        protocol_choices: opts.config.protocol_choices(protocol),
        notes,
        tracks,
        user_of_track,
        fingerprints,
        model,
        turns,
        loops: loop_edges,
        links: built.links,
        chain,
        placement,
        unplaced,
        overlap,
        graph: solved.graph,
        first_vertex: built.first_vertex,
        solution: solved.solution,
        variances: solved.variances,
        scales: solved.scales,
        refit,
        uncertainty: covariances
            .as_deref()
            .and_then(|c| Uncertainty::of(c, solved.marginals.as_ref().map_or(0.0, |m| m.seconds))),
        marginals: solved.marginals,
        covariances,
        localized,
        frames,
        axes,
        protocol,
        protocol_reason,
        estimate,
        accuracy,
        loop_precision,
        counts: Counts::default(),
        times,
        warnings,
        provenance: crate::provenance::Provenance::of_run(
            &opts.config,
            &resolved,
            &ds.source,
            started_at,
        )?,
    };
    result.counts = Counts::of(&result, ds.num_scans(), candidates.len());
    Ok(result)
}

/// Accuracy against the ground truth, when there is some: after one rigid alignment of all walks, except
/// under anchored starts. With snapped headings, the raw baseline with the compass as measured as well
/// (walks placed under unknown starts were moved, so there only the snapped one).
fn evaluate(
    tracks: &[Track],
    estimate: &[Vec<Pose2>],
    logs: &[&UserLog],
    measured: Option<&[Track]>,
    frames: Option<&crate::frames::FrameAlignment>,
    cfg: &Config,
) -> Option<Accuracy> {
    let align = cfg.start.protocol != StartProtocol::Anchored;
    let mut acc = accuracy(tracks, estimate, logs, align)?;
    if let Some(m) = measured {
        if cfg.start.protocol != StartProtocol::Unknown {
            acc.odometry_measured_headings = accuracy(m, estimate, logs, align).map(|a| a.odometry);
        }
    }
    acc.odometry_frames_aligned = frames.is_some_and(|f| f.aligned() > 0);
    Some(acc)
}
