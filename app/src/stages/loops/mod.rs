//! Loop closures (the paper's "Finding Loop Closure Candidates" and the loop edges).
//! - [`index`]: the paper's candidates, fingerprint pairs within and across users gated by odometric
//!   distance (50 m) and heading difference (0.3 rad), similar to at least theta_s, found through an
//!   inverted index;
//! - [`consensus`]: beyond the paper, for walks anchored apart: candidates within a few metres of each
//!   other in the anchored dead reckoning, kept where a walk pair's matches agree on one offset;
//! - [`classify`]: each candidate becomes a turning loop (both poses at detected turns whose segments match
//!   by ICP, xy variance 5.0) or a fingerprint loop (xy variance from var(d|s)). Both have a zero
//!   transform and orientation variance 1000.
pub mod classify;
pub mod consensus;
pub mod index;
pub mod method;
pub mod offsets;

pub use classify::{classify, detect_turns, share_pair_information};
pub use consensus::{consensus_candidates, smoothed};
pub use index::{find_candidates, nearest_of_other_tracks};
pub use method::{finder, LoopFinder};

use crate::stages::motion::Track;
use rfslam_graph::variables::Pose2;
use serde::Serialize;

/// A node of one track: the track's index and the node's index in it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct NodeRef {
    /// The track's index.
    pub track: usize,
    /// The node's index in the track's nodes.
    pub node: usize,
}

/// A pair similar enough to be a loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LoopCandidate {
    /// One node of the pair.
    pub a: NodeRef,
    /// The other node of the pair.
    pub b: NodeRef,
    /// The cosine similarity of the two nodes' fingerprints, 0 to 1.
    pub similarity: f64,
}

/// What made a loop: a fingerprint match alone, or matching turns.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopKind {
    /// A fingerprint loop, its xy variance from var(d|s).
    Fingerprint,
    /// A turning loop: both poses at detected turns whose segments match by ICP.
    Turning,
}

/// A loop edge: zero transform between `a` and `b` with the given position variance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LoopEdge {
    /// One node of the loop.
    pub a: NodeRef,
    /// The other node of the loop.
    pub b: NodeRef,
    /// Whether it is a fingerprint or a turning loop.
    pub kind: LoopKind,
    /// The cosine similarity of the two nodes' fingerprints, 0 to 1.
    pub similarity: f64,
    /// Its own position variance, per axis, m^2: what it says of its error.
    pub xy_variance: f64,
    /// The factors on that variance along and across node `a`'s heading, the frame the loop's error
    /// is in (`[1, 1]`: round; see [`LoopShape`]).
    pub shape: [f64; 2],
    /// The factor (1 or more) the graph multiplies that variance by, when the loops of one pair of walks
    /// share their information (`loops.pair_cap`): their errors are one error, not many.
    pub share: f64,
    /// ICP fitness, when the pair was matched as a turn.
    pub fitness: Option<f64>,
}

/// How a fingerprint loop's variance follows the two passes' geometry. Between passes that run side
/// by side, WiFi places the match along them to metres, while the passes themselves lie within a
/// corridor's width of each other: the error is long along the passes and short across them
/// (docs/LOOPS.md, "The loops' shape"). Crossing passes keep a round variance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopShape {
    /// `|cos|` of the heading difference at or above which two passes run side by side.
    pub parallel_cos: f64,
    /// The variance factor along the passes.
    pub along: f64,
    /// The variance factor across them.
    pub across: f64,
}

impl LoopShape {
    /// No shape: every loop round.
    pub const ROUND: LoopShape = LoopShape {
        parallel_cos: 2.0,
        along: 1.0,
        across: 1.0,
    };

    /// The factors along and across `heading_a` for a loop between passes at `heading_a` and
    /// `heading_b`, rad.
    pub fn factors(&self, heading_a: f64, heading_b: f64) -> [f64; 2] {
        if (heading_b - heading_a).cos().abs() >= self.parallel_cos {
            [self.along, self.across]
        } else {
            [1.0, 1.0]
        }
    }
}

impl LoopEdge {
    /// The position variance the graph gives it: its own, shared with its pair's other loops.
    pub fn graph_variance(&self) -> f64 {
        self.xy_variance * self.share
    }
}

/// All nodes of all tracks in one flat list, with what the gates need.
pub(crate) struct Flat {
    pub refs: Vec<NodeRef>,
    pub pose: Vec<Pose2>,
    pub distance: Vec<f64>,
}

impl Flat {
    pub fn new(tracks: &[Track]) -> Self {
        let mut f = Flat {
            refs: Vec::new(),
            pose: Vec::new(),
            distance: Vec::new(),
        };
        for (t, tr) in tracks.iter().enumerate() {
            for (k, n) in tr.nodes.iter().enumerate() {
                f.refs.push(NodeRef { track: t, node: k });
                f.pose.push(n.pose);
                f.distance.push(n.distance);
            }
        }
        f
    }
}

#[cfg(test)]
pub(crate) mod test_support {
    use crate::stages::fingerprints::Fingerprint;
    use crate::stages::motion::{Node, Track};
    use rfslam_graph::variables::Pose2;

    pub(crate) fn track(points: &[(f64, f64, f64)]) -> Track {
        let mut d = 0.0;
        let mut nodes = Vec::new();
        for (k, &(x, y, th)) in points.iter().enumerate() {
            if k > 0 {
                let (px, py, _) = points[k - 1];
                d += ((x - px).powi(2) + (y - py).powi(2)).sqrt();
            }
            nodes.push(Node {
                t: k as f64,
                scan: k,
                pose: Pose2::new(x, y, th),
                distance: d,
            });
        }
        Track {
            nodes,
            ..Default::default()
        }
    }

    pub(crate) fn fp(ids: &[u32]) -> Fingerprint {
        Fingerprint::new(ids.to_vec(), ids.iter().map(|_| -60.0).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::LoopShape;

    #[test]
    fn only_passes_side_by_side_are_shaped() {
        let s = LoopShape {
            parallel_cos: 45f64.to_radians().cos(),
            along: 1.8,
            across: 0.5,
        };
        // The same way, the opposite way (within 45 degrees of either), and crossing.
        assert_eq!(s.factors(0.3, 0.5), [1.8, 0.5]);
        assert_eq!(s.factors(0.1, 0.1 + std::f64::consts::PI - 0.5), [1.8, 0.5]);
        assert_eq!(s.factors(0.0, 1.2), [1.0, 1.0]);
        assert_eq!(LoopShape::ROUND.factors(0.0, 0.0), [1.0, 1.0]);
    }
}
