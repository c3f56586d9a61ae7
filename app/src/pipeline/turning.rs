//! The turning matching stage: the turns of every track, and the loop candidates classified into
//! turning loops (matched by ICP) and fingerprint loops (`crate::stages::turning`,
//! `crate::stages::loops::classify`).
use super::diagnostics::Diagnostics;
use super::result::Loops;
use crate::config::Config;
use crate::stages::loops::{self, LoopCandidate};
use crate::stages::model::VarianceModel;
use crate::stages::motion::Track;

/// Turning matching: the turns of every track, and the loop candidates as fingerprint or turning loops
/// (the loops of one pair of walks sharing one loop's information when `loops.pair_cap` says so).
pub(super) fn turning_loops(
    candidates: &[LoopCandidate],
    tracks: &[Track],
    model: &VarianceModel,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Loops {
    let turns = loops::detect_turns(tracks, &cfg.turning);
    let finder = loops::finder(&cfg.loops);
    let variance = (finder.variance_scale(), finder.shape());
    let mut loop_edges = loops::classify(candidates, tracks, &turns, model, variance, &cfg.turning);
    if let Some(cap) = cfg.loops.pair_cap {
        loops::share_pair_information(&mut loop_edges, cap);
    }
    if loop_edges.is_empty() {
        warnings.push(
            "no loop closure was found: the estimate is the odometry joined by the track links",
        );
    }
    Loops {
        turns,
        edges: loop_edges,
    }
}
