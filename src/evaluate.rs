//! Accuracy against ground truth: error statistics (the paper's mean, std, max, median, plus RMSE and
//! p90) and the dead-reckoning evaluation at surveyed waypoints.
use crate::dataset::{Dataset, UserLog};
use crate::motion::{interpolate_pose, MotionNoise, Pdr, Track};
use crate::variables::Pose2;
use serde::Serialize;

/// Summary of a set of position errors, metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ErrorStats {
    pub count: usize,
    pub mean: f64,
    pub std: f64,
    pub median: f64,
    pub p90: f64,
    pub max: f64,
    pub rmse: f64,
}

impl ErrorStats {
    pub fn from_errors(errors: &[f64]) -> Self {
        if errors.is_empty() {
            return ErrorStats::default();
        }
        let n = errors.len() as f64;
        let mean = errors.iter().sum::<f64>() / n;
        let var = errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / n;
        let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        let mut s = errors.to_vec();
        s.sort_by(f64::total_cmp);
        ErrorStats {
            count: errors.len(),
            mean,
            std: var.sqrt(),
            median: quantile(&s, 0.5),
            p90: quantile(&s, 0.9),
            max: s[s.len() - 1],
            rmse,
        }
    }
}

/// Linear-interpolated quantile of sorted values.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    sorted[lo] + (pos - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Dead reckoning of one walk against its waypoints.
#[derive(Clone, Debug, Serialize)]
pub struct WalkPdr {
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
    pub protocol: String,
    pub walks: Vec<WalkPdr>,
    /// Walks that could not be dead-reckoned, with the reason.
    pub skipped: Vec<String>,
    pub errors: ErrorStats,
    /// PDR distance / waypoint polyline length: median and interquartile range over walks.
    pub distance_ratio_median: f64,
    pub distance_ratio_q1: f64,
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn statistics_by_value() {
        let s = ErrorStats::from_errors(&[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(s.count, 4);
        assert_eq!(s.mean, 2.5);
        assert_eq!(s.median, 2.5);
        assert_eq!(s.max, 4.0);
        assert!((s.std - 1.25f64.sqrt()).abs() < 1e-12);
        assert!((s.rmse - 7.5f64.sqrt()).abs() < 1e-12);
        assert!((s.p90 - 3.7).abs() < 1e-12);
        assert_eq!(ErrorStats::from_errors(&[]).count, 0);
    }
}
