//! The loop section (`[loops]`): the method, the keys both methods share, and each method's own keys
//! (the paper's rule and the consensus), written flat in TOML as they always were.
use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

/// How loop closures are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopMethod {
    /// The paper's: fingerprint pairs similar to at least theta_s within the odometric and heading gates.
    Paper,
    /// Beyond the paper, for walks anchored apart (`crate::stages::loops::consensus`): each node's most similar
    /// node of every walk within a few metres in the anchored dead reckoning, kept where a walk pair's
    /// matches agree on one offset.
    Consensus,
}

/// How loops are found (`[loops]`): the method, the keys both methods share, and each method's own
/// keys. In TOML the methods' keys sit flat in `[loops]`, as they always have (`LoopKeys`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(from = "LoopKeys", into = "LoopKeys")]
pub struct LoopConfig {
    /// How loops are found: paper (theta_s within the odometric and heading gates) or consensus
    /// (beyond the paper, for walks anchored apart: each node's most similar node of every walk
    /// within loops.gate in the anchored dead reckoning, kept where the walk pair's matches agree
    /// on one offset; docs/LOOPS.md).
    pub method: Option<LoopMethod>,
    /// Pairs of one track must be at least this far apart along it, m (beyond the paper: nearer
    /// pairs are odometry's job).
    pub min_travel_same_track: f64,
    /// Heading variance of loop and link edges, rad^2 (paper: 1000, i.e. unknown).
    pub orientation_variance: f64,
    /// Join the first nodes of all tracks (the paper's common start).
    pub link_tracks: bool,
    /// The loops joining one pair of tracks carry together at most the information of this many
    /// loops: with n > pair_cap loops each variance is multiplied by n / pair_cap (beyond the
    /// paper: two short crowdsourced walks through one place give many near-identical matches whose
    /// errors are one error, not n).
    pub pair_cap: Option<f64>,
    /// The paper's rule's own keys.
    pub paper: PaperLoops,
    /// The consensus's own keys.
    pub consensus: ConsensusLoops,
}

/// The paper's loop rule: fingerprint pairs similar to at least theta_s within the odometric and
/// heading gates.
#[derive(Clone, Debug, PartialEq, DocumentedFields)]
pub struct PaperLoops {
    /// theta_s: a pair at least this similar is a loop candidate (paper: 0.7).
    pub similarity_threshold: f64,
    /// Candidates are at most this far apart in odometry, m (paper: 50).
    pub max_distance: f64,
    /// Candidates differ by at most this in heading, rad (paper: 0.3).
    pub max_heading_difference: f64,
    /// Keep each fingerprint's most similar candidates only, at most this many (beyond the paper: a
    /// crowd revisiting one place would otherwise add loops quadratically); 0: no limit.
    pub max_per_node: usize,
}

/// The consensus loops (beyond the paper, for walks anchored apart, `docs/LOOPS.md`).
#[derive(Clone, Debug, PartialEq, DocumentedFields)]
pub struct ConsensusLoops {
    /// Consensus: candidates lie at most this far apart in the anchored dead reckoning, m (chosen
    /// leave-one-floor-out on ILC 2.0).
    pub gate: f64,
    /// Consensus: each fingerprint is summed with this many scans either side in its walk before
    /// the cosine (0: none).
    pub smoothing: usize,
    /// Consensus: a candidate is at least this similar.
    pub min_similarity: f64,
    /// Consensus: a walk pair's candidates agree when their offsets lie within this of each other,
    /// m.
    pub consensus_radius: f64,
    /// Consensus: a walk pair is kept when its agreeing candidates hold at least this many distinct
    /// nodes of each walk.
    pub min_inlier_nodes: usize,
    /// Consensus: a loop's position variance is this times var(d|s), so that 95 % ellipses hold
    /// about 95 % of loops (chosen leave-one-floor-out on ILC 2.0).
    pub variance_scale: f64,
    /// Consensus: a loop between two passes whose headings lie within this of each other (or of
    /// opposite ones) is shaped by `along_scale` and `across_scale`, degrees (docs/LOOPS.md).
    pub parallel_angle: f64,
    /// Consensus: a loop between parallel passes has its variance along them times this (WiFi
    /// places a match along a corridor to metres; 1: round; ILC 2.0's folds give 1.76-1.91, docs/LOOPS.md).
    pub along_scale: f64,
    /// Consensus: and across them times this (two passes of one corridor lie within its width; 1:
    /// round; ILC 2.0's folds give 0.51-0.58).
    pub across_scale: f64,
}

impl LoopConfig {
    /// `method`, else the paper's (as read alone; `Config::for_protocol` gives the protocol's).
    pub fn method(&self) -> LoopMethod {
        self.method.unwrap_or(LoopMethod::Paper)
    }
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            method: None,
            min_travel_same_track: 10.0,
            orientation_variance: 1000.0,
            link_tracks: true,
            pair_cap: None,
            paper: PaperLoops {
                similarity_threshold: 0.7,
                max_distance: 50.0,
                max_heading_difference: 0.3,
                max_per_node: 3,
            },
            consensus: ConsensusLoops {
                gate: 5.0,
                smoothing: 1,
                min_similarity: 0.5,
                consensus_radius: 4.0,
                min_inlier_nodes: 2,
                variance_scale: 0.1,
                parallel_angle: 45.0,
                along_scale: 1.0,
                across_scale: 1.0,
            },
        }
    }
}

/// `[loops]` as written: every key flat, in the order `rfslam config --print` lists them.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct LoopKeys {
    method: Option<LoopMethod>,
    similarity_threshold: f64,
    max_distance: f64,
    max_heading_difference: f64,
    min_travel_same_track: f64,
    orientation_variance: f64,
    link_tracks: bool,
    max_per_node: usize,
    pair_cap: Option<f64>,
    gate: f64,
    smoothing: usize,
    min_similarity: f64,
    consensus_radius: f64,
    min_inlier_nodes: usize,
    variance_scale: f64,
    parallel_angle: f64,
    along_scale: f64,
    across_scale: f64,
}

impl Default for LoopKeys {
    fn default() -> Self {
        LoopConfig::default().into()
    }
}

impl From<LoopKeys> for LoopConfig {
    fn from(k: LoopKeys) -> Self {
        LoopConfig {
            method: k.method,
            min_travel_same_track: k.min_travel_same_track,
            orientation_variance: k.orientation_variance,
            link_tracks: k.link_tracks,
            pair_cap: k.pair_cap,
            paper: PaperLoops {
                similarity_threshold: k.similarity_threshold,
                max_distance: k.max_distance,
                max_heading_difference: k.max_heading_difference,
                max_per_node: k.max_per_node,
            },
            consensus: ConsensusLoops {
                gate: k.gate,
                smoothing: k.smoothing,
                min_similarity: k.min_similarity,
                consensus_radius: k.consensus_radius,
                min_inlier_nodes: k.min_inlier_nodes,
                variance_scale: k.variance_scale,
                parallel_angle: k.parallel_angle,
                along_scale: k.along_scale,
                across_scale: k.across_scale,
            },
        }
    }
}

impl From<LoopConfig> for LoopKeys {
    fn from(c: LoopConfig) -> Self {
        let (p, q) = (c.paper, c.consensus);
        LoopKeys {
            method: c.method,
            similarity_threshold: p.similarity_threshold,
            max_distance: p.max_distance,
            max_heading_difference: p.max_heading_difference,
            min_travel_same_track: c.min_travel_same_track,
            orientation_variance: c.orientation_variance,
            link_tracks: c.link_tracks,
            max_per_node: p.max_per_node,
            pair_cap: c.pair_cap,
            gate: q.gate,
            smoothing: q.smoothing,
            min_similarity: q.min_similarity,
            consensus_radius: q.consensus_radius,
            min_inlier_nodes: q.min_inlier_nodes,
            variance_scale: q.variance_scale,
            parallel_angle: q.parallel_angle,
            along_scale: q.along_scale,
            across_scale: q.across_scale,
        }
    }
}

rfslam_graph::names!(LoopMethod, "loop method" { Paper => "paper", Consensus => "consensus" });
crate::value_enum!(LoopMethod);
