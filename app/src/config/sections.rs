//! The configuration's sections for the paper's stages: fingerprints, the variance model, loops, turning
//! matching, the solver and the start protocol (with placement under unknown starts). Each default is the
//! paper's value, or for keys the paper does not have, the one measured best (`docs/RESULTS.md`).
use crate::config::edge_groups::EdgeGroup;
use rfslam_graph::optimizers::{FillOrdering, InitialGuess, Minimizer, SolverOptions};
use rfslam_graph::robust::RobustLoss;
use serde::{Deserialize, Serialize};

/// How RSS values (dBm) enter the cosine similarity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RssWeighting {
    /// The paper: the raw (negative) dBm values.
    Raw,
    /// `rss - offset_floor`: a positive strength, 0 at the floor, so strong APs weigh more.
    Offset,
}

impl RssWeighting {
    /// As the config spells it.
    pub fn name(self) -> &'static str {
        match self {
            RssWeighting::Raw => "raw",
            RssWeighting::Offset => "offset",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FingerprintConfig {
    /// theta_r, dBm; `None`: the start protocol's default (`Config::for_protocol`), the paper's -70 dBm
    /// when read alone (`threshold`).
    pub rss_threshold: Option<f64>,
    /// `None`: the start protocol's default, the paper's `raw` when read alone (`weighting`).
    pub weighting: Option<RssWeighting>,
    pub offset_floor: f64,
}

impl Default for FingerprintConfig {
    fn default() -> Self {
        FingerprintConfig {
            rss_threshold: None,
            weighting: None,
            offset_floor: -100.0,
        }
    }
}

impl FingerprintConfig {
    /// The paper's theta_r.
    pub const PAPER_THRESHOLD: f64 = -70.0;

    /// A fully given measure.
    pub fn new(rss_threshold: f64, weighting: RssWeighting) -> Self {
        FingerprintConfig {
            rss_threshold: Some(rss_threshold),
            weighting: Some(weighting),
            ..Default::default()
        }
    }

    /// theta_r: `rss_threshold`, else the paper's -70 dBm.
    pub fn threshold(&self) -> f64 {
        self.rss_threshold.unwrap_or(Self::PAPER_THRESHOLD)
    }

    /// `weighting`, else the paper's raw dBm.
    pub fn weighting(&self) -> RssWeighting {
        self.weighting.unwrap_or(RssWeighting::Raw)
    }

    /// The same measure with every key given (unset ones the paper's).
    pub fn resolved(&self) -> Self {
        FingerprintConfig {
            offset_floor: self.offset_floor,
            ..Self::new(self.threshold(), self.weighting())
        }
    }
}

/// Which training samples give `var(d|s)`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelWindow {
    /// Fixed bins `[k r, (k + 1) r)`: every `s` of a bin gets the bin's variance.
    #[default]
    Fixed,
    /// The samples within `r / 2` of `s` (the paper's "interval r around s"), tabulated every 0.01.
    Centered,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    pub bin_size: f64,
    /// How the samples of `var(d|s)` are chosen: fixed bins, or the interval of width `r` centred on `s`.
    pub window: ModelWindow,
    pub max_training_distance: f64,
    pub min_bin_samples: usize,
    pub max_pairs_per_track: usize,
}

impl Default for ModelConfig {
    fn default() -> Self {
        ModelConfig {
            bin_size: 0.2,
            window: ModelWindow::Fixed,
            max_training_distance: 100.0,
            min_bin_samples: 20,
            max_pairs_per_track: 2_000_000,
        }
    }
}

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

impl LoopMethod {
    /// As the config spells it.
    pub fn name(self) -> &'static str {
        match self {
            LoopMethod::Paper => "paper",
            LoopMethod::Consensus => "consensus",
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopConfig {
    /// `None`: the start protocol's default.
    pub method: Option<LoopMethod>,
    pub similarity_threshold: f64,
    pub max_distance: f64,
    pub max_heading_difference: f64,
    pub min_travel_same_track: f64,
    pub orientation_variance: f64,
    pub link_tracks: bool,
    pub max_per_node: usize,
    /// Beyond the paper: the information the loops of one pair of tracks carry together, in loops;
    /// `None`: the protocol's default.
    pub pair_cap: Option<f64>,
    /// The consensus method's gate on the anchored dead reckoning, m.
    pub gate: f64,
    /// The consensus method sums each fingerprint with this many scans either side in its walk.
    pub smoothing: usize,
    /// The consensus method's candidates are at least this similar.
    pub min_similarity: f64,
    /// A walk pair's candidates agree when their offsets lie within this of each other, m.
    pub consensus_radius: f64,
    /// A walk pair is kept when its agreeing candidates hold this many distinct nodes of each walk.
    pub min_inlier_nodes: usize,
    /// The consensus method's loops take this times var(d|s) as their position variance.
    pub variance_scale: f64,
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
            similarity_threshold: 0.7,
            max_distance: 50.0,
            max_heading_difference: 0.3,
            min_travel_same_track: 10.0,
            orientation_variance: 1000.0,
            link_tracks: true,
            max_per_node: 3,
            pair_cap: None,
            gate: 5.0,
            smoothing: 1,
            min_similarity: 0.5,
            consensus_radius: 4.0,
            min_inlier_nodes: 2,
            variance_scale: 0.1,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TurningConfig {
    pub enabled: bool,
    pub window: usize,
    pub angle_threshold: f64,
    pub fitness_threshold: f64,
    pub xy_variance: f64,
    pub near_turn: usize,
}

impl Default for TurningConfig {
    fn default() -> Self {
        TurningConfig {
            enabled: true,
            window: 40,
            angle_threshold: std::f64::consts::FRAC_PI_3,
            fitness_threshold: 0.5,
            xy_variance: 5.0,
            near_turn: 2,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverConfig {
    pub backend: String,
    pub max_iterations: usize,
    /// How each step is chosen: the backend's default (dogleg), or lm, or gn (rust only).
    pub minimizer: Minimizer,
    /// Where the solve starts: auto (LAGO unless a robust loss is set), lago or odometry.
    pub init: InitialGuess,
    pub threads: usize,
    /// Fill-reducing ordering of the sparse Cholesky (beyond the paper: a crowd needs nested dissection).
    pub ordering: FillOrdering,
    /// Robust loss on loop and track-link edges (beyond the paper, which adds no consistency check).
    pub loop_loss: Option<RobustLoss>,
    /// Edge kinds whose variances are estimated from the data (variance components; beyond the paper).
    pub estimate_variances: Vec<EdgeGroup>,
    /// Each pose's marginal covariance at the solution (beyond the paper), written beside the estimate.
    pub marginals: bool,
}

impl Default for SolverConfig {
    fn default() -> Self {
        SolverConfig {
            backend: if cfg!(feature = "ceres") {
                "ceres".into()
            } else {
                "rust".into()
            },
            max_iterations: 100,
            minimizer: SolverOptions::default().minimizer,
            init: SolverOptions::default().init,
            threads: 1,
            ordering: FillOrdering::Auto,
            loop_loss: None,
            estimate_variances: Vec::new(),
            marginals: false,
        }
    }
}

/// Where the tracks start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StartProtocol {
    /// By the dataset (`StartProtocol::resolve`): `common` when its users start together (the paper's
    /// experiment, rfslam datasets), else `anchored` when at least half the walks have a ground-truth
    /// waypoint (the others localised on their map, `start.unanchored`), else `unknown`.
    Auto,
    /// The paper: every user starts at the same place; the first nodes are joined by track links.
    Common,
    /// Each track's first node gets a position prior from the user's first ground-truth waypoint,
    /// carried to the node's time by the track's own odometry (heading from the compass); no other
    /// ground truth is used.
    Anchored,
    /// No ground truth at all: walks are placed relative to each other from WiFi (`[placement]`), those
    /// that cannot be linked are reported as unplaced.
    Unknown,
}

impl StartProtocol {
    pub fn name(self) -> &'static str {
        match self {
            StartProtocol::Auto => "auto",
            StartProtocol::Common => "common",
            StartProtocol::Anchored => "anchored",
            StartProtocol::Unknown => "unknown",
        }
    }
}

/// Placing walks with unknown starts (`start.protocol = "unknown"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlacementConfig {
    pub similarity_threshold: f64,
    pub max_per_node: usize,
    pub consensus_radius: f64,
    pub min_inliers: usize,
    pub min_inlier_fraction: f64,
    pub robust_scale: f64,
    pub reject_residual: f64,
    pub iterations: usize,
    pub link_xy_variance: f64,
    pub loop_loss: RobustLoss,
}

impl Default for PlacementConfig {
    fn default() -> Self {
        PlacementConfig {
            similarity_threshold: 0.8,
            max_per_node: 5,
            consensus_radius: 3.0,
            min_inliers: 3,
            min_inlier_fraction: 0.0,
            robust_scale: 3.0,
            reject_residual: 8.0,
            iterations: 50,
            link_xy_variance: 4.0,
            loop_loss: RobustLoss::Cauchy(1.0),
        }
    }
}

/// What an anchored run does with a walk that has no waypoint to anchor it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unanchored {
    /// Place it on the radio map of the anchored walks after their solve, as `rfslam localize` does; it
    /// stays out of the graph and the radio map.
    Localize,
    /// Leave it out, with a warning.
    LeaveOut,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    pub protocol: StartProtocol,
    /// Under `anchored`: what happens to walks with no waypoint.
    pub unanchored: Unanchored,
    pub anchor_xy_variance: f64,
    /// The compass at a walk's first node: 0.04 rad^2 (12 degrees), from the ILC phones' measured
    /// median deviation of ~8 degrees from the walking direction.
    pub anchor_heading_variance: f64,
}

impl Default for StartConfig {
    fn default() -> Self {
        StartConfig {
            protocol: StartProtocol::Auto,
            unanchored: Unanchored::Localize,
            anchor_xy_variance: 1.0,
            anchor_heading_variance: 0.04,
        }
    }
}
