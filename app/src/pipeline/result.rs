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
    /// What the run was set up with.
    pub setup: Setup,
    /// The tracks.
    pub motion: Motion,
    /// The fingerprints and the variance model.
    pub radio: Radio,
    /// What joined the walks besides the loops.
    pub joins: Joins,
    /// The turns detected and the loops kept.
    pub loops: Loops,
    /// The graph and its solution.
    pub solve: Solve,
    /// With `trust.enabled`: whether the solve predicts its held-out loops better than dead reckoning,
    /// and whether the estimate fell back to dead reckoning.
    pub trust: Option<crate::stages::trust::TrustReport>,
    /// Seeded starts: the seeds, the walks placed onto the map round by round and those not placed.
    pub seeded: Option<crate::stages::seeded::SeededReport>,
    /// The estimated poses.
    pub estimate: Estimate,
    /// With `floor_plan.path`: the plan's walkable area and what matching on it did.
    pub floor_plan: Option<PlanUsed>,
    /// Anchored starts: the walks with no waypoint, placed on the anchored walks' map after the solve
    /// (`start.unanchored = "localize"`); unknown starts: the walks the pair offsets left out, placed
    /// on the placed walks' map. Not part of the graph or the estimate; unknown starts' (placed only
    /// when sure) are in the radio map.
    pub localized: Vec<LocalizedWalk>,
    /// Accuracy against the ground truth, where there is some.
    pub evaluation: Evaluation,
    /// Counts for the report.
    pub counts: Counts,
    /// Seconds per stage.
    pub times: StageTimes,
    /// What an optional stage the protocol turned on (not the config) found it could not do: said,
    /// not warned about.
    pub notes: Vec<String>,
    /// What the user should act on, in the order the stages said it.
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
    /// Why `start.protocol = "auto"` chose it (`None` when the config set the protocol).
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
    /// A dead-reckoned track per walk in the graph.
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
    /// The variance model `var(d|s)`: trained on this dataset, or the one given (`--model`).
    pub model: VarianceModel,
}

/// What joins the walks besides the loops, by start protocol.
pub struct Joins {
    /// With `frames.enabled` (common start): the yaw each track's frame was turned by.
    pub frames: Option<FrameAlignment>,
    /// Under unknown starts, how the walks were placed (track indices of the dataset's usable users,
    /// before the unplaced ones were left out) and the names of those left unplaced.
    pub placement: Option<Placement>,
    /// The walks left unplaced (unknown starts), and why.
    pub unplaced: Vec<crate::stages::seeded::UnplacedWalk>,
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
    /// The solution of `graph`: a pose per vertex and the solve's summary.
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
    /// With `solver.marginals`: the summary of those covariances (`None` also when every node is held
    /// fixed).
    pub uncertainty: Option<super::Uncertainty>,
}

/// A floor plan used: its walkable area (for the plots) and its report.
pub struct PlanUsed {
    /// What the plan did.
    pub report: crate::stages::floor_plan::FloorPlanReport,
    /// The plan's walkable area.
    pub area: crate::stages::floor_plan::WalkableArea,
}

/// Against the ground truth, when there is some.
pub struct Evaluation {
    /// The estimate's and the raw odometry's errors at the ground-truth samples.
    pub accuracy: Option<Accuracy>,
    /// How far apart, in truth, the two ends of each kept loop are.
    pub loop_precision: Option<Vec<LoopPrecision>>,
    /// Under unknown starts: how the walks overlap, the bound on how many walks one frame can hold.
    pub overlap: Option<Overlap>,
    /// Under unknown starts: how much of the largest overlap group was placed, and how well.
    pub placement: Option<crate::stages::evaluate::PlacementScore>,
}

/// Counts for the report.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct Counts {
    /// Number of tracks (walks in the graph).
    pub users: usize,
    /// Number of nodes, all tracks'.
    pub nodes: usize,
    /// Number of scans in the dataset, all users'.
    pub scans: usize,
    /// Mean number of access points in a node's fingerprint.
    pub mean_aps_per_fingerprint: f64,
    /// Loop candidates found, before turning matching made them loops.
    pub loop_candidates: usize,
    /// Fingerprint loops kept.
    pub fingerprint_loops: usize,
    /// Turning loops kept.
    pub turning_loops: usize,
    /// Track links between first nodes in the graph.
    pub track_links: usize,
    /// Links between one phone's consecutive walks (`[chain]`).
    pub chain_links: usize,
    /// Walks localised on the map (anchored starts: with no waypoint; unknown starts: left out by
    /// the pair offsets), not in the graph.
    pub localized_walks: usize,
    /// Turns detected, all tracks'.
    pub turns_detected: usize,
    /// Training samples `(s, d)` of the variance model used.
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
