//! `report.json`: the dataset, the parameters as run, counts, times, the solver summary, accuracy and
//! what each optional stage did.
use super::write;
use crate::config::{Config, StartProtocol};
use crate::dataset::Dataset;
use crate::error::Result;
use crate::pipeline::PipelineResult;
use rfslam_graph::optimizers::SolveSummary;
use serde::Serialize;
use std::path::Path;

/// The estimated odometry scales, named by user.
#[derive(Serialize)]
struct OdometryScales<'a> {
    rounds: usize,
    converged: bool,
    last_change: f64,
    per_track: Vec<TrackScale<'a>>,
}

#[derive(Serialize)]
struct TrackScale<'a> {
    user: &'a str,
    scale: f64,
}

#[derive(Serialize)]
struct WalkRefit<'a> {
    user: &'a str,
    #[serde(flatten)]
    moved: crate::stages::walkfit::WalkMove,
}

#[derive(Serialize)]
struct Refit<'a> {
    mean_shift: f64,
    /// The median fitted scale, and whether it was divided out (`refit.keep_common_scale`).
    common_scale: f64,
    common_scale_divided: bool,
    per_track: Vec<WalkRefit<'a>>,
}

#[derive(Serialize)]
struct TrackYaw<'a> {
    user: &'a str,
    /// The yaw the track's frame was turned by about its first node, rad; null: kept as it was.
    yaw: Option<f64>,
}

#[derive(Serialize)]
struct Frames<'a> {
    /// The user whose frame the others were turned into; null when step-counter tracks hold north.
    reference: Option<&'a str>,
    votes: usize,
    per_track: Vec<TrackYaw<'a>>,
    /// The supported pairs (track indices in `per_track`'s order).
    pairs: &'a [crate::stages::frames::PairYaw],
}

/// A walk localised on the map: how many of its nodes had a match near the fitted place, the rigid fit
/// that placed its PDR (rotation about its centroid, translation), its log-likelihood and its margin.
#[derive(Serialize)]
struct LocalizedReport<'a> {
    user: &'a str,
    nodes: usize,
    matched: usize,
    fit_rotation: f64,
    fit_translation: [f64; 2],
    fit_score: f64,
    /// Over the best fit placing the walk 6 m or more away (null: no match suggests another place).
    fit_margin: f64,
    /// Its nodes held by chain links to anchored walks.
    chain_ties: usize,
}

/// `report.json`.
#[derive(Serialize)]
struct Report<'a> {
    dataset: String,
    /// rfslam's version and commit, the configuration's and the input's hashes, host and times.
    provenance: &'a crate::pipeline::provenance::Provenance,
    /// `Dataset::truth_fingerprint`: `rfslam eval` refuses a dataset whose ground truth differs.
    truth_fingerprint: String,
    parameters: &'a Config,
    counts: &'a crate::pipeline::Counts,
    /// Seconds per stage.
    times: &'a crate::pipeline::StageTimes,
    solver: &'a SolveSummary,
    /// With `solver.estimate_variances`: each round's variance components and the total factors.
    variances: Option<&'a rfslam_graph::optimizers::VarianceReport>,
    /// With `motion.estimate_scale`: each track's odometry scale.
    odometry_scales: Option<OdometryScales<'a>>,
    /// With `refit.enabled`: how each walk was moved after the solve (rotation and scale about its first
    /// node, then a translation; the positions written are the moved ones).
    refit: Option<Refit<'a>>,
    /// With `solver.marginals`: the spread of the nodes' position uncertainty (each node's covariance is
    /// in its trajectory and radio-map rows).
    marginals: Option<&'a crate::pipeline::Uncertainty>,
    /// With `frames.enabled` (common start): the yaw each Tango-style track's frame was turned by.
    frames: Option<Frames<'a>>,
    /// With `motion.building_axes`: the walking directions the step headings were snapped to.
    building_axes: Option<&'a crate::stages::motion::BuildingAxes>,
    accuracy: Option<&'a crate::stages::evaluate::Accuracy>,
    /// With ground truth: how far apart, in truth, each kept loop's two ends are, per loop kind.
    loop_precision: Option<&'a [crate::stages::evaluate::loops::LoopPrecision]>,
    /// The keys the config left unset that the start protocol set otherwise than the paper.
    protocol_choices: &'a [String],
    warnings: &'a [String],
    /// What optional stages the protocol turned on could not do.
    notes: &'a [String],
    /// Unknown starts: the pair offsets and walk translations found from WiFi (track indices count the
    /// usable users in dataset order), and the walks left unplaced.
    placement: Option<&'a crate::stages::placement::Placement>,
    unplaced: &'a [String],
    /// Anchored starts: the walks with no waypoint, localised on the anchored walks' map after the solve
    /// (their trajectories are written beside the others'; they are not in the graph or the radio map).
    localized: Vec<LocalizedReport<'a>>,
    /// Unknown starts with ground truth: the walks' overlap groups (evaluation only).
    overlap: Option<&'a crate::stages::evaluate::Overlap>,
    /// The frame of every position written: the graph frame (track 0 starts at the origin), or, with
    /// ground truth, that frame as is (alignments are in `accuracy`).
    frame: &'static str,
}

/// `report.json`: the dataset, the parameters as run, counts, times, the solver summary, accuracy and
/// what each optional stage did.
pub(super) fn write_report(r: &PipelineResult, ds: &Dataset, path: &Path) -> Result<()> {
    let report = Report {
        dataset: ds.source.display().to_string(),
        provenance: &r.provenance,
        truth_fingerprint: ds.truth_fingerprint(),
        // As run: the start protocol resolved, and every key it decides filled in.
        parameters: &r.setup.config,
        counts: &r.counts,
        times: &r.times,
        solver: &r.solve.solution.summary,
        variances: r.solve.variances.as_ref(),
        odometry_scales: r.solve.scales.as_ref().map(|s| OdometryScales {
            rounds: s.rounds,
            converged: s.converged,
            last_change: s.last_change,
            per_track: r
                .motion
                .tracks
                .iter()
                .zip(&s.scales)
                .map(|(t, &scale)| TrackScale {
                    user: &t.user,
                    scale,
                })
                .collect(),
        }),
        refit: r.estimate.refit.as_ref().map(|f| Refit {
            mean_shift: f.mean_shift,
            common_scale: f.common_scale,
            common_scale_divided: f.common_scale_divided,
            per_track: r
                .motion
                .tracks
                .iter()
                .zip(&f.moves)
                .map(|(t, m)| WalkRefit {
                    user: &t.user,
                    moved: *m,
                })
                .collect(),
        }),
        marginals: r.estimate.uncertainty.as_ref(),
        frames: r.joins.frames.as_ref().map(|f| Frames {
            reference: f.reference.map(|k| r.motion.tracks[k].user.as_str()),
            votes: f.votes,
            per_track: r
                .motion
                .tracks
                .iter()
                .zip(&f.yaws)
                .map(|(t, &yaw)| TrackYaw { user: &t.user, yaw })
                .collect(),
            pairs: &f.pairs,
        }),
        building_axes: r.motion.axes.as_ref(),
        accuracy: r.evaluation.accuracy.as_ref(),
        loop_precision: r.evaluation.loop_precision.as_deref(),
        protocol_choices: &r.setup.choices,
        warnings: &r.warnings,
        notes: &r.notes,
        placement: r.joins.placement.as_ref(),
        overlap: r.evaluation.overlap.as_ref(),
        unplaced: &r.joins.unplaced,
        localized: r
            .localized
            .iter()
            .map(|w| LocalizedReport {
                user: &w.track.user,
                nodes: w.placed.poses.len(),
                matched: w.placed.matched,
                fit_rotation: w.placed.fit.rotation,
                fit_translation: w.placed.fit.translation,
                fit_score: w.placed.fit.score,
                fit_margin: w.placed.fit.margin,
                chain_ties: w.ties,
            })
            .collect(),
        frame: frame_of(r.setup.protocol),
    };
    write(
        path,
        &serde_json::to_string_pretty(&report).expect("report serialises"),
    )
}

/// What the written positions are relative to, by the start protocol the run used.
pub(crate) fn frame_of(protocol: StartProtocol) -> &'static str {
    match protocol {
        StartProtocol::Anchored => {
            "the floor's frame, metres (as the ground truth): each walk's first node is anchored at its \
             first waypoint"
        }
        StartProtocol::Unknown => {
            "graph frame: the placement's, fixed to one placed walk at its own odometry (no ground truth \
             used; report.json's placement names it)"
        }
        StartProtocol::Common | StartProtocol::Auto => {
            "graph frame: the first node of the first track is held at its odometry pose"
        }
    }
}
