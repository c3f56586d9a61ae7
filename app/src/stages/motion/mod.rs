//! Motion: from a user's log to a track of graph nodes (one per WiFi scan) with odometry between them.
//! Two sources, as the paper: step-counter PDR (accelerometer + compass) and Tango-style poses.
pub mod axes;
pub mod noise;
pub mod pdr;
pub mod step_counter;
pub mod tango;
pub mod track;

pub use crate::config::{MotionConfig, MotionNoise, MotionSource, StepLength};
pub use axes::BuildingAxes;
pub use pdr::Pdr;
pub use step_counter::{StepCounter, StepDetection};
pub use track::{translate, uses_tango, walk_track};

use rfslam_graph::noise::Information;
use rfslam_graph::variables::Pose2;
use serde::{Deserialize, Serialize};

/// A graph node: the user's pose when a scan was taken.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    /// Time of the scan, s (the log's clock).
    pub t: f64,
    /// Index of the scan in the user's log.
    pub scan: usize,
    /// Pose in the track's odometry frame.
    pub pose: Pose2,
    /// Distance travelled along the track since its start, metres.
    pub distance: f64,
}

/// An odometry measurement between consecutive nodes `k` and `k + 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryEdge {
    /// Index of the edge's first node `k`.
    pub from: usize,
    /// The motion from node `k` to `k + 1` in node `k`'s frame (m, rad).
    pub measurement: Pose2,
    /// Its information matrix (inverse covariance) from the motion noise model.
    pub information: Information,
}

/// One user's motion: nodes at scan times, odometry edges between consecutive nodes, and the dense
/// trajectory (every step or odometry pose) for turning matching and plots.
#[derive(Clone, Debug, Default)]
pub struct Track {
    /// The user's name (the log's).
    pub user: String,
    /// One node per scan, in time order.
    pub nodes: Vec<Node>,
    /// The odometry edges, edge `k` from node `k` to `k + 1`.
    pub edges: Vec<OdometryEdge>,
    /// Every step's or odometry sample's pose with its time (s), in the odometry frame.
    pub dense: Vec<(f64, Pose2)>,
    /// What went wrong but did not stop the track, for the report.
    pub warnings: Vec<String>,
}

impl Track {
    /// Builds odometry edges between consecutive nodes from their poses and travelled distances. Fails,
    /// naming the two nodes' times, when a relative motion is not finite (positions so large their
    /// differences overflow) or the noise model gives it no positive variance.
    pub fn connect(&mut self, noise: &MotionNoise) -> std::result::Result<(), String> {
        self.edges = self
            .nodes
            .windows(2)
            .enumerate()
            .map(|(k, w)| {
                let z = w[0].pose.between(&w[1].pose);
                let distance = w[1].distance - w[0].distance;
                let finite = z.x.is_finite() && z.y.is_finite() && z.theta.is_finite();
                let information = noise
                    .information(distance, z.theta.abs())
                    .filter(|_| finite && distance.is_finite())
                    .ok_or_else(|| {
                        format!(
                            "the motion from t = {} to t = {} is not finite or has no positive variance \
                             (positions too large, or a noise model without constant terms)",
                            w[0].t, w[1].t
                        )
                    })?;
                Ok(OdometryEdge {
                    from: k,
                    measurement: z,
                    information,
                })
            })
            .collect::<std::result::Result<_, String>>()?;
        Ok(())
    }

    /// Total distance travelled, metres.
    pub fn length(&self) -> f64 {
        self.nodes.last().map_or(0.0, |n| n.distance)
    }
}

/// Interpolates a pose series (sorted by time) at `t`: linear in position, on the circle in heading.
/// `None` outside the series' time span.
pub fn interpolate_pose(series: &[(f64, Pose2)], t: f64) -> Option<Pose2> {
    let first = series.first()?;
    let last = series.last()?;
    if t < first.0 || t > last.0 {
        return None;
    }
    let k = series.partition_point(|s| s.0 <= t);
    if k == 0 {
        return Some(first.1);
    }
    if k >= series.len() {
        return Some(last.1);
    }
    let (a, b) = (series[k - 1], series[k]);
    let span = b.0 - a.0;
    let f = if span > 0.0 { (t - a.0) / span } else { 1.0 };
    let dth = rfslam_graph::variables::wrap_angle(b.1.theta - a.1.theta);
    Some(Pose2::new(
        a.1.x + f * (b.1.x - a.1.x),
        a.1.y + f * (b.1.y - a.1.y),
        rfslam_graph::variables::wrap_angle(a.1.theta + f * dth),
    ))
}

/// Tracks for tests elsewhere.
#[cfg(test)]
pub(crate) mod test_tracks {
    use super::{MotionNoise, Node, Track};
    use rfslam_graph::variables::Pose2;

    /// The walk's track as a PDR would give it: the truth rotated by `rot` about the start, moved to
    /// start at the origin.
    pub(crate) fn pdr_track(truth: &[[f64; 2]], rot: f64) -> Track {
        let (s, c) = rot.sin_cos();
        let o = truth[0];
        let pts: Vec<[f64; 2]> = truth
            .iter()
            .map(|p| {
                let (x, y) = (p[0] - o[0], p[1] - o[1]);
                [c * x - s * y, s * x + c * y]
            })
            .collect();
        let nodes = pts
            .iter()
            .enumerate()
            .map(|(k, p)| {
                let next = pts[(k + 1).min(pts.len() - 1)];
                let prev = pts[k.saturating_sub(1)];
                let theta = (next[1] - prev[1]).atan2(next[0] - prev[0]);
                Node {
                    t: k as f64,
                    scan: k,
                    pose: Pose2::new(p[0], p[1], theta),
                    distance: k as f64,
                }
            })
            .collect();
        let mut track = Track {
            user: "walker".into(),
            nodes,
            edges: Vec::new(),
            dense: Vec::new(),
            warnings: Vec::new(),
        };
        track.connect(&MotionNoise::PDR).unwrap();
        track
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_track_whose_motion_overflows_is_an_error_naming_the_times() {
        let node = |t: f64, x: f64| Node {
            t,
            scan: 0,
            pose: Pose2::new(x, 0.0, 0.0),
            distance: x.abs(),
        };
        let mut track = Track {
            nodes: vec![
                node(0.0, 0.0),
                node(1.0, 1.0),
                node(2.0, 1e308),
                node(3.0, -1e308),
            ],
            ..Default::default()
        };
        let e = track.connect(&MotionNoise::TANGO).unwrap_err();
        assert!(e.contains("from t = 2 to t = 3"), "{e}");
        track.nodes.truncate(2);
        track.connect(&MotionNoise::TANGO).unwrap();
        assert_eq!(track.edges.len(), 1);
    }

    #[test]
    fn interpolates_poses() {
        let s = [
            (0.0, Pose2::new(0.0, 0.0, 3.0)),
            (2.0, Pose2::new(2.0, 4.0, -3.0)),
        ];
        let p = interpolate_pose(&s, 1.0).unwrap();
        assert!((p.x - 1.0).abs() < 1e-12 && (p.y - 2.0).abs() < 1e-12);
        assert!((p.theta.abs() - std::f64::consts::PI).abs() < 1e-9);
        assert_eq!(interpolate_pose(&s, 2.5), None);
    }
}
