//! Accuracy against ground truth: error statistics (the paper's mean, std, max, median, plus RMSE and
//! p90), the run's accuracy (`accuracy`), the dead-reckoning evaluation at surveyed waypoints (`pdr`),
//! how the walks overlap (`overlap`), loop precision (`loops`) and relative errors (`relative`).
use crate::dataset::UserLog;
use crate::stages::motion::{interpolate_pose, Track};
use rfslam_graph::variables::Pose2;
use serde::Serialize;

pub mod loops;
mod overlap;
mod pdr;
pub mod relative;
pub use overlap::{overlap_groups, Overlap, PlacementScore};
pub use overlap::{MIN_NODES as OVERLAP_MIN_NODES, RADIUS as OVERLAP_RADIUS};
pub use pdr::{learn_building_axes, pdr_at_waypoints, PdrEvaluation, WalkPdr};

/// Summary of a set of position errors, metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
#[serde(into = "StatsFile", from = "StatsFile")]
pub struct ErrorStats {
    /// Number of errors (all figures are 0 when there are none, and `null` in report.json: a median of
    /// nothing does not exist).
    pub count: usize,
    /// Mean error, m.
    pub mean: f64,
    /// Standard deviation of the errors (population, over `count`), m.
    pub std: f64,
    /// Median error, m.
    pub median: f64,
    /// 90th percentile of the errors (linearly interpolated), m.
    pub p90: f64,
    /// Largest error, m.
    pub max: f64,
    /// Root mean square error, m.
    pub rmse: f64,
}

/// [`ErrorStats`] as a report holds them: the figures of no errors are `null`.
#[derive(Serialize, serde::Deserialize)]
struct StatsFile {
    count: usize,
    mean: Option<f64>,
    std: Option<f64>,
    median: Option<f64>,
    p90: Option<f64>,
    max: Option<f64>,
    rmse: Option<f64>,
}

impl From<ErrorStats> for StatsFile {
    fn from(e: ErrorStats) -> Self {
        let some = |v: f64| (e.count > 0).then_some(v);
        StatsFile {
            count: e.count,
            mean: some(e.mean),
            std: some(e.std),
            median: some(e.median),
            p90: some(e.p90),
            max: some(e.max),
            rmse: some(e.rmse),
        }
    }
}

impl From<StatsFile> for ErrorStats {
    fn from(f: StatsFile) -> Self {
        let v = |v: Option<f64>| v.unwrap_or(0.0);
        ErrorStats {
            count: f.count,
            mean: v(f.mean),
            std: v(f.std),
            median: v(f.median),
            p90: v(f.p90),
            max: v(f.max),
            rmse: v(f.rmse),
        }
    }
}

impl ErrorStats {
    /// `name: median M m, RMSE R m`, a plot's legend entry.
    pub fn legend(&self, name: &str) -> String {
        format!(
            "{name}: median {:.2} m, RMSE {:.2} m",
            self.median, self.rmse
        )
    }

    /// The statistics of `errors` (m); all zero when it is empty.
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

/// Poses with their times, as [`interpolate_pose`] reads them.
pub(crate) type TimedPoses = Vec<(f64, Pose2)>;

/// A track's estimate and odometry as `(time, pose)` at its nodes, ready for [`interpolate_pose`].
pub(crate) fn timed_poses(track: &Track, estimate: &[Pose2]) -> (TimedPoses, TimedPoses) {
    let est = track
        .nodes
        .iter()
        .zip(estimate)
        .map(|(n, p)| (n.t, *p))
        .collect();
    let odo = track.nodes.iter().map(|n| (n.t, n.pose)).collect();
    (est, odo)
}

/// Ground truth at time `t`, interpolated linearly between the two surrounding samples; `None` outside
/// the ground truth's span.
pub fn ground_truth_at(gt: &[crate::dataset::GroundTruth], t: f64) -> Option<[f64; 2]> {
    let (first, last) = (gt.first()?, gt.last()?);
    if t < first.t || t > last.t {
        return None;
    }
    let k = gt
        .partition_point(|g| g.t <= t)
        .clamp(1, gt.len().max(2) - 1);
    if gt.len() == 1 {
        return Some([first.x, first.y]);
    }
    let (a, b) = (gt[k - 1], gt[k]);
    let f = if b.t > a.t {
        (t - a.t) / (b.t - a.t)
    } else {
        1.0
    };
    Some([a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)])
}

/// One user's figures.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct UserAccuracy {
    /// The user's name.
    pub user: String,
    /// Errors of the estimate at the user's ground-truth samples, m.
    pub estimate: ErrorStats,
    /// Errors of the raw odometry at the same samples, m.
    pub odometry: ErrorStats,
}

/// The estimate's errors after a similarity alignment, and the scale it took (ground truth over map).
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct ScaledAccuracy {
    /// The similarity transform's scale.
    pub scale: f64,
    /// Errors of the similarity-aligned estimate, m.
    pub errors: ErrorStats,
}

/// Accuracy of the estimate and of the raw odometry against ground truth.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Accuracy {
    /// How the errors were measured (which samples, which alignment), in words.
    pub protocol: String,
    /// Errors of the estimate at every ground-truth sample within a track's time span, m.
    pub estimate: ErrorStats,
    /// Errors of the raw odometry at the same samples, m.
    pub odometry: ErrorStats,
    /// Raw odometry moved, walk by walk, by the translation that best fits that walk's own ground truth:
    /// it uses the ground truth, so it is a lower bound a SLAM estimate should approach.
    pub odometry_oracle_translation: ErrorStats,
    /// With `motion.building_axes`: the raw odometry with the compass headings as measured (`odometry`
    /// then has them snapped to the floor's walking directions).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub odometry_measured_headings: Option<ErrorStats>,
    /// With `frames.enabled`: the raw odometry is in the frames the WiFi alignment turned it into.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub odometry_frames_aligned: bool,
    /// Each user's errors, for users with ground truth within their track's span.
    pub per_user: Vec<UserAccuracy>,
    /// With an alignment, a diagnostic: the estimate aligned by a similarity transform (one scale as
    /// well). A common start (or WiFi alone) cannot observe the map's common scale, which is the tracks'
    /// mean odometry scale; this shows how much of the error it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimate_scaled: Option<ScaledAccuracy>,
    /// The rigid transform applied to the estimate (estimate frame to ground truth); the identity when
    /// no alignment is made.
    pub estimate_alignment: Pose2,
    /// The rigid transform applied to the raw odometry (odometry frame to ground truth); the identity
    /// when no alignment is made.
    pub odometry_alignment: Pose2,
    /// Error at each ground-truth sample, `(track, estimate error, odometry error)`.
    #[serde(skip)]
    pub errors: Vec<(usize, f64, f64)>,
}

impl Accuracy {
    /// The raw dead reckoning, compass as measured (the snapped one when it was not snapped).
    pub fn raw(&self) -> &ErrorStats {
        self.odometry_measured_headings
            .as_ref()
            .unwrap_or(&self.odometry)
    }

    /// The accuracy as a markdown table (the estimate, its similarity-aligned diagnostic, the raw
    /// odometry rows), then each user's line when there are at most 12.
    pub fn table(&self) -> String {
        let a = self;
        let mut out: Vec<String> = Vec::new();
        out.push(format!("accuracy ({}):", a.protocol));
        out.push("| estimate | mean +/- std | max / median | p90 | RMSE | samples |".into());
        out.push("|---|---|---|---|---|---|".into());
        let scaled_name = a.estimate_scaled.as_ref().map(|s| {
            format!(
                "C-SLAM-RF, similarity-aligned (scale {:.4}; diagnostic)",
                s.scale
            )
        });
        let rows = [
            ("C-SLAM-RF", Some(&a.estimate)),
            (
                scaled_name.as_deref().unwrap_or(""),
                a.estimate_scaled.as_ref().map(|s| &s.errors),
            ),
            (a.odometry_label(), Some(&a.odometry)),
            (
                "raw odometry, compass headings as measured",
                a.odometry_measured_headings.as_ref(),
            ),
            (
                "raw odometry, per-walk oracle translation",
                Some(&a.odometry_oracle_translation),
            ),
        ];
        for (name, e) in rows.into_iter().filter_map(|(n, e)| Some((n, e?))) {
            out.push(format!(
                "| {name} | {:.2} +/- {:.2} | {:.2} / {:.2} | {:.2} | {:.2} | {} |",
                e.mean, e.std, e.max, e.median, e.p90, e.rmse, e.count
            ));
        }
        if a.per_user.len() <= 12 {
            for u in &a.per_user {
                out.push(format!(
                    "  {}: estimate {:.2} +/- {:.2} (max {:.2}), odometry {:.2} +/- {:.2} (max {:.2})",
                    u.user,
                    u.estimate.mean,
                    u.estimate.std,
                    u.estimate.max,
                    u.odometry.mean,
                    u.odometry.std,
                    u.odometry.max
                ));
            }
        }
        let mut text = out.join("\n");
        text.push('\n');
        text
    }

    /// What the `odometry` row is: the raw odometry, with its headings snapped or its frames aligned.
    pub fn odometry_label(&self) -> &'static str {
        if self.odometry_measured_headings.is_some() {
            "raw odometry, headings snapped to the building axes"
        } else if self.odometry_frames_aligned {
            "raw odometry, frames aligned by WiFi"
        } else {
            "raw odometry"
        }
    }
}

/// Position error at every ground-truth sample inside a track's time span (the estimate and the raw
/// odometry interpolated at the sample's time), for the estimate and the raw odometry. With `align`,
/// after one rigid SE(2) alignment of all users together (least squares), the odometry aligned the same
/// way on its own; without, in the ground truth's frame as they are. `None` without ground truth.
pub fn accuracy(
    tracks: &[Track],
    estimate: &[Vec<Pose2>],
    logs: &[&UserLog],
    align: bool,
) -> Option<Accuracy> {
    let mut est_pts = Vec::new();
    let mut odo_pts = Vec::new();
    let mut gt_pts = Vec::new();
    let mut owner = Vec::new();
    for (t, (track, log)) in tracks.iter().zip(logs).enumerate() {
        let (est, odo) = timed_poses(track, &estimate[t]);
        for g in &log.ground_truth {
            if let (Some(e), Some(o)) = (interpolate_pose(&est, g.t), interpolate_pose(&odo, g.t)) {
                est_pts.push([e.x, e.y]);
                odo_pts.push([o.x, o.y]);
                gt_pts.push([g.x, g.y]);
                owner.push(t);
            }
        }
    }
    // An alignment needs two points; measuring as is, one.
    if gt_pts.len() < if align { 2 } else { 1 } {
        return None;
    }
    let (ae, ao) = if align {
        (
            crate::stages::turning::icp::best_rigid_transform(&est_pts, &gt_pts),
            crate::stages::turning::icp::best_rigid_transform(&odo_pts, &gt_pts),
        )
    } else {
        (Pose2::IDENTITY, Pose2::IDENTITY)
    };
    let dist = |p: [f64; 2], g: &[f64; 2]| ((p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2)).sqrt();
    let errors: Vec<(usize, f64, f64)> = (0..gt_pts.len())
        .map(|i| {
            (
                owner[i],
                dist(ae.transform_point(est_pts[i]), &gt_pts[i]),
                dist(ao.transform_point(odo_pts[i]), &gt_pts[i]),
            )
        })
        .collect();
    let estimate_scaled = align.then(|| {
        let (t, scale) = crate::stages::turning::icp::best_similarity_transform(&est_pts, &gt_pts);
        let e: Vec<f64> = est_pts
            .iter()
            .zip(&gt_pts)
            .map(|(p, g)| dist(t.transform_point([scale * p[0], scale * p[1]]), g))
            .collect();
        ScaledAccuracy {
            scale,
            errors: ErrorStats::from_errors(&e),
        }
    });
    // The oracle: per track, the mean offset from its odometry to its ground truth.
    let mut oracle = Vec::with_capacity(gt_pts.len());
    for t in 0..tracks.len() {
        let idx: Vec<usize> = (0..gt_pts.len()).filter(|&i| owner[i] == t).collect();
        if idx.is_empty() {
            continue;
        }
        let n = idx.len() as f64;
        let dx = idx
            .iter()
            .map(|&i| gt_pts[i][0] - odo_pts[i][0])
            .sum::<f64>()
            / n;
        let dy = idx
            .iter()
            .map(|&i| gt_pts[i][1] - odo_pts[i][1])
            .sum::<f64>()
            / n;
        oracle.extend(
            idx.iter()
                .map(|&i| dist([odo_pts[i][0] + dx, odo_pts[i][1] + dy], &gt_pts[i])),
        );
    }
    let per_user = tracks
        .iter()
        .enumerate()
        .filter_map(|(t, tr)| {
            let e: Vec<f64> = errors.iter().filter(|n| n.0 == t).map(|n| n.1).collect();
            let o: Vec<f64> = errors.iter().filter(|n| n.0 == t).map(|n| n.2).collect();
            (!e.is_empty()).then(|| UserAccuracy {
                user: tr.user.clone(),
                estimate: ErrorStats::from_errors(&e),
                odometry: ErrorStats::from_errors(&o),
            })
        })
        .collect();
    let e: Vec<f64> = errors.iter().map(|n| n.1).collect();
    let o: Vec<f64> = errors.iter().map(|n| n.2).collect();
    let protocol = if align {
        "position error at every ground-truth sample within a track's time span (estimate and odometry interpolated at its time), \
         after one rigid SE(2) alignment of all users together (least squares); the raw odometry is aligned the same way on its own"
    } else {
        "position error at every ground-truth sample within a track's time span (estimate and odometry interpolated at its time), \
         in the ground truth's frame with no alignment"
    };
    Some(Accuracy {
        protocol: protocol.into(),
        estimate: ErrorStats::from_errors(&e),
        odometry: ErrorStats::from_errors(&o),
        odometry_oracle_translation: ErrorStats::from_errors(&oracle),
        odometry_measured_headings: None,
        odometry_frames_aligned: false,
        per_user,
        estimate_scaled,
        estimate_alignment: ae,
        odometry_alignment: ao,
        errors,
    })
}

#[cfg(test)]
mod tests;
