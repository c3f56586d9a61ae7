//! The walk refit stage (beyond the paper): after the solve, each walk moved as a whole to where its
//! fingerprints agree best with the others' (`crate::stages::refit`); and the estimate it leaves.
use super::optimization::{per_track_covariances, Uncertainty};
use super::result::{Estimate, Solve};
use crate::config::Config;
use crate::stages::motion::Track;
use crate::stages::refit::RefitReport;
use rfslam_graph::variables::Pose2;

/// The walk refit stage (beyond the paper): each walk moved as a whole to where its fingerprints agree
/// best with the others' after the solve (`crate::stages::refit`), one phone's consecutive walks held together.
pub(super) fn refit(
    tracks: &[Track],
    poses: &[Vec<Pose2>],
    fingerprints: &[Vec<crate::stages::fingerprints::Fingerprint>],
    chain: &[crate::stages::chain::ChainLink],
    solved: &Solve,
    cfg: &Config,
) -> (Vec<Vec<Pose2>>, RefitReport) {
    let ties = crate::stages::chain::refit_ties(tracks, chain);
    // The matched nodes' covariances at the solve, before any walk moved.
    let cov = solved
        .marginals
        .as_ref()
        .filter(|_| cfg.refit.map_uncertainty)
        .map(|m| per_track_covariances(tracks, &solved.first_vertex, m, None));
    crate::stages::refit::refit(
        tracks,
        poses,
        fingerprints,
        &ties,
        &cfg.refit,
        cov.as_deref(),
    )
}

/// The estimate: the solved poses, or the refit's when it ran, with their covariances.
pub(super) fn estimate(
    tracks: &[Track],
    solved: &Solve,
    poses: Vec<Vec<Pose2>>,
    refit: Option<(Vec<Vec<Pose2>>, RefitReport)>,
) -> Estimate {
    let (poses, refit) = match refit {
        Some((moved, report)) => (moved, Some(report)),
        None => (poses, None),
    };
    let covariances = solved.marginals.as_ref().map(|m| {
        let moves = refit.as_ref().map(|r| r.moves.as_slice());
        per_track_covariances(tracks, &solved.first_vertex, m, moves)
    });
    let seconds = solved.marginals.as_ref().map_or(0.0, |m| m.seconds);
    Estimate {
        uncertainty: covariances
            .as_deref()
            .and_then(|c| Uncertainty::of(c, seconds)),
        poses,
        refit,
        covariances,
    }
}
