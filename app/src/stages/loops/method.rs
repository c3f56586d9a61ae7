//! The two ways loops are found, behind one interface: the paper's rule ([`PaperLoops`], theta_s
//! within the odometric and heading gates) and the consensus for walks anchored apart
//! ([`ConsensusLoops`]). Each owns how it prepares the fingerprints, how it finds candidates and how
//! much it trusts them; `loops.method` (or the start protocol) picks one, and only its keys count.
use super::{LoopCandidate, LoopShape};
use crate::config::{ConsensusLoops, LoopConfig, LoopMethod, PaperLoops};
use crate::stages::fingerprints::Fingerprint;
use crate::stages::motion::Track;

/// A way of finding loop candidates.
pub trait LoopFinder: Sync {
    /// Which method this is.
    fn method(&self) -> LoopMethod;

    /// The fingerprints candidates are found among, and var(d|s) is learned on, when they are not
    /// the raw ones: the consensus sums each with its neighbours in its walk.
    fn prepare(&self, raw: &[Vec<Fingerprint>]) -> Option<Vec<Vec<Fingerprint>>>;

    /// The loop candidates among `tracks`' nodes, `fingerprints[t][k]` belonging to node `k` of track
    /// `t`; two nodes of one track only when it travelled `min_travel_same_track` metres between them.
    fn candidates(
        &self,
        tracks: &[Track],
        fingerprints: &[Vec<Fingerprint>],
        min_travel_same_track: f64,
    ) -> Vec<LoopCandidate>;

    /// The factor on var(d|s) that gives a candidate's position variance.
    fn variance_scale(&self) -> f64;

    /// How a fingerprint loop's variance follows the passes' geometry.
    fn shape(&self) -> LoopShape {
        LoopShape::ROUND
    }
}

impl LoopFinder for PaperLoops {
    fn method(&self) -> LoopMethod {
        LoopMethod::Paper
    }

    fn prepare(&self, _raw: &[Vec<Fingerprint>]) -> Option<Vec<Vec<Fingerprint>>> {
        None
    }

    fn candidates(
        &self,
        tracks: &[Track],
        fingerprints: &[Vec<Fingerprint>],
        min_travel_same_track: f64,
    ) -> Vec<LoopCandidate> {
        super::find_candidates(tracks, fingerprints, self, min_travel_same_track)
    }

    fn variance_scale(&self) -> f64 {
        1.0
    }
}

impl LoopFinder for ConsensusLoops {
    fn method(&self) -> LoopMethod {
        LoopMethod::Consensus
    }

    fn prepare(&self, raw: &[Vec<Fingerprint>]) -> Option<Vec<Vec<Fingerprint>>> {
        Some(super::smoothed(raw, self.smoothing))
    }

    fn candidates(
        &self,
        tracks: &[Track],
        fingerprints: &[Vec<Fingerprint>],
        min_travel_same_track: f64,
    ) -> Vec<LoopCandidate> {
        super::consensus_candidates(tracks, fingerprints, self, min_travel_same_track)
    }

    fn variance_scale(&self) -> f64 {
        self.variance_scale
    }

    fn shape(&self) -> LoopShape {
        LoopShape {
            parallel_cos: self.parallel_angle.to_radians().cos(),
            along: self.along_scale,
            across: self.across_scale,
        }
    }
}

/// The method `cfg` runs with (`loops.method`, resolved by the start protocol).
pub fn finder(cfg: &LoopConfig) -> &dyn LoopFinder {
    match cfg.method() {
        LoopMethod::Paper => &cfg.paper,
        LoopMethod::Consensus => &cfg.consensus,
    }
}
