//! The configuration's sections for the methods beyond the paper: walk chains, frame alignment, the walk
//! refit and localisation on a radio map.
use serde::{Deserialize, Serialize};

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
