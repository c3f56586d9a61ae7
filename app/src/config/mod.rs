//! Every parameter of the pipeline, with the paper's values as defaults (its Table of parameters:
//! `theta_s`, `theta_r`, `r`, `w`, `theta_f`) and what each means. Read from TOML (`--config
//! rfslam.toml`), where an unknown key is an error; `rfslam config --print` shows the defaults.
//! - [`sections`]: the paper's stages; [`methods`]: the methods beyond the paper; the motion stage's own
//!   settings are `crate::stages::motion::MotionConfig`;
//! - [`protocol`]: the keys the start protocol decides, one row each;
//! - [`validate`](Config::validate) and the printed, documented TOML ([`docs`]).
use documented::DocumentedFields;
mod bounds;
pub mod docs;
pub mod edge_groups;
pub mod floor_plan;
pub mod loops;
pub mod methods;
pub mod modes;
pub mod motion;
pub mod names;
pub mod protocol;
pub mod sections;
mod validate;

pub use edge_groups::EdgeGroup;
pub use floor_plan::{FloorPlanConfig, PlanMethod};
pub use loops::{ConsensusLoops, LoopConfig, LoopMethod, PaperLoops};
pub use methods::*;
pub use motion::{MotionConfig, MotionNoise, MotionSource, StepLength};
pub use protocol::{DecidedKey, ProtocolKey, ANCHORED_RSS_THRESHOLD, PROTOCOL_KEYS};
pub use sections::*;

use crate::error::{Error, Result};
use crate::io::toml_file::{from_toml, key_line};
use rfslam_graph::robust::RobustLoss;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The whole pipeline's parameters.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Radio fingerprints: the RSS threshold theta_r and how RSS enters the cosine similarity.
    pub fingerprint: FingerprintConfig,
    /// The variance model var(d|s), learned by binning (the paper's model training).
    pub model: ModelConfig,
    /// Loop closure candidates: the paper's rule (theta_s and the gates) or the consensus.
    pub loops: LoopConfig,
    /// Turning detection and ICP matching.
    pub turning: TurningConfig,
    /// Motion: Tango-style poses or the step counter, their noise, building axes, odometry scales.
    pub motion: MotionConfig,
    /// The pose-graph solve: backend, minimiser, initial guess, robust loss on loops.
    pub solver: SolverConfig,
    /// Where the walks start: the start protocol and its anchors.
    pub start: StartConfig,
    /// Walks placed from WiFi alone under unknown starts.
    pub placement: PlacementConfig,
    /// The walk refit after the solve (beyond the paper).
    pub refit: RefitConfig,
    /// Walk chains: one phone's walks recorded back to back (beyond the paper).
    pub chain: ChainConfig,
    /// Frame alignment of Tango-style tracks under the common start (beyond the paper).
    pub frames: FramesConfig,
    /// Localisation on a radio map: `rfslam localize`, and unanchored walks of anchored runs.
    pub localize: LocalizeConfig,
    /// The trust check of the solve against held-out loops (beyond the paper).
    pub trust: TrustConfig,
    /// The floor plan as an optional input: walks matched to its corridors (beyond the paper).
    #[serde(skip_serializing_if = "FloorPlanConfig::is_default")]
    pub floor_plan: FloorPlanConfig,
}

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

    /// The robust loss on loop edges as set (a config filled for its protocol, `for_protocol`, has the
    /// protocol's); `{loss = "none"}` switches it off.
    pub fn loop_loss(&self) -> Option<RobustLoss> {
        self.solver.loop_loss.and_then(RobustLoss::nontrivial)
    }

    /// Reads a TOML file; missing keys take their defaults, unknown keys are errors.
    pub fn load(path: &Path) -> Result<Config> {
        let text = crate::error::read_text(path)?;
        Self::parse(&text, path)
    }

    /// Reads TOML text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Config> {
        let c: Config = from_toml(text, path)?;
        c.validate().map_err(|e| match e {
            Error::Options(m) => Error::parse(path, key_line(text, &m), m),
            other => other,
        })?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let c = Config::default();
        assert_eq!(c.loops.paper.similarity_threshold, 0.7);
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
}
