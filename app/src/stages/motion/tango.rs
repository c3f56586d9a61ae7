//! Tango-style (visual-inertial) odometry: poses are taken as given, nodes are the poses interpolated
//! at the scan times, and odometry edges the relative transforms between consecutive nodes.
use super::{interpolate_pose, MotionNoise, Node, Track};
use crate::dataset::UserLog;
use crate::error::{Error, Result};

/// Builds a track from a log's odometry poses. Scans outside the odometry's time span get no node (a
/// warning counts them).
pub fn track(log: &UserLog, noise: &MotionNoise) -> Result<Track> {
    if log.odometry.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no Tango-style odometry poses (motion.source = \"tango\" needs them; \"step\" or \"auto\" counts steps from the accelerometer instead)",
            log.source.display()
        )));
    }
    if log.odometry.len() < 2 {
        return Err(Error::Invalid(format!(
            "{}: needs at least two odometry poses, has one",
            log.source.display()
        )));
    }
    let series: Vec<_> = log.odometry.iter().map(|p| (p.t, p.pose)).collect();
    // Distance along the dense odometry, for node distances.
    let mut along = vec![0.0];
    for w in series.windows(2) {
        let d = ((w[1].1.x - w[0].1.x).powi(2) + (w[1].1.y - w[0].1.y).powi(2)).sqrt();
        along.push(along.last().unwrap() + d);
    }
    let mut t = Track {
        user: log.name.clone(),
        dense: series.clone(),
        ..Default::default()
    };
    let mut outside = 0;
    for (k, scan) in log.scans.iter().enumerate() {
        match interpolate_pose(&series, scan.t) {
            Some(pose) => {
                let j = series
                    .partition_point(|s| s.0 <= scan.t)
                    .clamp(1, series.len() - 1);
                let (a, b) = (&series[j - 1], &series[j]);
                let f = if b.0 > a.0 {
                    ((scan.t - a.0) / (b.0 - a.0)).clamp(0.0, 1.0)
                } else {
                    1.0
                };
                let distance = along[j - 1] + f * (along[j] - along[j - 1]);
                t.nodes.push(Node {
                    t: scan.t,
                    scan: k,
                    pose,
                    distance,
                });
            }
            None => outside += 1,
        }
    }
    if outside > 0 {
        t.warnings.push(format!(
            "{}: {outside} scan(s) outside the odometry's time span have no node",
            log.source.display()
        ));
    }
    t.connect(noise)
        .map_err(|e| Error::Invalid(format!("{}: {e}", log.source.display())))?;
    Ok(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::{Scan, TimedPose};
    use rfslam_graph::variables::Pose2;

    #[test]
    fn nodes_at_scan_times_and_relative_edges() {
        let odometry: Vec<TimedPose> = (0..=10)
            .map(|k| TimedPose {
                t: k as f64,
                pose: Pose2::new(k as f64, 0.0, 0.1 * k as f64),
            })
            .collect();
        let scans = vec![
            Scan {
                t: -1.0,
                readings: vec![],
            },
            Scan {
                t: 2.5,
                readings: vec![],
            },
            Scan {
                t: 7.0,
                readings: vec![],
            },
        ];
        let log = UserLog {
            name: "u".into(),
            odometry,
            scans,
            ..Default::default()
        };
        let tr = track(&log, &MotionNoise::TANGO).unwrap();
        assert_eq!(tr.nodes.len(), 2);
        assert_eq!(tr.nodes[0].scan, 1);
        assert!(
            (tr.nodes[0].pose.x - 2.5).abs() < 1e-12
                && (tr.nodes[0].pose.theta - 0.25).abs() < 1e-12
        );
        assert!((tr.nodes[1].distance - 7.0).abs() < 1e-12);
        let z = tr.edges[0].measurement;
        let expect = tr.nodes[0].pose.between(&tr.nodes[1].pose);
        assert_eq!(z, expect);
        assert!(tr.warnings[0].contains("1 scan(s) outside"));
        // Larger motions get less information.
        let small = MotionNoise::TANGO.information(1.0, 0.0).unwrap().matrix()[(0, 0)];
        let large = MotionNoise::TANGO.information(10.0, 0.0).unwrap().matrix()[(0, 0)];
        assert!(large < small);
    }
}
