//! The loop detection stage: the loop candidates of the method `loops.method` (or the start protocol)
//! chose, among its own fingerprints (`crate::stages::loops`).
use super::fingerprints::Fingerprints;
use crate::config::LoopConfig;
use crate::stages::loops::{finder, LoopCandidate};
use crate::stages::motion::Track;

/// The loop candidates among `tracks`' nodes.
pub(super) fn candidates(
    tracks: &[Track],
    fingerprints: &Fingerprints,
    cfg: &LoopConfig,
) -> Vec<LoopCandidate> {
    finder(cfg).candidates(tracks, fingerprints.for_loops(), cfg.min_travel_same_track)
}
