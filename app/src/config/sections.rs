//! The configuration's sections for the paper's stages: fingerprints, the variance model, turning
//! matching, the solver and the start protocol (with placement under unknown starts); loops have
//! their own file (`loops.rs`). Each default is the
//! paper's value, or for keys the paper does not have, the one measured best (`docs/RESULTS.md`).
use crate::config::edge_groups::EdgeGroup;
use documented::DocumentedFields;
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

/// The `[fingerprint]` section: the RSS threshold theta_r and how RSS enters the cosine similarity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct FingerprintConfig {
    /// theta_r: readings weaker than this are dropped, dBm (paper: -70).
    pub rss_threshold: Option<f64>,
    /// How RSS enters the cosine similarity: raw (paper, dBm as is) or offset (rss - offset_floor).
    pub weighting: Option<RssWeighting>,
    /// The floor subtracted under `offset` weighting, dBm.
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

/// The `[model]` section: the variance model var(d|s) learned by binning.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// r: width of the similarity bins of var(d|s) (paper: 0.2).
    pub bin_size: f64,
    /// Fixed: bins [k r, (k+1) r); centered: the samples within r/2 of s (the paper's "interval r
    /// around s"), tabulated every 0.01.
    pub window: ModelWindow,
    /// Training pairs travel less than this along one track, m (paper: 100).
    pub max_training_distance: f64,
    /// A bin with fewer samples borrows the variance of its nearest well-filled bin towards lower
    /// similarity.
    pub min_bin_samples: usize,
    /// Training pairs per track at most (evenly thinned beyond).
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

/// The `[turning]` section: turning detection and ICP matching (the paper's W, theta_t, theta_f).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct TurningConfig {
    /// Look for turning-based loops.
    pub enabled: bool,
    /// W: poses per turning window (paper: 40).
    pub window: usize,
    /// Heading change that makes a turn, rad (paper: pi/3).
    pub angle_threshold: f64,
    /// theta_f: ICP fitness below this makes a turning loop, m^2 (paper: 0.5).
    pub fitness_threshold: f64,
    /// Position variance of turning loops, m^2 (paper: 5.0); a loop the model already gives less
    /// keeps its own.
    pub xy_variance: f64,
    /// A candidate pose within this many poses of a detected turn is at that turn.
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

/// The `[solver]` section: the pose-graph solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct SolverConfig {
    /// Ceres or rust.
    pub backend: String,
    /// Minimiser iterations at most.
    pub max_iterations: usize,
    /// Dogleg (Powell's, Ceres's DOGLEG), lm (Levenberg-Marquardt, Ceres's default) or gn
    /// (Gauss-Newton with a line search; rust backend only); docs/SOLVER.md.
    pub minimizer: Minimizer,
    /// Initial guess: auto (LAGO, unless a robust loss is set or the odometry is better), lago, or
    /// odometry (the composed odometry, as Ceres starts).
    pub init: InitialGuess,
    /// Solver threads.
    pub threads: usize,
    /// Sparse Cholesky ordering: auto (nested_dissection when its factor has under 0.6 of amd's
    /// nonzeros), amd (Ceres's default), nested_dissection (METIS; crowds).
    pub ordering: FillOrdering,
    /// Robust loss on loop edges, e.g. {loss = "huber", scale = 1.0}, or {loss = "none"}.
    pub loop_loss: Option<RobustLoss>,
    /// Edge kinds whose variances are estimated from the solved graph (variance components,
    /// Foerstner), e.g. ["odometry", "fingerprint_loop", "turning_loop"]: odometry and prior scale
    /// position and heading, loops and links position; empty: the noise models as given (paper).
    pub estimate_variances: Vec<EdgeGroup>,
    /// Compute each pose's marginal covariance at the solution (the diagonal blocks of (J^T J)^-1,
    /// robust losses applied, as ceres::Covariance; beyond the paper): trajectories/*.csv and the
    /// radio map get cov_xx, cov_xy, cov_yy (m^2).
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
    /// the pairs cannot link are localised on the placed walks' map when sure, the rest reported as
    /// unplaced.
    Unknown,
    /// A few walks anchored at their first waypoint (`start.seed_walks`, or a `start.seed_fraction`
    /// of them drawn), the others localised on the map as it grows, the most confident first, each
    /// joining the map anchored where it was placed (beyond the paper).
    Seeded,
}

/// Placing walks with unknown starts (`start.protocol = "unknown"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct PlacementConfig {
    /// Unknown starts: fingerprint pairs of two walks at least this similar give translation
    /// hypotheses (no odometric gating).
    pub similarity_threshold: f64,
    /// Unknown starts: hypotheses per fingerprint at most (its most similar matches).
    pub max_per_node: usize,
    /// Unknown starts: hypotheses of a pair of walks within this of each other agree, m.
    pub consensus_radius: f64,
    /// Unknown starts: agreeing hypotheses a pair of walks needs for an offset.
    pub min_inliers: usize,
    /// Unknown starts: and the share of the pair's hypotheses they must be.
    pub min_inlier_fraction: f64,
    /// Unknown starts: Cauchy scale of the synchronisation of pair offsets into walk translations,
    /// m.
    pub robust_scale: f64,
    /// Unknown starts: pair offsets farther than this from the synchronised translations are
    /// dropped, m.
    pub reject_residual: f64,
    /// Unknown starts: reweighting iterations of the synchronisation at most.
    pub iterations: usize,
    /// Unknown starts: position variance of the edge joining the first nodes of two placed walks,
    /// m^2.
    pub link_xy_variance: f64,
    /// Walks without a common start (start.protocol anchored or unknown): robust loss on loop and
    /// link edges (unless solver.loop_loss is set); {loss = "none"} for plain least squares.
    pub loop_loss: RobustLoss,
    /// Unknown starts: a walk the pair offsets leave out is localised on the placed walks' solved map
    /// (as `rfslam localize` places a walk) and placed there, beside the graph, when its margin is at
    /// least this and localize_matched of its nodes matched; inf: none is.
    pub localize_margin: f64,
    /// Unknown starts: the least share of such a walk's nodes matched near where it fits best (a walk
    /// that only begins on the map so far can join it and extend it).
    pub localize_matched: f64,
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
            localize_margin: 30.0,
            localize_matched: 0.6,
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

/// The `[start]` section: the start protocol and its anchors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct StartConfig {
    /// Auto (default: common for datasets whose users start together, as rfslam datasets do; for
    /// walks that start apart, as ILC floors' and `rfslam simulate --start-anywhere`'s, anchored
    /// when at least half the walks have a waypoint (the others are localised on their map, see
    /// start.unanchored), else unknown), common (the paper: all users start at one place, first
    /// nodes linked), anchored (each track's first node gets a prior at its first ground-truth
    /// waypoint), unknown (no ground truth: walks placed from WiFi, see [placement]) or seeded (a
    /// few walks anchored, the others placed onto the map as it grows, see start.seed_fraction).
    pub protocol: StartProtocol,
    /// Anchored starts: what becomes of a walk with no ground-truth waypoint: localize (placed on
    /// the anchored walks' radio map after their solve, as `rfslam localize` places a walk; written
    /// beside them, not part of the graph or the radio map) or leave_out.
    pub unanchored: Unanchored,
    /// Position variance of an anchor prior, m^2.
    pub anchor_xy_variance: f64,
    /// Heading variance of an anchor prior (the compass: 0.04 is 12 degrees, from a phone compass's
    /// median deviation of ~8 degrees from the walking direction), rad^2; under `unknown`, of the
    /// compass prior on each walk's first node.
    pub anchor_heading_variance: f64,
    /// Common start: the variance of two users' relative heading at the start as their odometry
    /// gives it when either is a step counter's (or [frames] turns VIO frames), rad^2 (0.08: two
    /// compasses' 0.04; beyond the paper). A user whose heading relative to the others the loops do
    /// not observe (they all lie in one place) is held there by its track link, instead of by the
    /// loops' zero headings, which only say their heading is unknown.
    pub link_heading_variance: f64,
    /// Common start: the same for two VIO tracks in one frame, rad^2 (0.002: 2.6 degrees; beyond the
    /// paper). Tighter than loops spread over a floor, so every such link holds it.
    pub link_heading_variance_vio: f64,
    /// Common start: position variance of the track links, m^2 (beyond the paper: 1, the users
    /// start within about a metre of each other), or "model": var(d|s) of the two first
    /// fingerprints' similarity (the paper, which lets a cluster of loops elsewhere slide a start).
    pub link_xy_variance: LinkXyVariance,
    /// Seeded starts: the walks anchored at their first waypoint, by name; empty: a
    /// start.seed_fraction of the walks with a waypoint, drawn.
    pub seed_walks: Vec<String>,
    /// Seeded starts: the share of the walks with a waypoint that are anchored when start.seed_walks
    /// is empty (at least one), drawn reproducibly with start.seed_draw.
    pub seed_fraction: f64,
    /// Seeded starts: the seed of that draw.
    pub seed_draw: u64,
    /// Seeded starts: a walk joins the map when its localisation's margin (the log-likelihood over
    /// the best fit 6 m or more away) is at least this; each round adds the most confident, at most
    /// as many as the map holds.
    pub grow_margin: f64,
    /// Seeded starts: and when at least this share of its nodes matched the map near where it was
    /// placed (a walk mostly off the map so far fits it anywhere).
    pub grow_matched: f64,
    /// Seeded starts with a floor plan: and when at least this share of its placed nodes lie in the
    /// plan's walkable area (a placement through walls is not confident).
    pub grow_inside: f64,
    /// Seeded starts: rounds of placing and solving at most; the walks still unplaced are localised
    /// on the last map and reported as unplaced.
    pub grow_rounds: usize,
    /// Seeded starts: position variance of the anchor of a walk placed onto the map, m^2 (its
    /// placement's error, about 3 m at the median on ILC's floors); unknown starts: of a localised
    /// walk's nodes in the map the next walks are localised on, and in the radio map written with
    /// solver.marginals.
    pub placed_xy_variance: f64,
}

impl Default for StartConfig {
    fn default() -> Self {
        StartConfig {
            protocol: StartProtocol::Auto,
            unanchored: Unanchored::Localize,
            anchor_xy_variance: 1.0,
            anchor_heading_variance: 0.04,
            link_heading_variance: 0.08,
            link_heading_variance_vio: 0.002,
            link_xy_variance: LinkXyVariance::Fixed(1.0),
            seed_walks: Vec::new(),
            seed_fraction: 0.1,
            seed_draw: 1,
            grow_margin: 5.0,
            grow_matched: 0.95,
            grow_inside: 0.9,
            grow_rounds: 8,
            placed_xy_variance: 9.0,
        }
    }
}

/// The common start's track-link position variance (`start.link_xy_variance`): a number (m^2) or
/// "model".
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LinkXyVariance {
    /// This variance, m^2.
    Fixed(f64),
    /// var(d|s) of the two first fingerprints' similarity (the paper).
    Model,
}

impl Serialize for LinkXyVariance {
    fn serialize<S: serde::Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            LinkXyVariance::Fixed(v) => s.serialize_f64(*v),
            LinkXyVariance::Model => s.serialize_str("model"),
        }
    }
}

impl<'de> Deserialize<'de> for LinkXyVariance {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl serde::de::Visitor<'_> for Visitor {
            type Value = LinkXyVariance;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a variance in m^2 or \"model\"")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> std::result::Result<Self::Value, E> {
                Ok(LinkXyVariance::Fixed(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> std::result::Result<Self::Value, E> {
                Ok(LinkXyVariance::Fixed(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> std::result::Result<Self::Value, E> {
                Ok(LinkXyVariance::Fixed(v as f64))
            }
            fn visit_str<E: serde::de::Error>(
                self,
                v: &str,
            ) -> std::result::Result<Self::Value, E> {
                match v {
                    "model" => Ok(LinkXyVariance::Model),
                    _ => Err(E::invalid_value(serde::de::Unexpected::Str(v), &self)),
                }
            }
        }
        d.deserialize_any(Visitor)
    }
}

impl StartConfig {
    /// Common start: the relative heading variance of a track link and its key, given whether both
    /// tracks are VIO tracks in one frame.
    pub fn link_heading_variance(&self, one_vio_frame: bool) -> (f64, &'static str) {
        match one_vio_frame {
            true => (self.link_heading_variance_vio, "link_heading_variance_vio"),
            false => (self.link_heading_variance, "link_heading_variance"),
        }
    }
}

rfslam_graph::names!(RssWeighting, "RSS weighting" { Raw => "raw", Offset => "offset" });
crate::value_enum!(RssWeighting);
rfslam_graph::names!(ModelWindow, "model window" { Fixed => "fixed", Centered => "centered" });
crate::value_enum!(ModelWindow);
rfslam_graph::names!(StartProtocol, "start protocol" { Auto => "auto", Common => "common", Anchored => "anchored", Unknown => "unknown", Seeded => "seeded" });
crate::value_enum!(StartProtocol);
rfslam_graph::names!(Unanchored, "unanchored policy" { Localize => "localize", LeaveOut => "leave_out" });
crate::value_enum!(Unanchored);
