//! Writing a pipeline run into `OUT/` (atomically: all or nothing): trajectories per user, the radio map
//! (CSV and JSON), the pose graph (g2o), the loops (CSV), the variance model (JSON), `report.json`, and
//! SVG plots.
use super::PipelineResult;
use crate::config::{Config, StartProtocol};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::evaluate::ground_truth_at;
use crate::localize::LocalizedWalk;
use crate::loops::LoopKind;
use crate::output::write_dir_atomically;
use crate::plot::{Segments, Series, TrajectoryPlot, XyPlot, PALETTE};
use rfslam_graph::optimizers::SolveSummary;
use rfslam_graph::variables::Pose2;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// The estimated odometry scales, named by user.
#[derive(Serialize)]
struct OdometryScales<'a> {
    rounds: usize,
    converged: bool,
    last_change: f64,
    per_track: Vec<TrackScale<'a>>,
}

#[derive(Serialize)]
struct TrackScale<'a> {
    user: &'a str,
    scale: f64,
}

#[derive(Serialize)]
struct WalkRefit<'a> {
    user: &'a str,
    #[serde(flatten)]
    moved: crate::refit::WalkMove,
}

#[derive(Serialize)]
struct Refit<'a> {
    mean_shift: f64,
    /// The median fitted scale, and whether it was divided out (`refit.keep_common_scale`).
    common_scale: f64,
    common_scale_divided: bool,
    per_track: Vec<WalkRefit<'a>>,
}

#[derive(Serialize)]
struct TrackYaw<'a> {
    user: &'a str,
    /// The yaw the track's frame was turned by about its first node, rad; null: kept as it was.
    yaw: Option<f64>,
}

#[derive(Serialize)]
struct Frames<'a> {
    /// The user whose frame the others were turned into; null when step-counter tracks hold north.
    reference: Option<&'a str>,
    votes: usize,
    per_track: Vec<TrackYaw<'a>>,
    /// The supported pairs (track indices in `per_track`'s order).
    pairs: &'a [crate::frames::PairYaw],
}

/// A walk localised on the map: how many of its nodes had a match near the fitted place, the rigid fit
/// that placed its PDR (rotation about its centroid, translation), its log-likelihood and its margin.
#[derive(Serialize)]
struct LocalizedReport<'a> {
    user: &'a str,
    nodes: usize,
    matched: usize,
    fit_rotation: f64,
    fit_translation: [f64; 2],
    fit_score: f64,
    /// Over the best fit placing the walk 6 m or more away (null: no match suggests another place).
    fit_margin: f64,
    /// Its nodes held by chain links to anchored walks.
    chain_ties: usize,
}

/// `report.json`.
#[derive(Serialize)]
struct Report<'a> {
    dataset: String,
    /// `Dataset::truth_fingerprint`: `rfslam eval` refuses a dataset whose ground truth differs.
    truth_fingerprint: String,
    parameters: &'a Config,
    counts: &'a super::Counts,
    /// Seconds per stage.
    times: &'a super::StageTimes,
    solver: &'a SolveSummary,
    /// With `solver.estimate_variances`: each round's variance components and the total factors.
    variances: Option<&'a rfslam_graph::optimizers::VarianceReport>,
    /// With `motion.estimate_scale`: each track's odometry scale.
    odometry_scales: Option<OdometryScales<'a>>,
    /// With `refit.enabled`: how each walk was moved after the solve (rotation and scale about its first
    /// node, then a translation; the positions written are the moved ones).
    refit: Option<Refit<'a>>,
    /// With `solver.marginals`: the spread of the nodes' position uncertainty (each node's covariance is
    /// in its trajectory and radio-map rows).
    marginals: Option<&'a super::Uncertainty>,
    /// With `frames.enabled` (common start): the yaw each Tango-style track's frame was turned by.
    frames: Option<Frames<'a>>,
    /// With `motion.building_axes`: the walking directions the step headings were snapped to.
    building_axes: Option<&'a crate::motion::BuildingAxes>,
    accuracy: Option<&'a crate::evaluate::Accuracy>,
    /// The keys the config left unset that the start protocol set otherwise than the paper.
    protocol_choices: &'a [String],
    warnings: &'a [String],
    /// What optional stages the protocol turned on could not do.
    notes: &'a [String],
    /// Unknown starts: the pair offsets and walk translations found from WiFi (track indices count the
    /// usable users in dataset order), and the walks left unplaced.
    placement: Option<&'a crate::placement::Placement>,
    unplaced: &'a [String],
    /// Anchored starts: the walks with no waypoint, localised on the anchored walks' map after the solve
    /// (their trajectories are written beside the others'; they are not in the graph or the radio map).
    localized: Vec<LocalizedReport<'a>>,
    /// Unknown starts with ground truth: the walks' overlap groups (evaluation only).
    overlap: Option<&'a crate::evaluate::Overlap>,
    /// The frame of every position written: the graph frame (track 0 starts at the origin), or, with
    /// ground truth, that frame as is (alignments are in `accuracy`).
    frame: &'static str,
}

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| Error::io(path, e)
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(io(path))
}

/// `name` as a file name: anything but letters, digits and `-_.` becomes `_`.
pub(crate) fn safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes everything into `out`, which must not exist or be empty.
pub fn write_outputs(r: &PipelineResult, ds: &Dataset, out: &Path) -> Result<()> {
    write_dir_atomically(out, |dir| {
        write_trajectories(r, ds, &dir.join("trajectories"))?;
        super::interchange::write_tum(r, ds, &dir.join("trajectories"))?;
        write_radio_map(r, ds, dir)?;
        super::interchange::write_graphs(r, dir)?;
        write_loops(r, &dir.join("loops.csv"))?;
        r.model.save(&dir.join("model.json"))?;
        write_report(r, ds, &dir.join("report.json"))?;
        write(&dir.join("summary.txt"), &r.full_report(&ds.name, None))?;
        write_plots(r, ds, dir)
    })
}

/// The columns of `trajectories/NAME.csv` (and, with `solver.marginals`, [`COVARIANCE_COLUMNS`]).
const TRAJECTORY_HEADER: &str = "t,x,y,theta,odometry_x,odometry_y,odometry_theta,truth_x,truth_y";

/// A node's position covariance, m^2, appended to its trajectory and radio-map rows with
/// `solver.marginals`.
const COVARIANCE_COLUMNS: &str = ",cov_xx,cov_xy,cov_yy";

fn trajectory_header(r: &PipelineResult) -> String {
    let cov = if r.covariances.is_some() {
        COVARIANCE_COLUMNS
    } else {
        ""
    };
    format!("{TRAJECTORY_HEADER}{cov}\n")
}

/// `,xx,xy,yy` for node `k` of track `t` with `solver.marginals`, else nothing.
fn covariance_fields(r: &PipelineResult, t: usize, k: usize) -> String {
    r.covariances.as_ref().map_or(String::new(), |c| {
        let [a, b, d] = c[t][k];
        format!(",{a},{b},{d}")
    })
}

/// One CSV per walk: estimate, odometry and ground truth at every node; the walks localised on the map
/// too (no truth, by construction).
fn write_trajectories(r: &PipelineResult, ds: &Dataset, traj: &Path) -> Result<()> {
    std::fs::create_dir_all(traj).map_err(io(traj))?;
    for (t, tr) in r.tracks.iter().enumerate() {
        let log = &ds.users[r.user_of_track[t]];
        let mut s = trajectory_header(r);
        for (k, n) in tr.nodes.iter().enumerate() {
            let e = r.estimate[t][k];
            let g = ground_truth_at(&log.ground_truth, n.t);
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{}{}",
                n.t,
                e.x,
                e.y,
                e.theta,
                n.pose.x,
                n.pose.y,
                n.pose.theta,
                g.map_or(String::new(), |g| g[0].to_string()),
                g.map_or(String::new(), |g| g[1].to_string()),
                covariance_fields(r, t, k)
            );
        }
        write(&traj.join(format!("{}.csv", safe(&tr.user))), &s)?;
    }
    // Walks with no waypoint, placed on the map: the same columns (no truth, by construction).
    // Not in the graph: no covariance either.
    let no_cov = if r.covariances.is_some() { ",,," } else { "" };
    for w in &r.localized {
        let mut s = trajectory_header(r);
        for (n, e) in w.track.nodes.iter().zip(&w.placed.poses) {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},,{no_cov}",
                n.t, e.x, e.y, e.theta, n.pose.x, n.pose.y, n.pose.theta
            );
        }
        write(&traj.join(format!("{}.csv", safe(&w.track.user))), &s)?;
    }
    Ok(())
}

/// Every loop, track link and chain link: kind, the two ends, similarity, variance, ICP fitness.
fn write_loops(r: &PipelineResult, path: &Path) -> Result<()> {
    let mut s = String::from("kind,user_a,t_a,user_b,t_b,similarity,xy_variance,fitness\n");
    for l in &r.loops {
        let (ta, tb) = (&r.tracks[l.a.track], &r.tracks[l.b.track]);
        let kind = match l.kind {
            LoopKind::Fingerprint => "fingerprint",
            LoopKind::Turning => "turning",
        };
        let _ = writeln!(
            s,
            "{kind},{},{},{},{},{},{},{}",
            ta.user,
            ta.nodes[l.a.node].t,
            tb.user,
            tb.nodes[l.b.node].t,
            l.similarity,
            l.xy_variance,
            l.fitness.map_or(String::new(), |f| f.to_string())
        );
    }
    for &(a, t, var) in &r.links {
        let _ = writeln!(
            s,
            "track_link,{},{},{},{},,{},",
            r.tracks[a].user, r.tracks[a].nodes[0].t, r.tracks[t].user, r.tracks[t].nodes[0].t, var
        );
    }
    for c in &r.chain {
        let (a, b) = (&r.tracks[c.from], &r.tracks[c.to]);
        let _ = writeln!(
            s,
            "chain_link,{},{},{},{},,{},",
            a.user,
            a.nodes[a.nodes.len() - 1].t,
            b.user,
            b.nodes[0].t,
            c.sigma * c.sigma
        );
    }
    write(path, &s)
}

/// `report.json`: the dataset, the parameters as run, counts, times, the solver summary, accuracy and
/// what each optional stage did.
fn write_report(r: &PipelineResult, ds: &Dataset, path: &Path) -> Result<()> {
    let report = Report {
        dataset: ds.source.display().to_string(),
        truth_fingerprint: ds.truth_fingerprint(),
        // As run: the start protocol resolved, and every key it decides filled in.
        parameters: &r.config,
        counts: &r.counts,
        times: &r.times,
        solver: &r.solution.summary,
        variances: r.variances.as_ref(),
        odometry_scales: r.scales.as_ref().map(|s| OdometryScales {
            rounds: s.rounds,
            converged: s.converged,
            last_change: s.last_change,
            per_track: r
                .tracks
                .iter()
                .zip(&s.scales)
                .map(|(t, &scale)| TrackScale {
                    user: &t.user,
                    scale,
                })
                .collect(),
        }),
        refit: r.refit.as_ref().map(|f| Refit {
            mean_shift: f.mean_shift,
            common_scale: f.common_scale,
            common_scale_divided: f.common_scale_divided,
            per_track: r
                .tracks
                .iter()
                .zip(&f.moves)
                .map(|(t, m)| WalkRefit {
                    user: &t.user,
                    moved: *m,
                })
                .collect(),
        }),
        marginals: r.uncertainty.as_ref(),
        frames: r.frames.as_ref().map(|f| Frames {
            reference: f.reference.map(|k| r.tracks[k].user.as_str()),
            votes: f.votes,
            per_track: r
                .tracks
                .iter()
                .zip(&f.yaws)
                .map(|(t, &yaw)| TrackYaw { user: &t.user, yaw })
                .collect(),
            pairs: &f.pairs,
        }),
        building_axes: r.axes.as_ref(),
        accuracy: r.accuracy.as_ref(),
        protocol_choices: &r.protocol_choices,
        warnings: &r.warnings,
        notes: &r.notes,
        placement: r.placement.as_ref(),
        overlap: r.overlap.as_ref(),
        unplaced: &r.unplaced,
        localized: r
            .localized
            .iter()
            .map(|w| LocalizedReport {
                user: &w.track.user,
                nodes: w.placed.poses.len(),
                matched: w.placed.matched,
                fit_rotation: w.placed.fit.rotation,
                fit_translation: w.placed.fit.translation,
                fit_score: w.placed.fit.score,
                fit_margin: w.placed.fit.margin,
                chain_ties: w.ties,
            })
            .collect(),
        frame: frame_of(r.protocol),
    };
    write(
        path,
        &serde_json::to_string_pretty(&report).expect("report serialises"),
    )
}

/// What the written positions are relative to, by the start protocol the run used.
fn frame_of(protocol: StartProtocol) -> &'static str {
    match protocol {
        StartProtocol::Anchored => {
            "the floor's frame, metres (as the ground truth): each walk's first node is anchored at its \
             first waypoint"
        }
        StartProtocol::Unknown => {
            "graph frame: the placement's, fixed to one placed walk at its own odometry (no ground truth \
             used; report.json's placement names it)"
        }
        StartProtocol::Common | StartProtocol::Auto => {
            "graph frame: the first node of the first track is held at its odometry pose"
        }
    }
}

fn write_radio_map(r: &PipelineResult, ds: &Dataset, dir: &Path) -> Result<()> {
    // A crowd's map is gigabytes: both files are streamed, side by side.
    let (csv, json) = rayon::join(
        || write_radio_map_csv(r, ds, &dir.join("radio_map.csv")),
        || write_radio_map_json(r, ds, &dir.join("radio_map.json")),
    );
    csv.and(json)
}

/// One row per reading (all readings of each scan, not only those above theta_r).
fn write_radio_map_csv(r: &PipelineResult, ds: &Dataset, path: &Path) -> Result<()> {
    use std::io::Write as _;
    let file = std::fs::File::create(path).map_err(io(path))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    let mut f = ryu::Buffer::new();
    let mut row = String::new();
    let cov = if r.covariances.is_some() {
        COVARIANCE_COLUMNS
    } else {
        ""
    };
    w.write_all(format!("user,t,x,y,bssid,rss_dbm{cov}\n").as_bytes())
        .map_err(io(path))?;
    for (t, tr) in r.tracks.iter().enumerate() {
        let log = &ds.users[r.user_of_track[t]];
        for (k, n) in tr.nodes.iter().enumerate() {
            let p = r.estimate[t][k];
            // The node's part of every row, formatted once.
            row.clear();
            row.push_str(&tr.user);
            for v in [n.t, p.x, p.y] {
                row.push(',');
                row.push_str(f.format(v));
            }
            row.push(',');
            let tail = covariance_fields(r, t, k);
            for rd in &log.scans[n.scan].readings {
                w.write_all(row.as_bytes()).map_err(io(path))?;
                w.write_all(ds.bssids.name(rd.bssid).as_bytes())
                    .map_err(io(path))?;
                w.write_all(b",").map_err(io(path))?;
                w.write_all(f.format(rd.rss_dbm).as_bytes())
                    .map_err(io(path))?;
                w.write_all(tail.as_bytes()).map_err(io(path))?;
                w.write_all(b"\n").map_err(io(path))?;
            }
        }
    }
    w.flush().map_err(io(path))
}

fn write_radio_map_json(r: &PipelineResult, ds: &Dataset, path: &Path) -> Result<()> {
    #[derive(Serialize)]
    struct Entry<'a> {
        user: &'a str,
        t: f64,
        x: f64,
        y: f64,
        theta: f64,
        /// With `solver.marginals`: the position covariance `[xx, xy, yy]`, m^2.
        #[serde(skip_serializing_if = "Option::is_none")]
        cov: Option<[f64; 3]>,
        /// `[bssid index, rss dBm]`, all readings of the scan (not only those above theta_r).
        readings: Vec<(u32, f64)>,
    }
    #[derive(Serialize)]
    struct RadioMap<'a> {
        frame: &'static str,
        bssids: Vec<&'a str>,
        /// How the run read fingerprints from the readings (`rfslam localize` reads walks the same way).
        fingerprint: &'a crate::config::FingerprintConfig,
        fingerprints: Vec<Entry<'a>>,
    }
    let mut map = RadioMap {
        frame: frame_of(r.protocol),
        fingerprint: &r.config.fingerprint,
        bssids: (0..ds.bssids.len() as u32)
            .map(|i| ds.bssids.name(i))
            .collect(),
        fingerprints: Vec::new(),
    };
    for (t, tr) in r.tracks.iter().enumerate() {
        let log = &ds.users[r.user_of_track[t]];
        for (k, n) in tr.nodes.iter().enumerate() {
            let p = r.estimate[t][k];
            let scan = &log.scans[n.scan];
            map.fingerprints.push(Entry {
                user: &tr.user,
                t: n.t,
                x: p.x,
                y: p.y,
                theta: p.theta,
                cov: r.covariances.as_ref().map(|c| c[t][k]),
                readings: scan.readings.iter().map(|r| (r.bssid, r.rss_dbm)).collect(),
            });
        }
    }
    use std::io::Write as _;
    let file = std::fs::File::create(path).map_err(io(path))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    serde_json::to_writer(&mut w, &map).map_err(|e| Error::io(path, std::io::Error::other(e)))?;
    w.flush().map_err(io(path))
}

/// `plots/`: each walk's own plot, all walks with their loops, the variance model and, with ground
/// truth, the error distribution.
fn write_plots(r: &PipelineResult, ds: &Dataset, dir: &Path) -> Result<()> {
    let plots = dir.join("plots");
    std::fs::create_dir_all(&plots).map_err(io(&plots))?;
    let view = View::new(r, ds);
    for t in 0..r.tracks.len() {
        let p = view.user_plot(r, ds, t);
        write(
            &plots.join(format!("user_{}.svg", safe(&r.tracks[t].user))),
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
    write(
        &plots.join("variance_model.svg"),
        &variance_model_plot(r).render(),
    )?;
    if let Some(a) = r.accuracy.as_ref().filter(|a| !a.errors.is_empty()) {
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
}

impl View {
    fn new(r: &PipelineResult, ds: &Dataset) -> Self {
        let (estimate, odometry) = r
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
        View {
            estimate,
            odometry,
            floor,
        }
    }

    fn moved(a: &Pose2, p: &[Pose2]) -> Vec<[f64; 2]> {
        p.iter().map(|q| a.transform_point([q.x, q.y])).collect()
    }

    /// The floor's outlines within 5 m of the plot's walks.
    fn floor_around(&self, p: &mut TrajectoryPlot) {
        if let Some([x0, y0, x1, y1]) = p.bounds() {
            p.background =
                crate::plot::clip_segments(&self.floor, [x0 - 5.0, y0 - 5.0, x1 + 5.0, y1 + 5.0]);
        }
    }

    /// One walk: ground truth, raw odometry and estimate.
    fn user_plot(&self, r: &PipelineResult, ds: &Dataset, t: usize) -> TrajectoryPlot {
        let tr = &r.tracks[t];
        let log = &ds.users[r.user_of_track[t]];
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
            Self::moved(&self.estimate, &r.estimate[t]),
        ));
        if let Some(c) = &r.covariances {
            p.segments.push(Segments {
                name: "95 % ellipses (solver.marginals)".into(),
                color: "#1f77b4".into(),
                segments: self.ellipses(&r.estimate[t], &c[t]),
            });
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
        let mut p = TrajectoryPlot::new(&format!(
            "{}: localised on the map of the anchored walks (no waypoint)",
            w.track.user
        ));
        p.series
            .push(Series::new("localised on the map", "#000000", placed).dashed());
        if let Some([x0, y0, x1, y1]) = p.bounds() {
            let b = [x0 - 5.0, y0 - 5.0, x1 + 5.0, y1 + 5.0];
            let inside =
                |q: &[f64; 2]| q[0] >= b[0] && q[0] <= b[2] && q[1] >= b[1] && q[1] <= b[3];
            let mut named = false;
            for est in &r.estimate {
                // Each stretch of the walk inside the box.
                let pts = Self::moved(&self.estimate, est);
                for run in pts.split(|q| !inside(q)).filter(|run| run.len() >= 2) {
                    let name = if named {
                        ""
                    } else {
                        "anchored walks (the map)"
                    };
                    named = true;
                    p.series
                        .insert(0, Series::new(name, "#9edae5", run.to_vec()));
                }
            }
            p.background = crate::plot::clip_segments(&self.floor, b);
        }
        p
    }

    /// Every walk's estimate over the floor, the walks localised on the map dashed in black (placed on
    /// the others, not solved with them), with the loops and chain links.
    fn all_users_plot(&self, r: &PipelineResult, ds: &Dataset) -> TrajectoryPlot {
        let mut all = TrajectoryPlot::new(&format!(
            "{}: all users, estimate and loop closures",
            ds.name
        ));
        all.background = self.floor.clone();
        for (t, tr) in r.tracks.iter().enumerate() {
            // A crowd of walks gets no legend entries (unnamed series are left out of it).
            let name = if r.tracks.len() <= 40 {
                tr.user.as_str()
            } else {
                ""
            };
            all.series.push(Series::new(
                name,
                PALETTE[t % PALETTE.len()],
                Self::moved(&self.estimate, &r.estimate[t]),
            ));
        }
        // A crowd names the localised walks once in the legend.
        for (k, w) in r.localized.iter().enumerate() {
            let name = if r.tracks.len() + r.localized.len() <= 40 {
                format!("{} (localised on the map)", w.track.user)
            } else if k == 0 {
                "walks with no waypoint, localised on the map".into()
            } else {
                String::new()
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
        let pos = |n: crate::loops::NodeRef| {
            let p = r.estimate[n.track][n.node];
            self.estimate.transform_point([p.x, p.y])
        };
        // Greys and black: no user's colour (PALETTE has neither).
        for (kind, color, name) in [
            (LoopKind::Fingerprint, "#7f7f7f", "fingerprint loops"),
            (LoopKind::Turning, "#000000", "turning loops"),
        ] {
            let segs: Vec<_> = r
                .loops
                .iter()
                .filter(|l| l.kind == kind)
                .take(3000)
                .map(|l| (pos(l.a), pos(l.b)))
                .collect();
            all.segments.push(Segments {
                name: name.into(),
                color: color.into(),
                segments: segs,
            });
        }
        if !r.chain.is_empty() {
            let end = |t: usize| crate::loops::NodeRef {
                track: t,
                node: r.tracks[t].nodes.len() - 1,
            };
            let start = |t: usize| crate::loops::NodeRef { track: t, node: 0 };
            all.segments.push(Segments {
                name: "chain links (one phone's consecutive walks)".into(),
                color: "#bcbd22".into(),
                segments: r
                    .chain
                    .iter()
                    .map(|c| (pos(end(c.from)), pos(start(c.to))))
                    .collect(),
            });
        }
        all
    }
}

/// var(d|s): the RMS distance per bin over the training scatter.
fn variance_model_plot(r: &PipelineResult) -> XyPlot {
    let mut v = XyPlot {
        title: format!(
            "variance model: bin size {}, {} training pairs",
            r.model.bin_size, r.model.training_pairs
        ),
        x_label: "similarity s".into(),
        y_label: "distance d (m)".into(),
        ..Default::default()
    };
    v.scatter.push((
        "training pairs (s, d)".into(),
        "#7f7f7f".into(),
        r.model
            .scatter
            .iter()
            .map(|&(s, d)| [s as f64, d as f64])
            .collect(),
    ));
    let curve: Vec<[f64; 2]> = r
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
fn error_plot(name: &str, a: &crate::evaluate::Accuracy) -> XyPlot {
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
