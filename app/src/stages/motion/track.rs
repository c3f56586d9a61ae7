//! One walk's motion track: Tango-style poses or the step counter, under the motion settings, moved
//! onto its anchor when the start protocol anchors walks.
use super::{BuildingAxes, MotionConfig, MotionSource, Pdr, Track};
use crate::dataset::UserLog;
use crate::error::{Error, Result};
use rfslam_graph::variables::Pose2;

/// The position a track's first node is anchored at: the first waypoint, carried to the node's time by
/// the track's own odometry (the walk between the two), so no other waypoint is used.
fn anchor(log: &UserLog, track: &Track) -> Option<[f64; 2]> {
    let g = log.ground_truth.first()?;
    let first = track.nodes.first()?;
    // Odometry at the waypoint's time; before or after the odometry's span, its first or last pose.
    let at = |t: f64| {
        super::interpolate_pose(&track.dense, t).or_else(|| {
            let (a, b) = (track.dense.first()?, track.dense.last()?);
            Some(if t < a.0 { a.1 } else { b.1 })
        })
    };
    let p = at(g.t).unwrap_or(first.pose);
    Some([g.x + first.pose.x - p.x, g.y + first.pose.y - p.y])
}

/// Whether a user's track comes from Tango-style poses (else from the step counter).
pub fn uses_tango(log: &UserLog, m: &MotionConfig) -> bool {
    match m.source {
        MotionSource::Tango => true,
        MotionSource::Step => false,
        MotionSource::Auto => !log.odometry.is_empty(),
    }
}

/// The track of one walk under the motion settings `m` (source, step model, noise), its step-counter
/// headings snapped to `axes` when given; with `anchored`, moved whole onto its anchor.
pub fn walk_track(
    log: &UserLog,
    m: &MotionConfig,
    anchored: bool,
    axes: Option<&BuildingAxes>,
) -> Result<Track> {
    let use_tango = uses_tango(log, m);
    if anchored && log.ground_truth.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no ground-truth waypoint to anchor the track at",
            log.source.display()
        )));
    }
    let mut track = if use_tango {
        super::tango::track(log, &m.tango_noise)?
    } else {
        let pdr = Pdr {
            step_length: m.step_length,
            axes: axes.copied(),
            ..Default::default()
        };
        pdr.track(log, Pose2::IDENTITY, &m.pdr_noise)?
    };
    if anchored {
        // Move the whole track so its first node sits on the anchor (headings are kept: the compass's
        // for the step counter, the odometry's own for Tango-style tracks).
        if let (Some(first), Some(a)) = (track.nodes.first().copied(), anchor(log, &track)) {
            translate(&mut track, a[0] - first.pose.x, a[1] - first.pose.y);
        }
    }
    Ok(track)
}

/// Moves a track (its nodes and dense poses) by `(dx, dy)`.
pub fn translate(track: &mut Track, dx: f64, dy: f64) {
    for n in &mut track.nodes {
        n.pose = Pose2::new(n.pose.x + dx, n.pose.y + dy, n.pose.theta);
    }
    for d in &mut track.dense {
        d.1 = Pose2::new(d.1.x + dx, d.1.y + dy, d.1.theta);
    }
}
