//! Relative pose error (RPE) over fixed travelled distances, as evo's `evo_rpe --delta D --delta_unit m
//! --all_pairs` defines it, on ground truth that has positions only: for every ground-truth sample `i`
//! of a walk and the first later sample `j` at least `D` metres further along the truth,
//!
//! `e_t = |(p_j - p_i) - (g_j - g_i)|` (m) and `e_h = |angle(p_j - p_i) - angle(g_j - g_i)|` (degrees),
//!
//! with `p` the estimate (or the raw odometry) interpolated at the samples' times, after the same
//! alignment as the absolute error. The truth has no orientation, so displacements are compared in the
//! world frame rather than in pose `i`'s: the heading term is the error in the direction of travel.
use super::{timed_poses, Accuracy, ErrorStats};
use crate::dataset::UserLog;
use crate::stages::motion::{interpolate_pose, Track};
use rfslam_graph::variables::{wrap_angle, Pose2};
use serde::Serialize;

/// A displacement shorter than this has no direction worth comparing, m.
const MIN_HEADING_BASELINE: f64 = 0.5;

/// The RPE over one travelled distance.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct RelativeError {
    /// `D`, metres travelled along the truth.
    pub delta: f64,
    /// Sample pairs `(i, j)`.
    pub pairs: usize,
    /// Translation error of the estimate, m.
    pub estimate: ErrorStats,
    /// Translation error of the raw odometry, m.
    pub odometry: ErrorStats,
    /// Heading-of-travel error of the estimate, degrees.
    pub estimate_heading: ErrorStats,
    /// Heading-of-travel error of the raw odometry, degrees.
    pub odometry_heading: ErrorStats,
}

/// One ground-truth sample with the estimate and the odometry there (aligned).
struct Sample {
    /// Metres along the truth since the walk's first sample.
    along: f64,
    truth: [f64; 2],
    estimate: [f64; 2],
    odometry: [f64; 2],
}

/// `b - a`.
fn displacement(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [b[0] - a[0], b[1] - a[1]]
}

/// The RPE at each of `deltas`, after `acc`'s alignments (the same `tracks`, `estimate` and `logs`).
pub fn relative_errors(
    tracks: &[Track],
    estimate: &[Vec<Pose2>],
    logs: &[&UserLog],
    acc: &Accuracy,
    deltas: &[f64],
) -> Vec<RelativeError> {
    // Per walk, its ground-truth samples within its span.
    let mut walks: Vec<Vec<Sample>> = Vec::new();
    for (t, (track, log)) in tracks.iter().zip(logs).enumerate() {
        let (est, odo) = timed_poses(track, &estimate[t]);
        let mut samples = Vec::new();
        let mut length = 0.0;
        let mut last: Option<[f64; 2]> = None;
        for g in &log.ground_truth {
            let (Some(e), Some(o)) = (interpolate_pose(&est, g.t), interpolate_pose(&odo, g.t))
            else {
                continue;
            };
            if let Some(l) = last {
                length += (g.x - l[0]).hypot(g.y - l[1]);
            }
            last = Some([g.x, g.y]);
            samples.push(Sample {
                along: length,
                truth: [g.x, g.y],
                estimate: acc.estimate_alignment.transform_point([e.x, e.y]),
                odometry: acc.odometry_alignment.transform_point([o.x, o.y]),
            });
        }
        walks.push(samples);
    }
    deltas
        .iter()
        .map(|&delta| {
            let (mut et, mut ot, mut eh, mut oh) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            for s in &walks {
                for i in 0..s.len() {
                    let Some(j) = (i + 1..s.len()).find(|&j| s[j].along - s[i].along >= delta)
                    else {
                        break;
                    };
                    let (a, b) = (&s[i], &s[j]);
                    let g = displacement(a.truth, b.truth);
                    let e = displacement(a.estimate, b.estimate);
                    let o = displacement(a.odometry, b.odometry);
                    et.push((e[0] - g[0]).hypot(e[1] - g[1]));
                    ot.push((o[0] - g[0]).hypot(o[1] - g[1]));
                    if g[0].hypot(g[1]) >= MIN_HEADING_BASELINE {
                        let angle = |v: [f64; 2]| v[1].atan2(v[0]);
                        let off = |v: [f64; 2]| wrap_angle(angle(v) - angle(g)).abs().to_degrees();
                        eh.push(off(e));
                        oh.push(off(o));
                    }
                }
            }
            RelativeError {
                delta,
                pairs: et.len(),
                estimate: ErrorStats::from_errors(&et),
                odometry: ErrorStats::from_errors(&ot),
                estimate_heading: ErrorStats::from_errors(&eh),
                odometry_heading: ErrorStats::from_errors(&oh),
            }
        })
        .collect()
}

/// A markdown table of the RPE rows.
pub fn table(rows: &[RelativeError]) -> String {
    let mut s = String::from(
        "| D (m) | pairs | estimate RPE (m) mean / median / RMSE | odometry RPE (m) | estimate heading (deg) median | odometry heading (deg) median |\n|---|---|---|---|---|---|\n",
    );
    for r in rows {
        s += &format!(
            "| {} | {} | {:.2} / {:.2} / {:.2} | {:.2} / {:.2} / {:.2} | {:.1} | {:.1} |\n",
            r.delta,
            r.pairs,
            r.estimate.mean,
            r.estimate.median,
            r.estimate.rmse,
            r.odometry.mean,
            r.odometry.median,
            r.odometry.rmse,
            r.estimate_heading.median,
            r.odometry_heading.median
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::GroundTruth;
    use crate::stages::motion::Node;

    /// A walk east along y = 0 at 1 m/s, its estimate off by a 10 % stretch: over D metres the
    /// translation error is 0.1 D and the heading error 0.
    #[test]
    fn a_stretched_walk_errs_in_proportion_to_the_distance() {
        let nodes: Vec<Node> = (0..=20)
            .map(|k| Node {
                t: k as f64,
                scan: k,
                pose: Pose2::new(1.1 * k as f64, 0.0, 0.0),
                distance: 1.1 * k as f64,
            })
            .collect();
        let track = Track {
            nodes,
            ..Default::default()
        };
        let log = UserLog {
            ground_truth: (0..=20)
                .map(|k| GroundTruth {
                    t: k as f64,
                    x: k as f64,
                    y: 0.0,
                })
                .collect(),
            ..Default::default()
        };
        let est: Vec<Pose2> = track.nodes.iter().map(|n| n.pose).collect();
        let (tracks, estimate) = ([track], [est]);
        let acc = super::super::accuracy(&tracks, &estimate, &[&log], false).unwrap();
        let r = relative_errors(&tracks, &estimate, &[&log], &acc, &[5.0, 10.0]);
        assert_eq!(r[0].pairs, 16);
        assert!(
            (r[0].estimate.mean - 0.5).abs() < 1e-9,
            "{:?}",
            r[0].estimate
        );
        assert!((r[1].estimate.max - 1.0).abs() < 1e-9);
        assert_eq!(r[1].pairs, 11);
        assert!(r[0].estimate_heading.max < 1e-9);
    }
}
