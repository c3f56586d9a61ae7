//! The plots of a run folder (`plots/`): each walk over the floor, all walks with their loops, the
//! loops between their ends' true places, the variance model and the error distribution.
use super::{safe, write};
use crate::dataset::Dataset;
use crate::error::Result;
use crate::pipeline::PipelineResult;
use crate::plot::{Segments, Series, TrajectoryPlot, XyPlot, PALETTE};
use crate::stages::localize::LocalizedWalk;
use crate::stages::loops::LoopKind;
use rfslam_graph::variables::Pose2;
use std::path::Path;

/// `plots/`: each walk's own plot, all walks with their loops, the variance model and, with ground
/// truth, the error distribution.
pub(super) fn write_plots(r: &PipelineResult, ds: &Dataset, dir: &Path) -> Result<()> {
    let plots = super::subfolder(dir, "plots")?;
    let view = View::new(r, ds);
    for t in 0..r.motion.tracks.len() {
        let p = view.user_plot(r, ds, t);
        write(
            &plots.join(format!("user_{}.svg", safe(&r.motion.tracks[t].user))),
            &p.render(),
        )?;
    }
    for w in &r.localized {
        let p = view.localized_plot(r, w);
        write(
            &plots.join(format!("user_{}.svg", safe(&w.track.user))),
            &p.render(),
        )?;
    }
    write(
        &plots.join("all_users.svg"),
        &view.all_users_plot(r, ds).render(),
    )?;
    if let Some(p) = loops_plot(r, ds, &view.floor) {
        write(&plots.join("loops.svg"), &p.render())?;
    }
    write(
        &plots.join("variance_model.svg"),
        &variance_model_plot(r).render(),
    )?;
    if let Some(a) = r
        .evaluation
        .accuracy
        .as_ref()
        .filter(|a| !a.errors.is_empty())
    {
        write(&plots.join("errors.svg"), &error_plot(&ds.name, a).render())?;
    }
    Ok(())
}

/// How the plots draw: with ground truth, everything in its frame through the evaluation's alignments,
/// over the floor's outlines.
struct View {
    /// The estimate's alignment and the raw odometry's.
    estimate: Pose2,
    odometry: Pose2,
    floor: Vec<([f64; 2], [f64; 2])>,
    /// The floor plan's walkable area, when the run used one.
    area: Vec<[f64; 4]>,
}

impl View {
    fn new(r: &PipelineResult, ds: &Dataset) -> Self {
        let (estimate, odometry) = r
            .evaluation
            .accuracy
            .as_ref()
            .map_or((Pose2::IDENTITY, Pose2::IDENTITY), |a| {
                (a.estimate_alignment, a.odometry_alignment)
            });
        let floor = ds
            .floor_plan
            .as_ref()
            .map(|f| f.segments())
            .unwrap_or_default();
        let area = r.floor_plan.as_ref().map_or(Vec::new(), |p| p.area.runs());
        View {
            estimate,
            odometry,
            floor,
            area,
        }
    }

    fn moved(a: &Pose2, p: &[Pose2]) -> Vec<[f64; 2]> {
        p.iter().map(|q| a.transform_point([q.x, q.y])).collect()
    }

    /// The floor's outlines within 5 m of the plot's walks.
    fn floor_around(&self, p: &mut TrajectoryPlot) {
        if let Some([x0, y0, x1, y1]) = p.bounds() {
            let b = [x0 - 5.0, y0 - 5.0, x1 + 5.0, y1 + 5.0];
            p.background = crate::plot::clip_segments(&self.floor, b);
            p.area = self.area_in(b);
        }
    }

    /// One walk: ground truth, raw odometry and estimate.
    fn user_plot(&self, r: &PipelineResult, ds: &Dataset, t: usize) -> TrajectoryPlot {
        let tr = &r.motion.tracks[t];
        let log = &ds.users[r.motion.user_of_track[t]];
        let odo: Vec<Pose2> = tr.nodes.iter().map(|n| n.pose).collect();
        let mut p = TrajectoryPlot::new(&format!(
            "{}: ground truth, raw odometry and estimate",
            tr.user
        ));
        if !log.ground_truth.is_empty() {
            p.series.push(Series::new(
                "ground truth",
                "#222222",
                log.ground_truth.iter().map(|g| [g.x, g.y]).collect(),
            ));
        }
        p.series.push(
            Series::new("raw odometry", "#d62728", Self::moved(&self.odometry, &odo)).dashed(),
        );
        p.series.push(Series::new(
            "estimate",
            "#1f77b4",
            Self::moved(&self.estimate, &r.estimate.poses[t]),
        ));
        if let Some(c) = &r.estimate.covariances {
            p.segments.push(Segments::new(
                "95 % ellipses (solver.marginals)",
                "#1f77b4",
                self.ellipses(&r.estimate.poses[t], &c[t]),
            ));
        }
        self.floor_around(&mut p);
        p
    }

    /// The 95 % ellipse of every 5th node's position covariance, as short segments in the plot's frame.
    fn ellipses(&self, poses: &[Pose2], cov: &[[f64; 3]]) -> Vec<([f64; 2], [f64; 2])> {
        // chi2 with 2 degrees of freedom at 0.95.
        let k = 5.991f64.sqrt();
        let mut out = Vec::new();
        for (p, &[a, b, c]) in poses.iter().zip(cov).step_by(5) {
            if a <= 0.0 {
                continue;
            }
            // C = L L^T, so p + k L (cos, sin) traces the ellipse.
            let (l11, l21) = (a.sqrt(), b / a.sqrt());
            let l22 = (c - l21 * l21).max(0.0).sqrt();
            let at = |phi: f64| {
                let (s, co) = phi.sin_cos();
                let q = [p.x + k * l11 * co, p.y + k * (l21 * co + l22 * s)];
                self.estimate.transform_point(q)
            };
            let n = 24;
            for i in 0..n {
                let phi = |i: usize| std::f64::consts::TAU * i as f64 / n as f64;
                out.push((at(phi(i)), at(phi(i + 1))));
            }
        }
        out
    }

    /// A walk localised on the map, dashed in black, over the anchored walks' stretches around it: the
    /// map it was placed on.
    fn localized_plot(&self, r: &PipelineResult, w: &LocalizedWalk) -> TrajectoryPlot {
        let placed = Self::moved(&self.estimate, &w.placed.poses);
        let what = if r.joins.placement.is_some() {
            "localised on the placed walks' map (the WiFi pairs left it out)"
        } else {
            "localised on the map of the anchored walks (no waypoint)"
        };
        let mut p = TrajectoryPlot::new(&format!("{}: {what}", w.track.user));
        p.series
            .push(Series::new("localised on the map", "#000000", placed).dashed());
        if let Some([x0, y0, x1, y1]) = p.bounds() {
            let b = [x0 - 5.0, y0 - 5.0, x1 + 5.0, y1 + 5.0];
            let inside =
                |q: &[f64; 2]| q[0] >= b[0] && q[0] <= b[2] && q[1] >= b[1] && q[1] <= b[3];
            let mut named = false;
            for est in &r.estimate.poses {
                // Each stretch of the walk inside the box.
                let pts = Self::moved(&self.estimate, est);
                for run in pts.split(|q| !inside(q)).filter(|run| run.len() >= 2) {
                    let name = match (named, r.joins.placement.is_some()) {
                        (true, _) => "",
                        (false, true) => "placed walks (the map)",
                        (false, false) => "anchored walks (the map)",
                    };
                    named = true;
                    p.series
                        .insert(0, Series::new(name, "#9edae5", run.to_vec()));
                }
            }
            p.background = crate::plot::clip_segments(&self.floor, b);
            p.area = self.area_in(b);
        }
        p
    }

    /// The walkable area's rectangles clipped to the box `b`.
    fn area_in(&self, b: [f64; 4]) -> Vec<[f64; 4]> {
        (self.area.iter())
            .filter(|a| a[2] >= b[0] && a[0] <= b[2] && a[3] >= b[1] && a[1] <= b[3])
            .map(|a| {
                [
                    a[0].max(b[0]),
                    a[1].max(b[1]),
                    a[2].min(b[2]),
                    a[3].min(b[3]),
                ]
            })
            .collect()
    }

    /// Every walk's estimate over the floor, the walks localised on the map dashed in black (placed on
    /// the others, not solved with them), with the loops and chain links.
    fn all_users_plot(&self, r: &PipelineResult, ds: &Dataset) -> TrajectoryPlot {
        let mut all = TrajectoryPlot::new(&format!(
            "{}: all users, estimate and loop closures",
            ds.name
        ));
        all.background = self.floor.clone();
        all.area = self.area.clone();
        for (t, tr) in r.motion.tracks.iter().enumerate() {
            // A crowd of walks gets no legend entries (unnamed series are left out of it).
            let name = if r.motion.tracks.len() <= 40 {
                tr.user.as_str()
            } else {
                ""
            };
            all.series.push(Series::new(
                name,
                PALETTE[t % PALETTE.len()],
                Self::moved(&self.estimate, &r.estimate.poses[t]),
            ));
        }
        // Drawn alike, so named once (report.json's `localized` names them).
        for (k, w) in r.localized.iter().enumerate() {
            let name = match (k, r.localized.len()) {
                (0, 1) => format!("{} (localised on the map)", w.track.user),
                (0, n) => format!("{n} walks localised on the map"),
                _ => String::new(),
            };
            all.series.push(
                Series::new(
                    &name,
                    "#000000",
                    Self::moved(&self.estimate, &w.placed.poses),
                )
                .dashed(),
            );
        }
        let pos = |n: crate::stages::loops::NodeRef| {
            let p = r.estimate.poses[n.track][n.node];
            self.estimate.transform_point([p.x, p.y])
        };
        // Purples by similarity and black: no user's colour (PALETTE has neither). A crowd's loops
        // are drawn up to a few thousand of each.
        let groups = [
            (
                "fingerprint loops, similarity < 0.8",
                "#bcbddc",
                LoopKind::Fingerprint,
                f64::NEG_INFINITY,
                0.8,
            ),
            (
                "fingerprint loops, 0.8-0.9",
                "#807dba",
                LoopKind::Fingerprint,
                0.8,
                0.9,
            ),
            (
                "fingerprint loops, 0.9 and above",
                "#3f007d",
                LoopKind::Fingerprint,
                0.9,
                f64::INFINITY,
            ),
            (
                "turning loops",
                "#000000",
                LoopKind::Turning,
                f64::NEG_INFINITY,
                f64::INFINITY,
            ),
        ];
        for (name, color, kind, lo, hi) in groups {
            let segs: Vec<_> = r
                .loops
                .edges
                .iter()
                .filter(|l| l.kind == kind && (lo..hi).contains(&l.similarity))
                .take(3000)
                .map(|l| (pos(l.a), pos(l.b)))
                .collect();
            if !segs.is_empty() {
                all.segments
                    .push(Segments::new(name, color, segs).width(1.2));
            }
        }
        if !r.joins.chain.is_empty() {
            let end = |t: usize| crate::stages::loops::NodeRef {
                track: t,
                node: r.motion.tracks[t].nodes.len() - 1,
            };
            let start = |t: usize| crate::stages::loops::NodeRef { track: t, node: 0 };
            all.segments.push(Segments::new(
                "chain links (one phone's consecutive walks)",
                "#bcbd22",
                r.joins
                    .chain
                    .iter()
                    .map(|c| (pos(end(c.from)), pos(start(c.to))))
                    .collect(),
            ));
        }
        all
    }
}

/// With ground truth: every loop drawn between where its two ends truly were, so a right loop is a dot
/// and a wrong one a long line, coloured by that distance, the legend giving each class's share.
fn loops_plot(
    r: &PipelineResult,
    ds: &Dataset,
    floor: &[([f64; 2], [f64; 2])],
) -> Option<TrajectoryPlot> {
    let logs = ds.logs_of(&r.motion.user_of_track);
    let ends: Vec<([f64; 2], [f64; 2])> =
        crate::stages::evaluate::loops::truth_ends(&r.loops.edges, &r.motion.tracks, &logs)
            .into_iter()
            .flatten()
            .collect();
    if ends.is_empty() {
        return None;
    }
    let apart = |e: &([f64; 2], [f64; 2])| (e.0[0] - e.1[0]).hypot(e.0[1] - e.1[1]);
    let mut p = TrajectoryPlot::new(&format!(
        "{}: the {} scored loops between their ends' true places",
        ds.name,
        ends.len()
    ));
    for (t, log) in logs.iter().enumerate() {
        let truth: Vec<[f64; 2]> = log.ground_truth.iter().map(|g| [g.x, g.y]).collect();
        let name = if t == 0 { "walks (ground truth)" } else { "" };
        p.series.push(Series::new(name, "#9ecae1", truth));
    }
    // Far classes drawn last, on top: they are what the plot is for.
    for (lo, hi, color, what) in [
        (0.0, 5.0, "#2ca02c", "within 5 m"),
        (5.0, 10.0, "#ff7f0e", "5-10 m apart"),
        (10.0, f64::INFINITY, "#d62728", "over 10 m apart"),
    ] {
        let segs: Vec<_> = ends
            .iter()
            .filter(|e| (lo..hi).contains(&apart(e)))
            .copied()
            .collect();
        let share = 100.0 * segs.len() as f64 / ends.len() as f64;
        let name = format!(
            "loops whose ends were {what}: {share:.0} % ({})",
            segs.len()
        );
        p.segments
            .push(Segments::new(&name, color, segs).width(3.0));
    }
    p.background = floor.to_vec();
    Some(p)
}

/// var(d|s): the RMS distance per bin over the training scatter.
fn variance_model_plot(r: &PipelineResult) -> XyPlot {
    let mut v = XyPlot {
        title: format!(
            "variance model: bin size {}, {} training pairs",
            r.radio.model.bin_size, r.radio.model.training_pairs
        ),
        x_label: "similarity s".into(),
        y_label: "distance d (m)".into(),
        ..Default::default()
    };
    v.scatter.push((
        "training pairs (s, d)".into(),
        "#7f7f7f".into(),
        r.radio
            .model
            .scatter
            .iter()
            .map(|&(s, d)| [s as f64, d as f64])
            .collect(),
    ));
    let curve: Vec<[f64; 2]> = r
        .radio
        .model
        .bins
        .iter()
        .flat_map(|b| [[b.lo, b.variance.sqrt()], [b.hi, b.variance.sqrt()]])
        .collect();
    v.lines.push(Series::new("sqrt var(d|s)", "#d62728", curve));
    v
}

/// The distribution of the position errors at the ground-truth samples, the estimate's beside the raw
/// odometry's (the accuracy table's first two rows, as curves).
fn error_plot(name: &str, a: &crate::stages::evaluate::Accuracy) -> XyPlot {
    let est: Vec<f64> = a.errors.iter().map(|e| e.1).collect();
    let odo: Vec<f64> = a.errors.iter().map(|e| e.2).collect();
    // With building axes the odometry row is the snapped PDR (the measured one has no per-sample errors).
    let odometry = a.odometry_label();
    crate::plot::error_distribution(
        &format!(
            "{name}: position errors, {} samples{}",
            est.len(),
            if a.estimate_alignment == Pose2::IDENTITY {
                ""
            } else {
                ", one rigid alignment"
            }
        ),
        &[
            (a.estimate.legend("C-SLAM-RF"), "#1f77b4", &est),
            (a.odometry.legend(odometry), "#d62728", &odo),
        ],
    )
}
