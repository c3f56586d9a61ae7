//! The C-SLAM-RF pipeline as a short sequence of named stages (`run`), each in the file named after it:
//! motion (`tracks`) -> fingerprints and model training (`radio`) -> [frame alignment | placement |
//! walk chains] (`joins`) -> loop detection and turning matching -> graph (`pose_graph`) -> optimisation
//! and walk refit (`solve`) -> [localisation of walks with no waypoint] (`unanchored`) -> evaluation.
//! `stages` is their table, `result` what they produce, grouped by stage.
pub mod diagnostics;
mod joins;
mod pose_graph;
pub mod progress;
pub mod protocol;
pub mod provenance;
mod radio;
mod result;
mod solve;
mod stages;
pub use result::{
    Counts, Estimate, Evaluation, Joins, Loops, Motion, PipelineResult, Radio, Setup, Solve,
};
pub use solve::{solver_options, Uncertainty};
pub use stages::StageTimes;
mod summary;
mod tracks;
mod unanchored;

use crate::config::{Config, StartProtocol};
use crate::dataset::{Dataset, UserLog};
use crate::error::Result;
use crate::stages::evaluate::{accuracy, Accuracy};
use crate::stages::frames::FrameAlignment;
use crate::stages::model::VarianceModel;
use crate::stages::motion::Track;
use rfslam_graph::variables::Pose2;
use stages::{Stages, Step};

/// What to run with.
#[derive(Clone, Debug, Default)]
pub struct PipelineOptions {
    pub config: Config,
    /// A model trained elsewhere (`--model`), used instead of training on this dataset.
    pub model: Option<VarianceModel>,
    /// How to show progress.
    pub progress: progress::Progress,
    /// An input's path and fingerprint (`provenance::input_fingerprint`), when the caller has hashed it
    /// already: a batch's resume check does, and hashing a large input again takes seconds. Used only
    /// for the dataset read from that path.
    pub input_fingerprint: Option<(std::path::PathBuf, String)>,
}

/// Runs the pipeline on a dataset.
pub fn run(ds: &Dataset, opts: &PipelineOptions) -> Result<PipelineResult> {
    let started_at = std::time::SystemTime::now();
    let setup = protocol::setup(&opts.config, ds)?;
    let cfg = &setup.config;
    let unknown = cfg.start.protocol == StartProtocol::Unknown;
    let mut s = Stages::start(&opts.progress);

    let mut walks = s.run(Step::Motion, |w| tracks::build(ds, cfg, w))?;
    let mut fps = s.run(Step::Fingerprints, |w| {
        radio::fingerprints(ds, &walks, cfg, w)
    });
    let model = s.run(Step::Training, |w| {
        radio::model(
            ds,
            &walks.tracks,
            fps.for_loops(),
            opts.model.as_ref(),
            cfg,
            w,
        )
    })?;
    let frames_on = joins::frames_apply(cfg, &mut s.warnings);
    let frames = s.run_if(frames_on, Step::Frames, |w| {
        joins::align_frames(ds, &mut walks, &fps, cfg, w)
    });
    let overlap = joins::overlap(ds, &walks, cfg);
    let placed = s.run_if(unknown, Step::Placement, |w| {
        joins::place_walks(ds, &mut walks, &mut fps, cfg, w)
    });
    let placed = placed.transpose()?;
    let (chain, free_links) = joins::chain_walks(ds, &walks, cfg, &mut s.warnings);
    let candidates = s.run(Step::LoopDetection, |_| {
        fps.candidates(&walks.tracks, &cfg.loops)
    });
    let loops = s.run(Step::TurningMatching, |w| {
        pose_graph::turning_loops(&candidates, &walks.tracks, &model, cfg, w)
    });
    let walk_joins = pose_graph::WalkJoins {
        loops: &loops.edges,
        placed_pairs: placed.as_ref().map_or(&[], |p| p.pairs.as_slice()),
        chain: &chain,
    };
    let built = s.run(Step::Graph, |w| {
        pose_graph::build(ds, &walks, &fps.raw, walk_joins, &model, cfg, w)
    })?;
    let solved = s.run(Step::Optimization, |w| solve::solve(built, cfg, w))?;
    s.iterations(&solved.solution.summary);
    let poses = solve::per_track(&walks.tracks, &solved);
    let refit = s.run_if(cfg.refit.is_enabled(), Step::Refit, |_| {
        solve::refit(&walks.tracks, &poses, &fps.raw, &chain, &solved, cfg)
    });
    let estimate = solve::estimate(&walks.tracks, &solved, poses, refit);
    let free = std::mem::take(&mut walks.free);
    let localized = s.run_if(!free.is_empty(), Step::Localization, |w| {
        unanchored::localize_walks(ds, &walks, &estimate, free, &free_links, cfg, w)
    });
    let evaluation = s.run(Step::Evaluation, |_| {
        evaluate(ds, &walks, &loops, &estimate, frames.as_ref(), overlap, cfg)
    });

    let (times, notes, warnings) = s.finish(&opts.config);
    let provenance = crate::pipeline::provenance::Provenance::of_run(
        &opts.config,
        cfg,
        &ds.source,
        opts.input_fingerprint
            .as_ref()
            .filter(|(path, _)| *path == ds.source)
            .map(|(_, f)| f.as_str()),
        started_at,
    )?;
    let mut result = PipelineResult {
        motion: walks.into(),
        radio: Radio {
            fingerprints: fps.raw,
            model,
        },
        joins: joins::result(frames, placed, chain),
        loops,
        solve: solved,
        estimate,
        localized: localized.unwrap_or_default(),
        evaluation,
        setup,
        counts: Counts::default(),
        times,
        notes,
        warnings,
        provenance,
    };
    result.counts = Counts::of(&result, ds.num_scans(), candidates.len());
    Ok(result)
}

/// The evaluation stage, when there is ground truth: accuracy after one rigid alignment of all walks
/// (except under anchored starts), how far apart each loop's ends are, how the walks overlap.
fn evaluate(
    ds: &Dataset,
    walks: &tracks::Walks,
    loops: &Loops,
    estimate: &Estimate,
    frames: Option<&FrameAlignment>,
    overlap: Option<crate::stages::evaluate::Overlap>,
    cfg: &Config,
) -> Evaluation {
    let logs = walks.logs(ds);
    let accuracy = accuracy_of(
        &walks.tracks,
        &estimate.poses,
        &logs,
        walks.measured.as_deref(),
        frames,
        cfg,
    );
    Evaluation {
        accuracy,
        loop_precision: crate::stages::evaluate::loops::loop_precision(
            &loops.edges,
            &walks.tracks,
            &logs,
        ),
        overlap,
    }
}

/// Accuracy against the ground truth: after one rigid alignment of all walks, except under anchored
/// starts. With snapped headings, the raw baseline with the compass as measured as well
/// (walks placed under unknown starts were moved, so there only the snapped one).
fn accuracy_of(
    tracks: &[Track],
    estimate: &[Vec<Pose2>],
    logs: &[&UserLog],
    measured: Option<&[Track]>,
    frames: Option<&FrameAlignment>,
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
