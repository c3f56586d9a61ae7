//! `report.json`: the dataset, the parameters as run, counts, times, the solver summary, accuracy and
//! what each optional stage did.
use super::write;
use crate::config::{Config, StartProtocol};
use crate::dataset::Dataset;
use crate::error::Result;
use crate::pipeline::PipelineResult;
use rfslam_graph::optimizers::SolveSummary;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The estimated odometry scales, named by user.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OdometryScales {
    pub rounds: usize,
    pub converged: bool,
    pub last_change: f64,
    pub per_track: Vec<TrackScale>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackScale {
    pub user: String,
    pub scale: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WalkRefit {
    pub user: String,
    #[serde(flatten)]
    pub moved: crate::stages::walkfit::WalkMove,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Refit {
    pub mean_shift: f64,
    /// The median fitted scale, and whether it was divided out (`refit.keep_common_scale`).
    pub common_scale: f64,
    pub common_scale_divided: bool,
    pub per_track: Vec<WalkRefit>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrackYaw {
    pub user: String,
    /// The yaw the track's frame was turned by about its first node, rad; null: kept as it was.
    pub yaw: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Frames {
    /// The user whose frame the others were turned into; null when step-counter tracks hold north.
    pub reference: Option<String>,
    pub votes: usize,
    pub per_track: Vec<TrackYaw>,
    /// The supported pairs (track indices in `per_track`'s order).
    pub pairs: Vec<crate::stages::frames::PairYaw>,
}

/// A walk localised on the map: how many of its nodes had a match near the fitted place, the rigid fit
/// that placed its PDR (rotation about its centroid, translation), its log-likelihood and its margin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LocalizedReport {
    pub user: String,
    pub nodes: usize,
    pub matched: usize,
    pub fit_rotation: f64,
    pub fit_translation: [f64; 2],
    pub fit_score: f64,
    /// Over the best fit placing the walk 6 m or more away (null: no match suggests another place).
    pub fit_margin: Option<f64>,
    /// Its nodes held by chain links to anchored walks.
    pub chain_ties: usize,
}

/// `report.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunReport {
    /// The input the run read.
    pub dataset: String,
    /// rfslam's version and commit, the configuration's and the input's hashes, host and times.
    pub provenance: crate::pipeline::provenance::Provenance,
    /// `Dataset::truth_fingerprint`: `rfslam eval` refuses a dataset whose ground truth differs.
    pub truth_fingerprint: String,
    /// The configuration as run: the start protocol resolved and every key it decides filled in.
    pub parameters: Config,
    /// Users, nodes, scans, loops and links of the run.
    pub counts: crate::pipeline::Counts,
    /// Seconds per stage.
    pub times: crate::pipeline::StageTimes,
    /// The solver's summary: why it stopped, chi2, iterations, times.
    pub solver: SolveSummary,
    /// With `trust.enabled`: whether the solve predicts its loops, held out a fold at a time, better than
    /// dead reckoning does; `fell_back`: the positions written are dead reckoning.
    pub trust: Option<crate::stages::trust::TrustReport>,
    /// With `solver.estimate_variances`: each round's variance components and the total factors.
    pub variances: Option<rfslam_graph::optimizers::VarianceReport>,
    /// With `motion.estimate_scale`: each track's odometry scale.
    pub odometry_scales: Option<OdometryScales>,
    /// With `refit.enabled`: how each walk was moved after the solve (rotation and scale about its first
    /// node, then a translation; the positions written are the moved ones).
    pub refit: Option<Refit>,
    /// With `solver.marginals`: the spread of the nodes' position uncertainty (each node's covariance is
    /// in its trajectory and radio-map rows).
    pub marginals: Option<crate::pipeline::Uncertainty>,
    /// With `frames.enabled` (common start): the yaw each Tango-style track's frame was turned by.
    pub frames: Option<Frames>,
    /// With `motion.building_axes`: the walking directions the step headings were snapped to.
    pub building_axes: Option<crate::stages::motion::BuildingAxes>,
    /// With ground truth: the estimate's and the dead reckoning's errors.
    pub accuracy: Option<crate::stages::evaluate::Accuracy>,
    /// With ground truth: how far apart, in truth, each kept loop's two ends are, per loop kind.
    pub loop_precision: Option<Vec<crate::stages::evaluate::loops::LoopPrecision>>,
    /// The keys the config left unset that the start protocol set otherwise than the paper.
    pub protocol_choices: Vec<String>,
    /// What the user should act on.
    pub warnings: Vec<String>,
    /// What optional stages the protocol turned on could not do.
    pub notes: Vec<String>,
    /// Unknown starts: the pair offsets and walk translations found from WiFi (track indices count the
    /// usable users in dataset order), and the walks left unplaced.
    pub placement: Option<crate::stages::placement::Placement>,
    /// Seeded starts: the seeds, the walks placed onto the map round by round (with their margins), the
    /// walks not placed with the reason, and the placed walks' errors.
    pub seeded: Option<crate::stages::seeded::SeededReport>,
    /// Unknown starts: the walks left unplaced, and why (a report written before the reasons were
    /// has names alone, read with an empty reason).
    #[serde(deserialize_with = "unplaced_walks")]
    pub unplaced: Vec<crate::stages::seeded::UnplacedWalk>,
    /// Anchored starts: the walks with no waypoint, localised on the anchored walks' map after the solve;
    /// unknown starts: the walks the pair offsets left out, on the placed walks' map (their
    /// trajectories are written beside the others'; they are not in the graph, and only unknown
    /// starts' are in the radio map).
    pub localized: Vec<LocalizedReport>,
    /// Unknown starts with ground truth: the walks' overlap groups (evaluation only).
    pub overlap: Option<crate::stages::evaluate::Overlap>,
    /// Unknown starts with ground truth: how much of the largest overlap group was placed, the placed
    /// walks' median and p90 error after one rigid alignment, and the share over 10 m off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placement_score: Option<crate::stages::evaluate::PlacementScore>,
    /// The frame of every position written: the graph frame (track 0 starts at the origin), or, with
    /// ground truth, that frame as is (alignments are in `accuracy`).
    pub frame: String,
    /// The floor plan, when the run used one (`floor_plan.path`); absent from a map-free run's report.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor_plan: Option<crate::stages::floor_plan::FloorPlanReport>,
}

/// `report.json`: the dataset, the parameters as run, counts, times, the solver summary, accuracy and
/// what each optional stage did.
impl RunReport {
    /// The report of `r`, a run of `ds`.
    pub fn of(r: &PipelineResult, ds: &Dataset) -> RunReport {
        let users = |t: usize| r.motion.tracks[t].user.clone();
        RunReport {
            dataset: ds.source.display().to_string(),
            provenance: r.provenance.clone(),
            truth_fingerprint: ds.truth_fingerprint(),
            // As run: the start protocol resolved, and every key it decides filled in.
            parameters: r.setup.config.clone(),
            counts: r.counts.clone(),
            times: r.times.clone(),
            solver: r.solve.solution.summary.clone(),
            trust: r.trust.clone(),
            variances: r.solve.variances.clone(),
            odometry_scales: r.solve.scales.as_ref().map(|s| OdometryScales {
                rounds: s.rounds,
                converged: s.converged,
                last_change: s.last_change,
                per_track: (s.scales.iter().enumerate())
                    .map(|(t, &scale)| TrackScale {
                        user: users(t),
                        scale,
                    })
                    .collect(),
            }),
            refit: r.estimate.refit.as_ref().map(|f| Refit {
                mean_shift: f.mean_shift,
                common_scale: f.common_scale,
                common_scale_divided: f.common_scale_divided,
                per_track: (f.moves.iter().enumerate())
                    .map(|(t, m)| WalkRefit {
                        user: users(t),
                        moved: *m,
                    })
                    .collect(),
            }),
            marginals: r.estimate.uncertainty,
            frames: r.joins.frames.as_ref().map(|f| Frames {
                reference: f.reference.map(users),
                votes: f.votes,
                per_track: (f.yaws.iter().enumerate())
                    .map(|(t, &yaw)| TrackYaw {
                        user: users(t),
                        yaw,
                    })
                    .collect(),
                pairs: f.pairs.clone(),
            }),
            building_axes: r.motion.axes,
            accuracy: r.evaluation.accuracy.clone(),
            loop_precision: r.evaluation.loop_precision.clone(),
            protocol_choices: r.setup.choices.clone(),
            warnings: r.warnings.clone(),
            notes: r.notes.clone(),
            placement: r.joins.placement.clone(),
            overlap: r.evaluation.overlap.clone(),
            placement_score: r.evaluation.placement.clone(),
            seeded: r.seeded.clone(),
            unplaced: r.joins.unplaced.clone(),
            localized: (r.localized.iter())
                .map(|w| LocalizedReport {
                    user: w.track.user.clone(),
                    nodes: w.placed.poses.len(),
                    matched: w.placed.matched,
                    fit_rotation: w.placed.fit.rotation,
                    fit_translation: w.placed.fit.translation,
                    fit_score: w.placed.fit.score,
                    fit_margin: w
                        .placed
                        .fit
                        .margin
                        .is_finite()
                        .then_some(w.placed.fit.margin),
                    chain_ties: w.ties,
                })
                .collect(),
            frame: frame_of(r.setup.protocol).into(),
            floor_plan: r.floor_plan.as_ref().map(|p| p.report.clone()),
        }
    }

    /// Reads a `report.json`; an error names the file and line.
    pub fn read(path: &Path) -> Result<RunReport> {
        let text = crate::error::read_text(path)?;
        serde_json::from_str(&text).map_err(|e| {
            crate::error::Error::parse(path, e.line(), format!("not a run report: {e}"))
        })
    }
}

/// `report.json`: the dataset, the parameters as run, counts, times, the solver summary, accuracy and
/// what each optional stage did.
pub(super) fn write_report(r: &PipelineResult, ds: &Dataset, path: &Path) -> Result<()> {
    let report = RunReport::of(r, ds);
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
        StartProtocol::Seeded => {
            "the floor's frame, metres (as the ground truth): the seed walks are anchored at their \
             first waypoints, the others where the growing map placed them"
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

/// `unplaced` as written now, or as a list of names (older reports).
fn unplaced_walks<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<Vec<crate::stages::seeded::UnplacedWalk>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Entry {
        Walk(crate::stages::seeded::UnplacedWalk),
        Name(String),
    }
    Ok(Vec::<Entry>::deserialize(d)?
        .into_iter()
        .map(|e| match e {
            Entry::Walk(w) => w,
            Entry::Name(user) => crate::stages::seeded::UnplacedWalk {
                user,
                reason: String::new(),
            },
        })
        .collect())
}
