//! What a run produced, grouped by the stage that produced it, in the order the stages run.
use super::stages::StageTimes;
use crate::config::{Config, StartProtocol};
use crate::stages::chain::ChainLink;
use crate::stages::evaluate::{loops::LoopPrecision, Accuracy, Overlap};
use crate::stages::fingerprints::Fingerprint;
use crate::stages::frames::FrameAlignment;
use crate::stages::localize::LocalizedWalk;
use crate::stages::loops::{LoopEdge, LoopKind};
use crate::stages::model::VarianceModel;
use crate::stages::motion::{BuildingAxes, Track};
use crate::stages::placement::Placement;
use crate::stages::refit::RefitReport;
use crate::stages::turning::Turn;
use rfslam_graph::graph::PoseGraph;
use rfslam_graph::optimizers::{Marginals, ScaleReport, Solution, VarianceReport};
use rfslam_graph::variables::Pose2;
use serde::Serialize;

/// Everything the pipeline produced.
pub struct PipelineResult {
    pub setup: Setup,
    pub motion: Motion,
    pub radio: Radio,
    pub joins: Joins,
    pub loops: Loops,
    pub solve: Solve,
    pub estimate: Estimate,
    /// Anchored starts: the walks with no waypoint, placed on the anchored walks' map after the solve
    /// (`start.unanchored = "localize"`); not part of the graph, the estimate or the radio map.
    pub localized: Vec<LocalizedWalk>,
    pub evaluation: Evaluation,
    pub counts: Counts,
    pub times: StageTimes,
    /// What an optional stage the protocol turned on (not the config) found it could not do: said,
    /// not warned about.
    pub notes: Vec<String>,
    pub warnings: Vec<String>,
    /// Where the results come from: version, configuration and input hashes, host, times.
    pub provenance: crate::pipeline::provenance::Provenance,
}

/// What the run was set up with.
pub struct Setup {
    /// The configuration as run: the options' config with every key the start protocol decides filled
    /// in (`Config::for_protocol`).
    pub config: Config,
    /// The start protocol run with, and why when `start.protocol = "auto"` chose it.
    pub protocol: StartProtocol,
    pub reason: Option<&'static str>,
    /// The keys the config left unset that the protocol set otherwise than the paper
    /// (`Config::protocol_choices`), as `key = value`.
    pub choices: Vec<String>,
    /// Warnings for the keys the config sets that this run does not use, and why
    /// (`Config::unused_keys`).
    pub unused: Vec<String>,
}

/// The motion stage: a dead-reckoned track per walk in the graph, moved where the frame alignment or
/// the placement put it.
pub struct Motion {
    pub tracks: Vec<Track>,
    /// Index into the dataset's users of each track.
    pub user_of_track: Vec<usize>,
    /// With `motion.building_axes`: the walking directions the headings were snapped to.
    pub axes: Option<BuildingAxes>,
}

/// The fingerprint and training stages.
pub struct Radio {
    /// Per track, each node's fingerprint.
    pub fingerprints: Vec<Vec<Fingerprint>>,
    pub model: VarianceModel,
}

/// What joins the walks besides the loops, by start protocol.
pub struct Joins {
    /// With `frames.enabled` (common start): the yaw each track's frame was turned by.
    pub frames: Option<FrameAlignment>,
    /// Under unknown starts, how the walks were placed (track indices of the dataset's usable users,
    /// before the unplaced ones were left out) and the names of those left unplaced.
    pub placement: Option<Placement>,
    pub unplaced: Vec<String>,
    /// Links from the end of one walk to the start of the same phone's next walk (`[chain]`).
    pub chain: Vec<ChainLink>,
}

/// The loop detection and turning matching stages.
pub struct Loops {
    /// Per track, the turns detected.
    pub turns: Vec<Vec<Turn>>,
    /// The loops kept, fingerprint and turning ones.
    pub edges: Vec<LoopEdge>,
}

/// The graph and optimisation stages.
pub struct Solve {
    /// The graph solved last: reweighted by the variance factors or its odometry rescaled, if asked for.
    pub graph: PoseGraph,
    /// First vertex of each track (its nodes are consecutive vertices).
    pub first_vertex: Vec<usize>,
    /// Track links `(from track, to track, xy variance)` between first nodes: every track to track 0
    /// under the common start, placed walks to each other under unknown starts.
    pub links: Vec<(usize, usize, f64)>,
    pub solution: Solution,
    /// With `solver.estimate_variances`: the estimated variance factors.
    pub variances: Option<VarianceReport>,
    /// With `motion.estimate_scale`: each track's odometry scale.
    pub scales: Option<ScaleReport>,
    /// With `solver.marginals`: the poses' covariances at the solution.
    pub marginals: Option<Marginals>,
}

/// The estimate: the solved poses per track, moved by the walk refit when it ran.
pub struct Estimate {
    /// Optimised node poses per track.
    pub poses: Vec<Vec<Pose2>>,
    /// With `refit.enabled`: how each walk was moved after the solve (`poses` is then the moved one).
    pub refit: Option<RefitReport>,
    /// With `solver.marginals`: per track each node's position covariance `[xx, xy, yy]` at the
    /// estimate (turned and stretched with its walk's refit), and their summary.
    pub covariances: Option<Vec<Vec<[f64; 3]>>>,
    pub uncertainty: Option<super::Uncertainty>,
}

/// Against the ground truth, when there is some.
pub struct Evaluation {
    pub accuracy: Option<Accuracy>,
    /// How far apart, in truth, the two ends of each kept loop are.
    pub loop_precision: Option<Vec<LoopPrecision>>,
    /// Under unknown starts: how the walks overlap, the bound on how many walks one frame can hold.
    pub overlap: Option<Overlap>,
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
    pub(super) fn of(r: &PipelineResult, scans: usize, loop_candidates: usize) -> Counts {
        let fps = &r.radio.fingerprints;
        let nodes: usize = fps.iter().map(|f| f.len()).sum();
        let readings: usize = fps.iter().flatten().map(|f| f.len()).sum();
        let of_kind = |k: LoopKind| r.loops.edges.iter().filter(|e| e.kind == k).count();
        Counts {
            users: r.motion.tracks.len(),
            nodes,
            scans,
            mean_aps_per_fingerprint: readings as f64 / nodes.max(1) as f64,
            loop_candidates,
            fingerprint_loops: of_kind(LoopKind::Fingerprint),
            turning_loops: of_kind(LoopKind::Turning),
            track_links: r.solve.links.len(),
            chain_links: r.joins.chain.len(),
            localized_walks: r.localized.len(),
            turns_detected: r.loops.turns.iter().map(|t| t.len()).sum(),
            training_pairs: r.radio.model.training_pairs,
        }
    }
}
