//! Every parameter of the pipeline in one place, with the paper's values as defaults (its Table of
//! parameters: `theta_s`, `theta_r`, `r`, `w`, `theta_f`) and what each means. Read from TOML
//! (`--config rfslam.toml`), where an unknown key is an error; `rfslam config --print` shows the defaults.
use crate::edges::EdgeGroup;
use crate::error::{Error, Result};
use crate::motion::{MotionNoise, StepLength};
use rfslam_graph::optimizers::FillOrdering;
use rfslam_graph::robust::RobustLoss;
use serde::{Deserialize, Serialize};
use std::path::Path;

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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopConfig {
    pub similarity_threshold: f64,
    pub max_distance: f64,
    pub max_heading_difference: f64,
    pub min_travel_same_track: f64,
    pub orientation_variance: f64,
    pub link_tracks: bool,
    pub max_per_node: usize,
    /// Beyond the paper: the information the loops of one pair of tracks carry together, in loops;
    /// `None`: the protocol's default (`Config::pair_cap`).
    pub pair_cap: Option<f64>,
}

impl Default for LoopConfig {
    fn default() -> Self {
        LoopConfig {
            similarity_threshold: 0.7,
            max_distance: 50.0,
            max_heading_difference: 0.3,
            min_travel_same_track: 10.0,
            orientation_variance: 1000.0,
            link_tracks: true,
            max_per_node: 3,
            pair_cap: None,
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

/// Which motion source a user's track is built from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionSource {
    /// Tango-style odometry when the user has it, else the step counter.
    Auto,
    Tango,
    Step,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    pub source: MotionSource,
    pub step_length: StepLength,
    pub tango_noise: MotionNoise,
    pub pdr_noise: MotionNoise,
    /// Estimate one odometry scale per track with the poses (beyond the paper).
    pub estimate_scale: bool,
    /// Standard deviation of the scale prior around 1.
    pub scale_sigma: f64,
    /// Snap step-counter headings to the floor's walking directions, learned from all walks' steps
    /// (`crate::motion::axes`; beyond the paper). `None`: the start protocol's default.
    pub building_axes: Option<bool>,
    pub axis_gate: f64,
    pub axis_min_strength: f64,
}

impl MotionConfig {
    /// `building_axes`, else off (as read alone; `Config::for_protocol` gives the protocol's default).
    pub fn snaps_to_axes(&self) -> bool {
        self.building_axes.unwrap_or(false)
    }
}

impl Default for MotionConfig {
    fn default() -> Self {
        MotionConfig {
            source: MotionSource::Auto,
            step_length: StepLength::default(),
            tango_noise: MotionNoise::TANGO,
            pdr_noise: MotionNoise::PDR,
            estimate_scale: false,
            scale_sigma: 0.05,
            building_axes: None,
            axis_gate: 0.35,
            axis_min_strength: 0.3,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverConfig {
    pub backend: String,
    pub max_iterations: usize,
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

    /// The protocol to run `ds` with: `Auto` resolved by the dataset, the others as they are; with why,
    /// when it was resolved.
    pub fn resolve(self, ds: &crate::dataset::Dataset) -> (StartProtocol, Option<&'static str>) {
        if self != StartProtocol::Auto {
            return (self, None);
        }
        if !ds.walks_start_apart {
            return (
                StartProtocol::Common,
                Some("the users start together, as in the paper"),
            );
        }
        // Placing a walk on a map of anchored walks beats placing walks on each other from WiFi alone
        // (ILC F4: leave-one-out median 3.4 m, against 8 of 108 walks placed under `unknown`), as long
        // as the anchored walks are enough to make a map.
        let anchored = ds
            .users
            .iter()
            .filter(|u| !u.ground_truth.is_empty())
            .count();
        if anchored == ds.users.len() {
            (
                StartProtocol::Anchored,
                Some("the walks start apart and each has a ground-truth waypoint to start at"),
            )
        } else if anchored > 0 && 2 * anchored >= ds.users.len() {
            (
                StartProtocol::Anchored,
                Some("the walks start apart and at least half have a ground-truth waypoint to start at; see start.unanchored for the others"),
            )
        } else {
            (
                StartProtocol::Unknown,
                Some("the walks start apart and fewer than half have a ground-truth waypoint"),
            )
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

/// Walk chains (beyond the paper, `src/chain.rs`): which of one phone's consecutive walks are linked,
/// and how loosely. Defaults: on under anchored starts, off otherwise; a pause of 30 s at most; a
/// standard deviation of 1 m plus 0.5 m per second of pause.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ChainConfig {
    /// `None`: the start protocol's default (`Config::for_protocol`).
    pub enabled: Option<bool>,
    /// The longest pause (last node of one walk to the first node of the next), s.
    pub max_gap: f64,
    /// Standard deviation of the link's position at no pause, m.
    pub sigma: f64,
    /// And its growth per second of pause, m/s.
    pub speed: f64,
}

impl ChainConfig {
    /// `enabled`, else off (as read alone; `Config::for_protocol` gives the protocol's default).
    pub fn is_enabled(&self) -> bool {
        self.enabled.unwrap_or(false)
    }
}

impl Default for ChainConfig {
    fn default() -> Self {
        ChainConfig {
            enabled: None,
            max_gap: 30.0,
            sigma: 1.0,
            speed: 0.5,
        }
    }
}

/// Frame alignment under the common start (beyond the paper, `src/frames.rs`): which WiFi matches vote
/// for the yaw between two Tango-style tracks' frames, and how many distinct nodes must agree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FramesConfig {
    pub enabled: bool,
    /// A match votes when it is at least this similar (the paper's theta_s).
    pub min_similarity: f64,
    /// The most similar nodes of other tracks each node takes.
    pub matches: usize,
    /// Both nodes at least this far from their track's start, m (nearer, a position error is a large angle).
    pub min_distance: f64,
    /// A pair of tracks joins when this many distinct nodes of each agree.
    pub min_support: usize,
}

impl Default for FramesConfig {
    fn default() -> Self {
        FramesConfig {
            enabled: false,
            min_similarity: 0.7,
            matches: 5,
            min_distance: 10.0,
            min_support: 5,
        }
    }
}

/// The walk refit after the solve (beyond the paper, `src/refit.rs`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefitConfig {
    /// `None`: the start protocol's default (`Config::for_protocol`).
    pub enabled: Option<bool>,
    pub matches: usize,
    pub min_similarity: f64,
    pub kernel_sigma: f64,
    pub similarity_power: f64,
    pub rotation_sigma: f64,
    pub scale_sigma: f64,
    pub translation_sigma: f64,
    pub damping: f64,
    /// Keep the walks' common scale the dead reckoning's: the fitted scales are divided by their
    /// median, so the refit corrects each walk's step length relative to the others only.
    pub keep_common_scale: bool,
    /// Weigh each match by how sure the solve was of the matched node (`solver.marginals`): the kernel
    /// convolved with its position covariance.
    pub map_uncertainty: bool,
}

impl RefitConfig {
    /// `enabled`, else off (as read alone; `Config::for_protocol` gives the protocol's default).
    pub fn is_enabled(&self) -> bool {
        self.enabled.unwrap_or(false)
    }
}

impl Default for RefitConfig {
    fn default() -> Self {
        RefitConfig {
            enabled: None,
            matches: 30,
            min_similarity: 0.5,
            kernel_sigma: 1.5,
            similarity_power: 8.0,
            rotation_sigma: 0.2,
            scale_sigma: 0.1,
            translation_sigma: 1.0,
            damping: 0.5,
            keep_common_scale: true,
            map_uncertainty: false,
        }
    }
}

/// Placing a walk on a radio map (`src/localize/`): `rfslam localize`, its leave-one-out, and walks with
/// no waypoint under anchored starts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LocalizeConfig {
    /// Map fingerprints considered per node: its most similar ones.
    pub matches: usize,
    /// Matches below this similarity are ignored.
    pub similarity_threshold: f64,
    /// The kernel a match supports a position with: a map fingerprint of similarity `s` at distance `d`
    /// counts `s^similarity_power * exp(-d^2 / (2 kernel_sigma^2))`. A high power lets the best matches
    /// speak; a narrow kernel asks them to agree on one place.
    pub kernel_sigma: f64,
    pub similarity_power: f64,
    /// The walk's rotation about its centroid is searched within +-`max_rotation` in steps of
    /// `rotation_step`, rad: the compass is biased by a few degrees per walk.
    pub max_rotation: f64,
    pub rotation_step: f64,
    /// Position variance of a node's prior (its matches near the fitted walk), m^2.
    pub fix_variance: f64,
    /// Cauchy scale on the position priors (whitened).
    pub prior_loss: f64,
    /// Heading variance of the compass prior, rad^2.
    pub heading_variance: f64,
    /// At most this many rounds of taking the priors again around the solved walk.
    pub rounds: usize,
    /// When the map carries its positions' covariances (`solver.marginals`): a match's kernel is
    /// widened by its map position's covariance and lowered by as much (the kernel convolved with that
    /// Gaussian), so that map fingerprints the solve was unsure of count less. Beyond the paper.
    pub map_uncertainty: bool,
    /// Weight of the similarity field in the walk's fit (0: off). The field scores a placed node by how
    /// alike its fingerprint is to every map fingerprint around that place (a Gaussian of
    /// `field_sigma`), against how alike it is to the map on average, so a place whose fingerprints
    /// differ from the walk's counts against it: the matches alone say only where the walk could be.
    /// Beyond the paper.
    pub field_weight: f64,
    /// The field's spatial kernel, m: wide, since an estimated map is itself metres off.
    pub field_sigma: f64,
}

impl Default for LocalizeConfig {
    fn default() -> Self {
        LocalizeConfig {
            matches: 30,
            similarity_threshold: 0.0,
            kernel_sigma: 1.5,
            similarity_power: 8.0,
            max_rotation: 0.3,
            rotation_step: 0.05,
            fix_variance: 4.0,
            prior_loss: 1.0,
            heading_variance: 0.1,
            rounds: 5,
            map_uncertainty: false,
            field_weight: 3.0,
            field_sigma: 3.5,
        }
    }
}

/// The whole pipeline's parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub fingerprint: FingerprintConfig,
    pub model: ModelConfig,
    pub loops: LoopConfig,
    pub turning: TurningConfig,
    pub motion: MotionConfig,
    pub solver: SolverConfig,
    pub start: StartConfig,
    pub placement: PlacementConfig,
    pub refit: RefitConfig,
    pub chain: ChainConfig,
    pub frames: FramesConfig,
    pub localize: LocalizeConfig,
}

/// What each key means, printed beside its default.
pub const DOCS: &[(&str, &str)] = &[
    ("fingerprint.rss_threshold", "theta_r: readings weaker than this are dropped, dBm (paper: -70); absent: the start protocol's default (start.protocol = anchored: -80; common and unknown: -70, the paper's)"),
    ("fingerprint.weighting", "how RSS enters the cosine similarity: raw (paper, dBm as is) or offset (rss - offset_floor); absent: the start protocol's default (start.protocol = anchored: offset; common and unknown: raw, the paper's)"),
    ("fingerprint.offset_floor", "the floor subtracted under `offset` weighting, dBm"),
    ("model.bin_size", "r: width of the similarity bins of var(d|s) (paper: 0.2)"),
    ("model.window", "fixed: bins [k r, (k+1) r); centered: the samples within r/2 of s (the paper's \"interval r around s\"), tabulated every 0.01"),
    ("model.max_training_distance", "training pairs travel less than this along one track, m (paper: 100)"),
    ("model.min_bin_samples", "a bin with fewer samples borrows the variance of its nearest well-filled bin towards lower similarity"),
    ("model.max_pairs_per_track", "training pairs per track at most (evenly thinned beyond)"),
    ("loops.similarity_threshold", "theta_s: a pair at least this similar is a loop candidate (paper: 0.7)"),
    ("loops.max_distance", "candidates are at most this far apart in odometry, m (paper: 50)"),
    ("loops.max_heading_difference", "candidates differ by at most this in heading, rad (paper: 0.3)"),
    ("loops.min_travel_same_track", "pairs of one track must be at least this far apart along it, m (beyond the paper: nearer pairs are odometry's job)"),
    ("loops.orientation_variance", "heading variance of loop and link edges, rad^2 (paper: 1000, i.e. unknown)"),
    ("loops.link_tracks", "join the first nodes of all tracks (the paper's common start)"),
    ("loops.max_per_node", "keep each fingerprint's most similar candidates only, at most this many (beyond the paper: a crowd revisiting one place would otherwise add loops quadratically); 0: no limit"),
    ("loops.pair_cap", "the loops joining one pair of tracks carry together at most the information of this many loops: with n > pair_cap loops each variance is multiplied by n / pair_cap (beyond the paper: two short crowdsourced walks through one place give many near-identical matches whose errors are one error, not n); absent: 1 under start.protocol = anchored, no limit under common (paper) and unknown"),
    ("turning.enabled", "look for turning-based loops"),
    ("turning.window", "w: poses per turning window (paper: 40)"),
    ("turning.angle_threshold", "heading change that makes a turn, rad (paper: pi/3)"),
    ("turning.fitness_threshold", "theta_f: ICP fitness below this makes a turning loop, m^2 (paper: 0.5)"),
    ("turning.xy_variance", "position variance of turning loops, m^2 (paper: 5.0); a loop the model already gives less keeps its own"),
    ("turning.near_turn", "a candidate pose within this many poses of a detected turn is at that turn"),
    ("motion.source", "auto (tango when the user has odometry.csv, else step), tango or step"),
    ("motion.step_length", "step-counter step length: {model = \"fixed\", metres = 0.7} (paper) or {model = \"weinberg\", k, min, max}"),
    ("motion.tango_noise", "odometry noise of Tango-style tracks: sigma_xy0 + sigma_xy_per_m * sqrt(d), ... (see src/motion/noise.rs)"),
    ("motion.pdr_noise", "odometry noise of step-counter tracks"),
    ("motion.estimate_scale", "estimate one odometry scale per track with the poses (beyond the paper: a step length or VIO scale error stretches a whole track, which odometry edges cannot express)"),
    ("motion.scale_sigma", "standard deviation of the per-track scale's prior around 1 (0.05: good to about 5 %)"),
    ("motion.building_axes", "step-counter PDR: learn the floor's four walking directions from all walks' steps and snap compass headings near one onto it (beyond the paper: removes the compass's bias and local disturbance along corridors; no map used); absent: the start protocol's default (start.protocol = anchored: true; common and unknown: false)"),
    ("motion.axis_gate", "building axes: a heading within this of a walking direction is snapped to it, rad (0.35: 20 degrees)"),
    ("motion.axis_min_strength", "building axes: below this strength (the mean of exp(4i heading) over the steps, 1 for a perfectly rectilinear floor) headings are left as measured"),
    ("solver.backend", "ceres or rust"),
    ("start.protocol", "auto (default: common for datasets whose users start together, as rfslam datasets do; for walks that start apart, as ILC floors' and `rfslam simulate --start-anywhere`'s, anchored when at least half the walks have a waypoint (the others are localised on their map, see start.unanchored), else unknown), common (the paper: all users start at one place, first nodes linked), anchored (each track's first node gets a prior at its first ground-truth waypoint) or unknown (no ground truth: walks placed from WiFi, see [placement])"),
    ("start.unanchored", "anchored starts: what becomes of a walk with no ground-truth waypoint: localize (placed on the anchored walks' radio map after their solve, as `rfslam localize` places a walk; written beside them, not part of the graph or the radio map) or leave_out"),
    ("start.anchor_xy_variance", "position variance of an anchor prior, m^2"),
    ("start.anchor_heading_variance", "heading variance of an anchor prior (the compass: 0.04 is 12 degrees, from a phone compass's median deviation of ~8 degrees from the walking direction), rad^2; under `unknown`, of the compass prior on each walk's first node"),
    ("placement.similarity_threshold", "unknown starts: fingerprint pairs of two walks at least this similar give translation hypotheses (no odometric gating)"),
    ("placement.max_per_node", "unknown starts: hypotheses per fingerprint at most (its most similar matches)"),
    ("placement.consensus_radius", "unknown starts: hypotheses of a pair of walks within this of each other agree, m"),
    ("placement.min_inliers", "unknown starts: agreeing hypotheses a pair of walks needs for an offset"),
    ("placement.min_inlier_fraction", "unknown starts: and the share of the pair's hypotheses they must be"),
    ("placement.robust_scale", "unknown starts: Cauchy scale of the synchronisation of pair offsets into walk translations, m"),
    ("placement.reject_residual", "unknown starts: pair offsets farther than this from the synchronised translations are dropped, m"),
    ("placement.iterations", "unknown starts: reweighting iterations of the synchronisation at most"),
    ("placement.link_xy_variance", "unknown starts: position variance of the edge joining the first nodes of two placed walks, m^2"),
    ("placement.loop_loss", "walks without a common start (start.protocol anchored or unknown): robust loss on loop and link edges (unless solver.loop_loss is set); {loss = \"none\"} for plain least squares"),
    ("refit.enabled", "after the solve, move each walk as a whole (rotation and scale about its first node, a small translation) to where its fingerprints agree best with every other walk's (beyond the paper: corrects a short walk's compass bias and step length from all its matches at once; for crowdsourced walks, see docs/MOTION.md); absent: the start protocol's default (start.protocol = anchored: true; common and unknown: false)"),
    ("refit.matches", "refit: most similar nodes of other walks per node"),
    ("refit.min_similarity", "refit: matches below this similarity are ignored"),
    ("refit.kernel_sigma", "refit: a match of similarity s at distance d supports a place by s^similarity_power * exp(-d^2 / (2 kernel_sigma^2)), m"),
    ("refit.similarity_power", "refit: see kernel_sigma"),
    ("refit.rotation_sigma", "refit: prior standard deviation of a walk's rotation, rad"),
    ("refit.scale_sigma", "refit: prior standard deviation of a walk's scale around 1"),
    ("refit.translation_sigma", "refit: prior standard deviation of a walk's translation, m"),
    ("refit.damping", "refit: each walk moves (1 - damping) of its fitted move (0.5: two walks that disagree meet half way instead of swapping)"),
    ("refit.map_uncertainty", "refit: each match's kernel convolved with the matched node's position covariance, so nodes the solve was unsure of count less; needs solver.marginals = true (beyond the paper; docs/MOTION.md)"),
    ("refit.keep_common_scale", "refit: divide the fitted scales by their median, so the walks' common scale stays the dead reckoning's (nothing in the fit observes it, and on real floors the kernel fit shrinks walks by 1-4 % at the median, docs/MOTION.md)"),
    ("chain.enabled", "anchored starts: link each phone's walks recorded back to back, the end of one to the start of the next (beyond the paper: pins a walk's turn and stretch about its anchor; walks need their phone, from ILC headers or user.toml; a phone whose walks overlap in time is not chained; the links take no robust loss: they come from clocks, not WiFi); absent: the start protocol's default (start.protocol = anchored: true; common and unknown: false)"),
    ("chain.max_gap", "chain: walks at most this long apart (last node to first node) are linked, s"),
    ("chain.sigma", "chain: standard deviation of a link's position at no pause, m"),
    ("frames.enabled", "common start: turn each Tango-style track's frame about its start so its WiFi matches agree with the other tracks' (beyond the paper: a VIO session starts in a yaw of its own, which the loop gates cannot bridge; step-counter tracks share the compass's north and hold it)"),
    ("frames.min_similarity", "frames: a match votes for the yaw between two frames when at least this similar"),
    ("frames.matches", "frames: the most similar nodes of other tracks each node takes"),
    ("frames.min_distance", "frames: both nodes of a vote at least this far from their track's start, m"),
    ("frames.min_support", "frames: two tracks' yaw is used when this many distinct nodes of each agree on it"),
    ("chain.speed", "chain: and its growth per second of pause (the walker may have moved), m/s"),
    ("localize.matches", "localisation: the most similar map fingerprints each node of the walk takes"),
    ("localize.similarity_threshold", "localisation: map fingerprints less similar than this are ignored"),
    ("localize.kernel_sigma", "localisation: a map fingerprint of similarity s at distance d supports a place by s^similarity_power * exp(-d^2 / (2 kernel_sigma^2)), m (a narrow kernel asks the matches to agree on one place)"),
    ("localize.similarity_power", "localisation: see kernel_sigma (a high power lets the best matches speak)"),
    ("localize.max_rotation", "localisation: the walk's rotation about its centroid is searched within +-this, rad (the compass's bias)"),
    ("localize.rotation_step", "localisation: in steps of this, rad"),
    ("localize.fix_variance", "localisation: position variance of a node's prior at its matches near the fitted walk, m^2"),
    ("localize.prior_loss", "localisation: Cauchy scale on those priors (whitened)"),
    ("localize.heading_variance", "localisation: heading variance of the compass prior on each node, rad^2"),
    ("localize.rounds", "localisation: at most this many rounds of taking the priors again around the solved walk"),
    ("localize.field_weight", "localisation: weight of the similarity field in the walk's fit, 0 for none (beyond the paper): a placed node also scores how alike its fingerprint is to all map fingerprints around that place against the map's average, so a place that looks unlike the walk counts against it"),
    ("localize.field_sigma", "localisation: the similarity field's spatial kernel (standard deviation), m"),
    ("localize.map_uncertainty", "localisation on a map with position covariances (solver.marginals): each match's kernel convolved with its map position's covariance, so uncertain map fingerprints count less (beyond the paper)"),
    ("solver.estimate_variances", "edge kinds whose variances are estimated from the solved graph (variance components, Foerstner), e.g. [\"odometry\", \"fingerprint_loop\", \"turning_loop\"]: odometry and prior scale position and heading, loops and links position; empty: the noise models as given (paper)"),
    ("solver.marginals", "compute each pose's marginal covariance at the solution (the diagonal blocks of (J^T J)^-1, robust losses applied, as ceres::Covariance; beyond the paper): trajectories/*.csv and the radio map get cov_xx, cov_xy, cov_yy (m^2)"),
    ("solver.max_iterations", "Levenberg-Marquardt iterations at most"),
    ("solver.threads", "solver threads"),
    ("solver.ordering", "sparse Cholesky ordering: auto (nested_dissection when its factor has under 0.6 of amd's nonzeros), amd (Ceres's default), nested_dissection (METIS; crowds)"),
    ("solver.loop_loss", "robust loss on loop edges, e.g. {loss = \"huber\", scale = 1.0}, or {loss = \"none\"}; absent: none under start.protocol = common (paper), placement.loop_loss under anchored and unknown"),
];

impl Config {
    /// The variance-component groups of `solver.estimate_variances`: position and heading of odometry and
    /// priors, position only of loops and links (their heading is unknown by construction).
    pub fn variance_groups(
        &self,
    ) -> Vec<rfslam_graph::optimizers::variance_factors::VarianceGroup> {
        use rfslam_graph::graph::EdgeKind;
        use rfslam_graph::optimizers::variance_factors::{Part, VarianceGroup};
        let mut groups = self.solver.estimate_variances.clone();
        groups.sort();
        groups.dedup();
        groups
            .into_iter()
            .flat_map(|group| {
                let parts: &[Part] = match group.kind() {
                    EdgeKind::Odometry | EdgeKind::Prior => &[Part::Position, Part::Heading],
                    EdgeKind::Loop => &[Part::Position],
                };
                parts.iter().map(move |&part| VarianceGroup {
                    group: group.name().into(),
                    part,
                })
            })
            .collect()
    }

    /// The robust loss on loop edges: `solver.loop_loss`, else none for a common start (the paper) and
    /// `placement.loop_loss` for walks that start apart.
    /// `{loss = "none"}` in either switches it off.
    pub fn loop_loss(&self) -> Option<RobustLoss> {
        self.solver
            .loop_loss
            .or(match self.start.protocol {
                StartProtocol::Auto | StartProtocol::Common => None,
                StartProtocol::Anchored | StartProtocol::Unknown => Some(self.placement.loop_loss),
            })
            .and_then(RobustLoss::nontrivial)
    }

    /// The configuration a run uses under `protocol`: every key left unset takes that protocol's default.
    /// Under the common start (and `unknown`) those are the paper's. Walks anchored at a waypoint each
    /// (crowdsourced walks, which the paper does not treat) get the beyond-the-paper methods that made
    /// the best anchored map on both ILC floors measured (`docs/MOTION.md`; every one gained on both):
    /// the building axes, the walk refit, the walk chains, and fingerprints of RSS above a -100 dBm floor
    /// at -80 dBm (`offset` weighting). A key the config sets is kept.
    pub fn for_protocol(&self, protocol: StartProtocol) -> Config {
        let mut c = self.filled(protocol == StartProtocol::Anchored);
        c.start.protocol = protocol;
        c
    }

    /// The same configuration with the paper's values for every key a start protocol would decide that
    /// it leaves unset (its protocol unchanged): the paper's graph whatever the protocol, as
    /// `configs/anchored.toml` pins it.
    pub fn with_papers_methods(&self) -> Config {
        self.filled(false)
    }

    /// Every unset protocol-decided key filled: the anchored defaults when `crowd`, else the paper's.
    fn filled(&self, crowd: bool) -> Config {
        let mut c = self.clone();
        let f = &mut c.fingerprint;
        f.rss_threshold.get_or_insert(if crowd {
            -80.0
        } else {
            FingerprintConfig::PAPER_THRESHOLD
        });
        f.weighting.get_or_insert(if crowd {
            RssWeighting::Offset
        } else {
            RssWeighting::Raw
        });
        c.motion.building_axes.get_or_insert(crowd);
        c.refit.enabled.get_or_insert(crowd);
        c.chain.enabled.get_or_insert(crowd);
        c
    }

    /// The keys this config leaves unset that `protocol` sets otherwise than the paper, as `key = value`.
    pub fn protocol_choices(&self, protocol: StartProtocol) -> Vec<String> {
        let (ours, paper) = (self.for_protocol(protocol), self.with_papers_methods());
        let mut out = Vec::new();
        let mut note = |unset: bool, key: &str, a: String, b: String| {
            if unset && a != b {
                out.push(format!("{key} = {a}"));
            }
        };
        let (f, g) = (&ours.fingerprint, &paper.fingerprint);
        note(
            self.motion.building_axes.is_none(),
            "motion.building_axes",
            ours.motion.snaps_to_axes().to_string(),
            paper.motion.snaps_to_axes().to_string(),
        );
        note(
            self.refit.enabled.is_none(),
            "refit.enabled",
            ours.refit.is_enabled().to_string(),
            paper.refit.is_enabled().to_string(),
        );
        note(
            self.chain.enabled.is_none(),
            "chain.enabled",
            ours.chain.is_enabled().to_string(),
            paper.chain.is_enabled().to_string(),
        );
        note(
            self.fingerprint.weighting.is_none(),
            "fingerprint.weighting",
            f.weighting().name().to_string(),
            g.weighting().name().to_string(),
        );
        note(
            self.fingerprint.rss_threshold.is_none(),
            "fingerprint.rss_threshold",
            f.threshold().to_string(),
            g.threshold().to_string(),
        );
        out
    }

    /// `loops.pair_cap`, else one loop's worth under `anchored`, where each walk's prior holds it and
    /// loops only refine, and none otherwise (the paper; under `unknown` the loops are what holds the
    /// walks together, and capping them loosened the simulated crowds).
    pub fn pair_cap(&self) -> Option<f64> {
        self.loops.pair_cap.or(match self.start.protocol {
            StartProtocol::Auto | StartProtocol::Common => None,
            StartProtocol::Anchored => Some(1.0),
            StartProtocol::Unknown => None,
        })
    }

    /// Reads a TOML file; missing keys take their defaults, unknown keys are errors.
    pub fn load(path: &Path) -> Result<Config> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&text, path)
    }

    pub fn parse(text: &str, path: &Path) -> Result<Config> {
        let c: Config = from_toml(text, path)?;
        c.validate().map_err(|m| Error::parse(path, 0, m))?;
        Ok(c)
    }

    /// Values that make no sense are errors before anything runs.
    pub fn validate(&self) -> std::result::Result<(), String> {
        // An unset refit is on under anchored starts, so the option asks for covariances there too.
        if self.refit.enabled != Some(false) && self.refit.map_uncertainty && !self.solver.marginals
        {
            return Err(
                "refit.map_uncertainty needs the nodes' covariances: set solver.marginals = true"
                    .into(),
            );
        }
        let f = &self.fingerprint;
        if !(f.threshold().is_finite() && f.threshold() < 0.0) {
            return Err(format!(
                "fingerprint.rss_threshold must be a negative dBm value, got {}",
                f.threshold()
            ));
        }
        if f.weighting() == RssWeighting::Offset && f.offset_floor >= f.threshold() {
            return Err(format!(
                "fingerprint.offset_floor ({}) must lie below fingerprint.rss_threshold ({}) under offset weighting{}",
                f.offset_floor,
                f.threshold(),
                if f.weighting.is_none() {
                    " (fingerprint.weighting = \"raw\" is the paper's)"
                } else {
                    ""
                }
            ));
        }
        if !(self.model.bin_size > 0.0 && self.model.bin_size <= 1.0) {
            return Err(format!(
                "model.bin_size must be in (0, 1], got {}",
                self.model.bin_size
            ));
        }
        if !(0.0..=1.0).contains(&self.loops.similarity_threshold) {
            return Err(format!(
                "loops.similarity_threshold must be in [0, 1], got {}",
                self.loops.similarity_threshold
            ));
        }
        for (k, v) in [
            (
                "model.max_training_distance",
                self.model.max_training_distance,
            ),
            ("loops.max_distance", self.loops.max_distance),
            (
                "loops.max_heading_difference",
                self.loops.max_heading_difference,
            ),
            (
                "loops.orientation_variance",
                self.loops.orientation_variance,
            ),
            ("turning.fitness_threshold", self.turning.fitness_threshold),
            ("turning.xy_variance", self.turning.xy_variance),
            ("turning.angle_threshold", self.turning.angle_threshold),
            ("motion.scale_sigma", self.motion.scale_sigma),
            ("motion.axis_gate", self.motion.axis_gate),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        self.motion
            .step_length
            .validate()
            .map_err(|e| format!("motion.step_length: {e}"))?;
        for (k, n) in [
            ("motion.tango_noise", &self.motion.tango_noise),
            ("motion.pdr_noise", &self.motion.pdr_noise),
        ] {
            n.validate().map_err(|e| format!("{k}: {e}"))?;
        }
        if self.motion.axis_gate >= std::f64::consts::FRAC_PI_4 {
            return Err(format!(
                "motion.axis_gate must be below pi/4 (half the angle between two walking directions), got {}",
                self.motion.axis_gate
            ));
        }
        if !(0.0..=1.0).contains(&self.motion.axis_min_strength) {
            return Err(format!(
                "motion.axis_min_strength must be in [0, 1], got {}",
                self.motion.axis_min_strength
            ));
        }
        if let Some(c) = self.loops.pair_cap {
            if !(c.is_finite() && c > 0.0) {
                return Err(format!("loops.pair_cap must be positive, got {c}"));
            }
        }
        if self.turning.window < 4 {
            return Err(format!(
                "turning.window must be at least 4 poses, got {}",
                self.turning.window
            ));
        }
        for (k, v) in [
            ("start.anchor_xy_variance", self.start.anchor_xy_variance),
            (
                "start.anchor_heading_variance",
                self.start.anchor_heading_variance,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        if self.solver.threads == 0 {
            return Err("solver.threads must be at least 1".into());
        }
        let pl = &self.placement;
        if !(0.0..=1.0).contains(&pl.similarity_threshold)
            || !(0.0..=1.0).contains(&pl.min_inlier_fraction)
        {
            return Err(
                "placement.similarity_threshold and min_inlier_fraction must be in [0, 1]".into(),
            );
        }
        for (k, v) in [
            ("placement.consensus_radius", pl.consensus_radius),
            ("placement.robust_scale", pl.robust_scale),
            ("placement.reject_residual", pl.reject_residual),
            ("placement.link_xy_variance", pl.link_xy_variance),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        if pl.min_inliers == 0 {
            return Err("placement.min_inliers must be at least 1".into());
        }
        let r = &self.refit;
        for (k, v) in [
            ("refit.kernel_sigma", r.kernel_sigma),
            ("refit.similarity_power", r.similarity_power),
            ("refit.rotation_sigma", r.rotation_sigma),
            ("refit.scale_sigma", r.scale_sigma),
            ("refit.translation_sigma", r.translation_sigma),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        if !(0.0..1.0).contains(&r.damping) || !(0.0..1.0).contains(&r.min_similarity) {
            return Err(format!(
                "refit.damping and refit.min_similarity must be in [0, 1), got {} and {}",
                r.damping, r.min_similarity
            ));
        }
        if r.matches == 0 {
            return Err("refit.matches must be at least 1".into());
        }
        let lo = &self.localize;
        for (k, v) in [
            ("localize.kernel_sigma", lo.kernel_sigma),
            ("localize.similarity_power", lo.similarity_power),
            ("localize.fix_variance", lo.fix_variance),
            ("localize.prior_loss", lo.prior_loss),
            ("localize.heading_variance", lo.heading_variance),
            ("localize.field_sigma", lo.field_sigma),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        for (k, v) in [
            ("localize.max_rotation", lo.max_rotation),
            ("localize.rotation_step", lo.rotation_step),
            ("localize.field_weight", lo.field_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{k} must be zero or positive, got {v}"));
            }
        }
        if !(0.0..1.0).contains(&lo.similarity_threshold) {
            return Err(format!(
                "localize.similarity_threshold must be in [0, 1), got {}",
                lo.similarity_threshold
            ));
        }
        if lo.matches == 0 || lo.rounds == 0 {
            return Err("localize.matches and localize.rounds must be at least 1".into());
        }
        let ch = &self.chain;
        for (k, v) in [("chain.max_gap", ch.max_gap), ("chain.sigma", ch.sigma)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{k} must be positive, got {v}"));
            }
        }
        if !(ch.speed.is_finite() && ch.speed >= 0.0) {
            return Err(format!(
                "chain.speed must be zero or positive, got {}",
                ch.speed
            ));
        }
        let fr = &self.frames;
        if !(0.0..1.0).contains(&fr.min_similarity) {
            return Err(format!(
                "frames.min_similarity must be in [0, 1), got {}",
                fr.min_similarity
            ));
        }
        if !(fr.min_distance.is_finite() && fr.min_distance > 0.0) {
            return Err(format!(
                "frames.min_distance must be positive, got {}",
                fr.min_distance
            ));
        }
        if fr.matches == 0 || fr.min_support == 0 {
            return Err("frames.matches and frames.min_support must be at least 1".into());
        }
        for (k, loss) in [
            ("solver.loop_loss", self.solver.loop_loss),
            ("placement.loop_loss", Some(pl.loop_loss)),
        ] {
            if let Some(a) = loss.and_then(|l| l.scale()) {
                if !(a.is_finite() && a > 0.0) {
                    return Err(format!("{k}: the scale must be positive, got {a}"));
                }
            }
        }
        Ok(())
    }

    /// The defaults (or this config) as TOML, each key with its meaning.
    pub fn to_commented_toml(&self) -> String {
        let text = toml::to_string_pretty(self).expect("config serialises");
        // Optional keys left unset do not serialise: they are listed, commented out, at the end of their
        // table, so every key is shown where it belongs.
        // Looked up by full path: a bare key such as `enabled` is in several tables.
        let value: toml::Value = toml::from_str(&text).expect("printed config reads back");
        let present = |k: &str| {
            k.split('.')
                .try_fold(&value, |v, part| v.get(part))
                .is_some()
        };
        let unset: Vec<(&str, &str)> = DOCS.iter().filter(|(k, _)| !present(k)).copied().collect();
        let unset_in = |table: &str| -> String {
            unset
                .iter()
                .filter(|(k, _)| k.rsplit_once('.').map_or("", |(t, _)| t) == table)
                .map(|(k, doc)| format!("# {doc}\n# {k} is unset\n"))
                .collect()
        };
        let mut out =
            String::from("# rfslam configuration: every key, its value and what it means.\n");
        let mut section = String::new();
        let mut table = String::new();
        for line in text.lines() {
            let t = line.trim();
            if t.starts_with('[') {
                let name = t.trim_matches(|c| c == '[' || c == ']').to_string();
                // The table being left: its unset keys go before the blank line that ends it.
                let unset_here = unset_in(&table);
                if !unset_here.is_empty() {
                    if out.ends_with("\n\n") {
                        out.pop();
                        out += &unset_here;
                        out.push('\n');
                    } else {
                        out += &unset_here;
                    }
                }
                section = name.split('.').next().unwrap_or("").to_string();
                table = name;
            }
            let key = t.split('=').next().unwrap_or("").trim();
            let full = if t.starts_with('[') {
                table.clone()
            } else {
                format!("{section}.{key}")
            };
            if let Some((_, doc)) = DOCS.iter().find(|(k, _)| *k == full) {
                out += &format!("# {doc}\n");
            }
            out += line;
            out.push('\n');
        }
        out += &unset_in(&table);
        out
    }
}

/// Deserialises a TOML file's text, an error naming the file and the line.
pub fn from_toml<T: serde::de::DeserializeOwned>(text: &str, path: &Path) -> Result<T> {
    toml::from_str(text).map_err(|e| {
        let line = e
            .span()
            .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
            .unwrap_or(0);
        Error::parse(path, line, e.message().to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchored_walks_default_to_the_best_measured_methods_and_keep_what_the_config_sets() {
        let anchored = Config::default().for_protocol(StartProtocol::Anchored);
        assert_eq!(anchored.start.protocol, StartProtocol::Anchored);
        assert_eq!(
            anchored.fingerprint,
            FingerprintConfig::new(-80.0, RssWeighting::Offset)
        );
        assert_eq!(anchored.motion.building_axes, Some(true));
        assert_eq!(
            (anchored.refit.enabled, anchored.chain.enabled),
            (Some(true), Some(true))
        );
        assert_eq!(
            Config::default().protocol_choices(StartProtocol::Anchored),
            [
                "motion.building_axes = true",
                "refit.enabled = true",
                "chain.enabled = true",
                "fingerprint.weighting = offset",
                "fingerprint.rss_threshold = -80"
            ]
        );
        assert!(Config::default()
            .protocol_choices(StartProtocol::Common)
            .is_empty());
        assert!(Config::default()
            .protocol_choices(StartProtocol::Unknown)
            .is_empty());
        // What the file says is kept, and only that.
        let c = Config::parse(
            "[fingerprint]\nrss_threshold = -75.0\n[refit]\nenabled = false\n",
            Path::new("c.toml"),
        )
        .unwrap()
        .for_protocol(StartProtocol::Anchored);
        assert_eq!(
            c.fingerprint,
            FingerprintConfig::new(-75.0, RssWeighting::Offset)
        );
        assert_eq!(
            (c.refit.enabled, c.chain.enabled),
            (Some(false), Some(true))
        );
        let read = Config::parse(
            "[fingerprint]\nrss_threshold = -75.0\n[refit]\nenabled = false\n",
            Path::new("c.toml"),
        )
        .unwrap();
        assert_eq!(
            read.protocol_choices(StartProtocol::Anchored),
            [
                "motion.building_axes = true",
                "chain.enabled = true",
                "fingerprint.weighting = offset"
            ]
        );
        // Resolving twice changes nothing; a resolved config prints and reads back as itself.
        assert_eq!(c.for_protocol(StartProtocol::Common), {
            let mut d = c.clone();
            d.start.protocol = StartProtocol::Common;
            d
        });
        assert_eq!(
            Config::parse(&c.to_commented_toml(), Path::new("p.toml")).unwrap(),
            c
        );
        // A threshold at or below the offset floor is caught once the protocol picks offset weighting.
        let low = Config::parse(
            "[fingerprint]\nrss_threshold = -105.0\n",
            Path::new("c.toml"),
        )
        .unwrap();
        let e = low
            .for_protocol(StartProtocol::Anchored)
            .validate()
            .unwrap_err();
        assert!(
            e.contains("offset_floor (-100)") && e.contains("(-105)"),
            "{e}"
        );
        assert!(low.for_protocol(StartProtocol::Common).validate().is_ok());
    }

    #[test]
    fn the_refit_map_uncertainty_needs_the_marginals() {
        let mut c = Config::default();
        c.refit.enabled = Some(true);
        c.refit.map_uncertainty = true;
        let e = c.validate().unwrap_err();
        assert!(e.contains("solver.marginals"), "{e}");
        c.solver.marginals = true;
        assert!(c.validate().is_ok());
    }

    #[test]
    fn auto_start_protocol_follows_the_dataset() {
        use crate::dataset::{Dataset, GroundTruth, UserLog};
        let walk = |gt: bool| UserLog {
            ground_truth: if gt {
                vec![GroundTruth {
                    t: 0.0,
                    x: 1.0,
                    y: 2.0,
                }]
            } else {
                Vec::new()
            },
            ..Default::default()
        };
        let mut ds = Dataset {
            users: vec![walk(true), walk(false), walk(false)],
            ..Default::default()
        };
        let auto = StartProtocol::Auto;
        assert_eq!(Config::default().start.protocol, auto);
        assert_eq!(auto.resolve(&ds).0, StartProtocol::Common);
        ds.walks_start_apart = true;
        // One of three walks anchored: too few for a map, so all are placed from WiFi.
        assert_eq!(auto.resolve(&ds).0, StartProtocol::Unknown);
        // Half anchored: the others are localised on their map.
        ds.users.pop();
        let (p, why) = auto.resolve(&ds);
        assert_eq!(p, StartProtocol::Anchored);
        assert!(why.unwrap().contains("at least half"), "{why:?}");
        ds.users.pop();
        assert_eq!(auto.resolve(&ds).0, StartProtocol::Anchored);
        assert!(auto.resolve(&ds).1.unwrap().contains("each has"));
        ds.users = vec![walk(false)];
        assert_eq!(auto.resolve(&ds).0, StartProtocol::Unknown);
        // A protocol that is set stays.
        assert_eq!(
            StartProtocol::Common.resolve(&ds),
            (StartProtocol::Common, None)
        );
    }

    #[test]
    fn defaults_are_the_papers() {
        let c = Config::default();
        assert_eq!(c.loops.similarity_threshold, 0.7);
        assert_eq!(c.fingerprint.threshold(), -70.0);
        // The paper's setting keeps the paper's graph.
        let common = c.for_protocol(StartProtocol::Common);
        assert_eq!(
            common.fingerprint,
            FingerprintConfig::new(-70.0, RssWeighting::Raw)
        );
        assert_eq!(common.motion.building_axes, Some(false));
        assert_eq!(
            (common.refit.enabled, common.chain.enabled),
            (Some(false), Some(false))
        );
        assert_eq!(
            c.for_protocol(StartProtocol::Unknown).fingerprint,
            common.fingerprint
        );
        assert_eq!(c.model.bin_size, 0.2);
        assert_eq!(c.turning.window, 40);
        assert_eq!(c.turning.fitness_threshold, 0.5);
        assert_eq!(c.turning.xy_variance, 5.0);
        assert_eq!(c.loops.orientation_variance, 1000.0);
    }

    #[test]
    fn printed_defaults_document_every_key_and_read_back() {
        let c = Config::default();
        let text = c.to_commented_toml();
        for (k, _) in DOCS {
            assert!(
                text.contains(&format!("# {}", DOCS.iter().find(|d| d.0 == *k).unwrap().1)),
                "{k}"
            );
        }
        assert_eq!(Config::parse(&text, Path::new("x.toml")).unwrap(), c);
        // Tables that are printed are not also listed as unset; options that are unset are.
        assert!(!text.contains("# motion.step_length is unset"), "{text}");
        assert!(text.contains("# loops.pair_cap is unset"), "{text}");
        // Each unset key is listed in its own table, not after the last one.
        let at = |s: &str| text.find(s).unwrap();
        assert!(at("[loops]") < at("# loops.pair_cap is unset"));
        assert!(at("# loops.pair_cap is unset") < at("[turning]"));
        assert!(at("[solver]") < at("# solver.loop_loss is unset"));
        assert!(at("# solver.loop_loss is unset") < at("[start]"));
        assert!(Config::parse(&text, Path::new("printed.toml")).is_ok());
        // Every serialised key has a doc.
        let value: toml::Value = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
        for (section, table) in value.as_table().unwrap() {
            for key in table.as_table().unwrap().keys() {
                let full = format!("{section}.{key}");
                assert!(
                    DOCS.iter().any(|(k, _)| *k == full),
                    "{full} has no documentation"
                );
            }
        }
    }

    #[test]
    fn unknown_keys_and_bad_values_are_errors_with_lines() {
        let e = Config::parse(
            "[loops]\nsimilarity_threshold = 0.8\nsimilarity_treshold = 0.8\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("c.toml:3:") && e.contains("unknown field"),
            "{e}"
        );
        let e = Config::parse("[model]\nbin_size = -1.0\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bin_size"), "{e}");
        let e = Config::parse("[motion]\nscale_sigma = 0.0\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("motion.scale_sigma must be positive"), "{e}");
        for (text, wanted) in [
            (
                "[motion.step_length]\nmodel = \"fixed\"\nmetres = 0.0\n",
                "c.toml: motion.step_length: a fixed step length must be in (0, 3] m, got 0",
            ),
            (
                "[chain]\nenabled = true\nsigma = 0.0\n",
                "c.toml: chain.sigma must be positive, got 0",
            ),
            (
                "[chain]\nspeed = -1.0\n",
                "c.toml: chain.speed must be zero or positive, got -1",
            ),
            (
                "[frames]\nenabled = true\nmin_similarity = 1.0\n",
                "c.toml: frames.min_similarity must be in [0, 1), got 1",
            ),
            (
                "[frames]\nmin_distance = 0.0\n",
                "c.toml: frames.min_distance must be positive, got 0",
            ),
            (
                "[frames]\nmin_support = 0\n",
                "c.toml: frames.matches and frames.min_support must be at least 1",
            ),
            (
                "[localize]\nkernel_sigma = 0.0\n",
                "c.toml: localize.kernel_sigma must be positive, got 0",
            ),
            (
                "[localize]\nmax_rotation = -0.1\n",
                "c.toml: localize.max_rotation must be zero or positive, got -0.1",
            ),
            (
                "[localize]\nrounds = 0\n",
                "c.toml: localize.matches and localize.rounds must be at least 1",
            ),
            (
                "[start]\nunanchored = \"drop\"\n",
                "unknown variant",
            ),
            (
                "[motion.tango_noise]\nsigma_xy0 = 0.0\nsigma_xy_per_m = 0.05\nsigma_theta0 = 0.0\n\
                 sigma_theta_per_rad = 0.02\nsigma_theta_per_m = 0.005\n",
                "c.toml: motion.tango_noise: sigma_xy0 and sigma_theta0 must be positive",
            ),
        ] {
            let e = Config::parse(text, Path::new("c.toml"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(wanted), "{e}");
        }
        let e = Config::parse(
            "[fingerprint]\nrss_threshold = \"low\"\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("c.toml:2:"), "{e}");
        let c = Config::parse(
            "[fingerprint]\nrss_threshold = -80.0\n",
            Path::new("c.toml"),
        )
        .unwrap();
        assert_eq!(c.fingerprint.rss_threshold, Some(-80.0));
        assert_eq!(c.loops, LoopConfig::default());
    }

    #[test]
    fn loop_loss_defaults_by_protocol_and_switches_off() {
        let parse = |t: &str| Config::parse(t, Path::new("c.toml"));
        assert_eq!(parse("").unwrap().loop_loss(), None);
        let anchored = "[start]\nprotocol = \"anchored\"\n";
        assert_eq!(
            parse(anchored).unwrap().loop_loss(),
            Some(RobustLoss::Cauchy(1.0))
        );
        for off in [
            "[solver]\nloop_loss = { loss = \"none\" }\n",
            "[placement]\nloop_loss = { loss = \"trivial\" }\n",
        ] {
            let c = parse(&format!("{anchored}{off}")).unwrap();
            assert_eq!(c.loop_loss(), None, "{off}");
            // It reads back as it was written.
            assert_eq!(parse(&c.to_commented_toml()).unwrap(), c);
        }
        let e = parse("[solver]\nloop_loss = { loss = \"huber\", scale = -1.0 }\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("solver.loop_loss") && e.contains("-1"), "{e}");
    }
}
