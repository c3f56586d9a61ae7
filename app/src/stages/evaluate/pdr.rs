//! The dead-reckoning evaluation at surveyed waypoints, and building axes learned from dead reckoning.
use super::{quantile, ErrorStats};
use crate::dataset::{Dataset, UserLog};
use crate::stages::motion::{interpolate_pose, MotionNoise, Pdr, Track};
use rfslam_graph::variables::Pose2;
use serde::Serialize;

/// Dead reckoning of one walk against its waypoints.
#[derive(Clone, Debug, Serialize)]
pub struct WalkPdr {
    /// The walk's (user's) name.
    pub walk: String,
    /// Errors at every waypoint after the first (the start is placed on the first), metres.
    pub errors: Vec<f64>,
    /// Distance walked by PDR between the first and last waypoint times, metres.
    pub pdr_distance: f64,
    /// Length of the waypoint polyline, metres.
    pub truth_distance: f64,
}

/// PDR of a floor against its waypoints.
#[derive(Clone, Debug, Serialize)]
pub struct PdrEvaluation {
    /// How the errors were measured, in words.
    pub protocol: String,
    /// Each walk with at least two waypoints.
    pub walks: Vec<WalkPdr>,
    /// Walks that could not be dead-reckoned, with the reason.
    pub skipped: Vec<String>,
    /// Errors at the later waypoints of all walks together, m.
    pub errors: ErrorStats,
    /// PDR distance / waypoint polyline length: median and interquartile range over walks.
    pub distance_ratio_median: f64,
    /// The first quartile of that ratio.
    pub distance_ratio_q1: f64,
    /// The third quartile of that ratio.
    pub distance_ratio_q3: f64,
}

/// Places each walk's start at its first waypoint (heading from the compass), dead-reckons it and
/// measures the error at each later waypoint (track interpolated at the waypoint time).
pub fn pdr_at_waypoints(ds: &Dataset, pdr: &Pdr) -> PdrEvaluation {
    let mut walks = Vec::new();
    let mut skipped = Vec::new();
    for log in &ds.users {
        match walk_pdr(log, pdr) {
            Ok(Some(w)) => walks.push(w),
            Ok(None) => skipped.push(format!("{}: fewer than two waypoints", log.name)),
            Err(e) => skipped.push(format!("{}: {e}", log.name)),
        }
    }
    let all: Vec<f64> = walks
        .iter()
        .flat_map(|w| w.errors.iter().copied())
        .collect();
    let mut ratios: Vec<f64> = walks
        .iter()
        .filter(|w| w.truth_distance > 1.0)
        .map(|w| w.pdr_distance / w.truth_distance)
        .collect();
    ratios.sort_by(f64::total_cmp);
    PdrEvaluation {
        protocol:
            "start at the first waypoint, heading from the compass; error at every later waypoint, \
                   track interpolated at the waypoint time; no other ground truth used"
                .into(),
        walks,
        skipped,
        errors: ErrorStats::from_errors(&all),
        distance_ratio_median: quantile(&ratios, 0.5),
        distance_ratio_q1: quantile(&ratios, 0.25),
        distance_ratio_q3: quantile(&ratios, 0.75),
    }
}

/// The walking directions of the floor's walks dead-reckoned with `pdr` (`crate::stages::motion::axes`), or why
/// there are none.
pub fn learn_building_axes(
    ds: &Dataset,
    pdr: &Pdr,
    gate: f64,
    min_strength: f64,
) -> Result<crate::stages::motion::BuildingAxes, String> {
    let tracks: Vec<Track> = ds
        .users
        .iter()
        .filter_map(|log| pdr.track(log, Pose2::IDENTITY, &MotionNoise::PDR).ok())
        .collect();
    crate::stages::motion::BuildingAxes::learn_checked(&tracks, gate, min_strength)
}

fn walk_pdr(log: &UserLog, pdr: &Pdr) -> crate::Result<Option<WalkPdr>> {
    let gt = &log.ground_truth;
    if gt.len() < 2 {
        return Ok(None);
    }
    let start = Pose2::new(gt[0].x, gt[0].y, 0.0);
    let mut log = log.clone();
    // Dead reckoning starts at the first waypoint's time.
    log.accelerometer.retain(|a| a.t >= gt[0].t);
    let track: Track = pdr.track(&log, start, &MotionNoise::PDR)?;
    let errors = gt[1..]
        .iter()
        .filter_map(|w| {
            let p =
                interpolate_pose(&track.dense, w.t).or_else(|| track.dense.last().map(|d| d.1))?;
            Some(((p.x - w.x).powi(2) + (p.y - w.y).powi(2)).sqrt())
        })
        .collect();
    let truth_distance = gt
        .windows(2)
        .map(|w| ((w[1].x - w[0].x).powi(2) + (w[1].y - w[0].y).powi(2)).sqrt())
        .sum();
    let t_end = gt[gt.len() - 1].t;
    let pdr_distance = track
        .dense
        .windows(2)
        .filter(|w| w[1].0 <= t_end)
        .map(|w| ((w[1].1.x - w[0].1.x).powi(2) + (w[1].1.y - w[0].1.y).powi(2)).sqrt())
        .sum();
    Ok(Some(WalkPdr {
        walk: log.name.clone(),
        errors,
        pdr_distance,
        truth_distance,
    }))
}
