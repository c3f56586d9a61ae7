//! The configuration's sections for the methods beyond the paper: walk chains, frame alignment, the walk
//! refit and localisation on a radio map.
use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

/// Walk chains (beyond the paper, `crate::stages::chain`): which of one phone's consecutive walks are linked,
/// and how loosely. Defaults: on under anchored starts, off otherwise; a pause of 30 s at most; a
/// standard deviation of 1 m plus 0.5 m per second of pause.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct ChainConfig {
    /// Anchored starts: link each phone's walks recorded back to back, the end of one to the start
    /// of the next (beyond the paper: pins a walk's turn and stretch about its anchor; walks need
    /// their phone, from ILC headers or user.toml; a phone whose walks overlap in time is not
    /// chained; the links take no robust loss: they come from clocks, not WiFi).
    pub enabled: Option<bool>,
    /// Chain: walks at most this long apart (last node to first node) are linked, s.
    pub max_gap: f64,
    /// Chain: standard deviation of a link's position at no pause, m.
    pub sigma: f64,
    /// Chain: and its growth per second of pause (the walker may have moved), m/s.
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

/// Frame alignment under the common start (beyond the paper, `crate::stages::frames`): which WiFi matches vote
/// for the yaw between two Tango-style tracks' frames, and how many distinct nodes must agree.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct FramesConfig {
    /// Common start: turn each Tango-style track's frame about its start so its WiFi matches agree
    /// with the other tracks' (beyond the paper: a VIO session starts in a yaw of its own, which
    /// the loop gates cannot bridge; step-counter tracks share the compass's north and hold it).
    pub enabled: bool,
    /// Frames: a match votes for the yaw between two frames when at least this similar.
    pub min_similarity: f64,
    /// Frames: the most similar nodes of other tracks each node takes.
    pub matches: usize,
    /// Frames: both nodes of a vote at least this far from their track's start, m.
    pub min_distance: f64,
    /// Frames: two tracks' yaw is used when this many distinct nodes of each agree on it.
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

/// The walk refit after the solve (beyond the paper, `crate::stages::refit`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct RefitConfig {
    /// After the solve, move each walk as a whole (rotation and scale about its first node, a small
    /// translation) to where its fingerprints agree best with every other walk's (beyond the paper:
    /// corrects a short walk's compass bias and step length from all its matches at once; for
    /// crowdsourced walks, see docs/MOTION.md).
    pub enabled: Option<bool>,
    /// Refit: most similar nodes of other walks per node.
    pub matches: usize,
    /// Refit: matches below this similarity are ignored.
    pub min_similarity: f64,
    /// Refit: a match of similarity s at distance d supports a place by s^similarity_power *
    /// exp(-d^2 / (2 kernel_sigma^2)), m.
    pub kernel_sigma: f64,
    /// Refit: see kernel_sigma.
    pub similarity_power: f64,
    /// Refit: prior standard deviation of a walk's rotation, rad.
    pub rotation_sigma: f64,
    /// Refit: prior standard deviation of a walk's scale around 1.
    pub scale_sigma: f64,
    /// Refit: prior standard deviation of a walk's translation, m.
    pub translation_sigma: f64,
    /// Refit: each walk moves (1 - damping) of its fitted move (0.5: two walks that disagree meet
    /// half way instead of swapping).
    pub damping: f64,
    /// Refit: divide the fitted scales by their median, so the walks' common scale stays the dead
    /// reckoning's (nothing in the fit observes it, and on real floors the kernel fit shrinks walks
    /// by 1-4 % at the median, docs/MOTION.md).
    pub keep_common_scale: bool,
    /// Refit: each match's kernel convolved with the matched node's position covariance, so nodes
    /// the solve was unsure of count less; needs solver.marginals = true (beyond the paper;
    /// docs/MOTION.md).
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

/// Placing a walk on a radio map (`crate::stages::localize`): `rfslam localize`, its leave-one-out, and walks with
/// no waypoint under anchored starts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct LocalizeConfig {
    /// Localisation: the most similar map fingerprints each node of the walk takes.
    pub matches: usize,
    /// Localisation: map fingerprints less similar than this are ignored.
    pub similarity_threshold: f64,
    /// Localisation: a map fingerprint of similarity s at distance d supports a place by
    /// s^similarity_power * exp(-d^2 / (2 kernel_sigma^2)), m (a narrow kernel asks the matches to
    /// agree on one place).
    pub kernel_sigma: f64,
    /// Localisation: see kernel_sigma (a high power lets the best matches speak).
    pub similarity_power: f64,
    /// Localisation: the walk's rotation about its centroid is searched within +-this, rad (the
    /// compass's bias).
    pub max_rotation: f64,
    /// Localisation: in steps of this, rad.
    pub rotation_step: f64,
    /// Localisation: position variance of a node's prior at its matches near the fitted walk, m^2.
    pub fix_variance: f64,
    /// Localisation: Cauchy scale on those priors (whitened).
    pub prior_loss: f64,
    /// Localisation: heading variance of the compass prior on each node, rad^2.
    pub heading_variance: f64,
    /// Localisation: at most this many rounds of taking the priors again around the solved walk.
    pub rounds: usize,
    /// Localisation on a map with position covariances (solver.marginals): each match's kernel
    /// convolved with its map position's covariance, so uncertain map fingerprints count less
    /// (beyond the paper).
    pub map_uncertainty: bool,
    /// Localisation: weight of the similarity field in the walk's fit, 0 for none (beyond the
    /// paper): a placed node also scores how alike its fingerprint is to all map fingerprints
    /// around that place against the map's average, so a place that looks unlike the walk counts
    /// against it.
    pub field_weight: f64,
    /// Localisation: the similarity field's spatial kernel (standard deviation), m.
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

/// The trust check after the solve (beyond the paper, `crate::stages::trust`): the loops, held out a
/// fold at a time, must be better predicted by the solve without them than by dead reckoning, or the
/// estimate is not trusted. Defaults: on, 5 folds, a drop of 2 in held-out cost, graphs up to 20000
/// nodes; falling back to dead reckoning is the start protocol's choice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct TrustConfig {
    /// After the solve, test its loops on loops it did not see (beyond the paper: on small
    /// buildings a few consistent but wrong loops can turn the walks against each other).
    pub enabled: bool,
    /// Trust: the WiFi and turning loops are split into this many folds (contiguous blocks in the
    /// graph's order), each held out of one solve.
    pub folds: usize,
    /// Trust: the held-out loops' cost (chi2 through the loop loss) at the solves without them must be
    /// at least this much below their cost at dead reckoning (the solve with no loop).
    pub min_gain: f64,
    /// Trust: graphs with more nodes than this skip the check (it costs one solve per fold); a
    /// warning says so.
    pub max_nodes: usize,
    /// Trust: an estimate not trusted is replaced by dead reckoning (the solve with no loop); false
    /// keeps it and only warns.
    pub fallback: Option<bool>,
}

impl TrustConfig {
    /// `fallback`, else on (as read alone; `Config::for_protocol` gives the protocol's default).
    pub fn falls_back(&self) -> bool {
        self.fallback.unwrap_or(true)
    }
}

impl Default for TrustConfig {
    fn default() -> Self {
        TrustConfig {
            enabled: true,
            folds: 5,
            min_gain: 2.0,
            max_nodes: 20_000,
            fallback: None,
        }
    }
}
