//! The evaluation stage, when there is ground truth: accuracy after one rigid alignment of all walks
//! (except under anchored starts), how far apart each loop's ends are, how the walks overlap
//! (`crate::stages::evaluate`).
use super::motion::Walks;
use super::result::{Estimate, Evaluation, Loops};
use crate::config::{Config, StartProtocol};
use crate::dataset::{Dataset, UserLog};
use crate::stages::evaluate::{accuracy, Accuracy, Overlap, PlacementScore};
use crate::stages::frames::FrameAlignment;
use crate::stages::localize::{errors_at_ground_truth, LocalizedWalk};
use crate::stages::motion::Track;
use rfslam_graph::variables::Pose2;

/// Under unknown starts with ground truth: how the walks overlap (evaluation only, so outside the
/// placement's time, and before it leaves any walk out).
pub(super) fn overlap(ds: &Dataset, walks: &Walks, cfg: &Config) -> Option<Overlap> {
    if cfg.start.protocol != StartProtocol::Unknown {
        return None;
    }
    use crate::stages::evaluate::{overlap_groups, OVERLAP_MIN_NODES, OVERLAP_RADIUS};
    overlap_groups(
        &walks.tracks,
        &walks.logs(ds),
        OVERLAP_RADIUS,
        OVERLAP_MIN_NODES,
    )
}

/// The evaluation stage, when there is ground truth: accuracy after one rigid alignment of all walks
/// (except under anchored starts), how far apart each loop's ends are, how the walks overlap.
#[allow(clippy::too_many_arguments)]
pub(super) fn evaluate(
    ds: &Dataset,
    walks: &Walks,
    loops: &Loops,
    estimate: &Estimate,
    frames: Option<&FrameAlignment>,
    overlap: Option<crate::stages::evaluate::Overlap>,
    localized: &[LocalizedWalk],
    cfg: &Config,
) -> Evaluation {
    let logs = walks.logs(ds);
    let accuracy = accuracy_of(
        &walks.tracks,
        &estimate.poses,
        &logs,
        walks.measured.as_deref(),
        frames,
        cfg,
    );
    // Under unknown starts the walks left are the placed ones, with those localised on their map
    // (measured after the same alignment).
    let placement = overlap.as_ref().zip(accuracy.as_ref()).map(|(o, a)| {
        let mut placed: Vec<String> = walks.tracks.iter().map(|t| t.user.clone()).collect();
        let beside: Vec<Vec<f64>> = (localized.iter())
            .map(|w| {
                let poses: Vec<Pose2> = (w.placed.poses.iter())
                    .map(|p| a.estimate_alignment.compose(p))
                    .collect();
                errors_at_ground_truth(&w.track, &poses, &ds.users[w.user])
            })
            .collect();
        placed.extend(localized.iter().map(|w| w.track.user.clone()));
        PlacementScore::of(o, &placed, a, &beside)
    });
    Evaluation {
        accuracy,
        loop_precision: crate::stages::evaluate::loops::loop_precision(
            &loops.edges,
            &walks.tracks,
            &logs,
        ),
        overlap,
        placement,
    }
}

/// Accuracy against the ground truth: after one rigid alignment of all walks, except under anchored
/// starts. With snapped headings, the raw baseline with the compass as measured as well
/// (walks placed under unknown starts were moved, so there only the snapped one).
fn accuracy_of(
    tracks: &[Track],
    estimate: &[Vec<Pose2>],
    logs: &[&UserLog],
    measured: Option<&[Track]>,
    frames: Option<&FrameAlignment>,
    cfg: &Config,
) -> Option<Accuracy> {
    let align = cfg.start.protocol != StartProtocol::Anchored;
    let mut acc = accuracy(tracks, estimate, logs, align)?;
    if let Some(m) = measured {
        if cfg.start.protocol != StartProtocol::Unknown {
            acc.odometry_measured_headings = accuracy(m, estimate, logs, align).map(|a| a.odometry);
        }
    }
    acc.odometry_frames_aligned = frames.is_some_and(|f| f.aligned() > 0);
    Some(acc)
}
