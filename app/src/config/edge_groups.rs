//! The pipeline's edge groups: what produced each edge of its pose graphs, and which of them a loop loss
//! applies to. The backend knows only the kinds (odometry, loop, prior) and the group names.
use rfslam_graph::graph::{EdgeKind, GraphError, PoseGraph};
use rfslam_graph::robust::{RobustLoss, RobustPolicy};
use rfslam_graph::{Information, Pose2};
use serde::{Deserialize, Serialize};

/// What produced an edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeGroup {
    /// Consecutive nodes of one track (dead reckoning / VIO).
    Odometry,
    /// A loop claimed from WiFi fingerprint similarity.
    FingerprintLoop,
    /// A loop claimed from matching turns of two tracks.
    TurningLoop,
    /// An edge joining the tracks of two users (a common start, or placed walks).
    TrackLink,
    /// A prior on one node (an anchor, a compass heading).
    Prior,
    /// One walk's end joined to the start of the same phone's next walk (`crate::stages::chain`).
    ChainLink,
    /// A walk being localised held at where a chain link puts it (`crate::stages::localize`): a prior from a
    /// clock, so no loss.
    ChainTie,
}

impl EdgeGroup {
    /// What its edges measure, for the backend.
    pub fn kind(self) -> EdgeKind {
        match self {
            EdgeGroup::Odometry => EdgeKind::Odometry,
            EdgeGroup::Prior | EdgeGroup::ChainTie => EdgeKind::Prior,
            EdgeGroup::FingerprintLoop
            | EdgeGroup::TurningLoop
            | EdgeGroup::TrackLink
            | EdgeGroup::ChainLink => EdgeKind::Loop,
        }
    }

    /// Whether the loop loss applies to it: loops and links claimed from WiFi can be wrong outright.
    /// Odometry, priors and chain links come from motion sensors, anchors and clocks, whose errors
    /// their noise models describe.
    pub fn is_loop_like(self) -> bool {
        matches!(
            self,
            EdgeGroup::FingerprintLoop | EdgeGroup::TurningLoop | EdgeGroup::TrackLink
        )
    }

    /// Adds an edge of this group to `graph` (`from = None` for a prior).
    pub fn add(
        self,
        graph: &mut PoseGraph,
        from: Option<u64>,
        to: u64,
        measurement: Pose2,
        information: Information,
    ) -> Result<usize, GraphError> {
        let group = graph.add_group(self.name(), self.kind())?;
        graph.add_edge_in(group, from, to, measurement, information)
    }

    /// The number of `graph`'s edges in this group.
    pub fn count(self, graph: &PoseGraph) -> usize {
        graph.group_id(self.name()).map_or(0, |id| {
            graph.edges().iter().filter(|e| e.group == id).count()
        })
    }

    /// `loss` on every loop-like group, none elsewhere.
    pub fn loop_policy(loss: RobustLoss) -> RobustPolicy {
        let mut p = RobustPolicy::none();
        for g in EdgeGroup::ALL.iter().filter(|g| g.is_loop_like()) {
            p.set_group(g.name(), loss.nontrivial());
        }
        p
    }
}

rfslam_graph::names!(EdgeGroup, "edge group" {
    Odometry => "odometry",
    FingerprintLoop => "fingerprint_loop",
    TurningLoop => "turning_loop",
    TrackLink => "track_link",
    Prior => "prior",
    ChainLink => "chain_link",
    ChainTie => "chain_tie",
});
crate::value_enum!(EdgeGroup);
