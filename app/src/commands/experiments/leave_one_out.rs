//! Leave-one-walk-out on a floor: each walk in turn is left out of a pipeline run whose estimate becomes
//! the radio map, then localised on it and measured at its waypoints beside its raw PDR anchored at its
//! first waypoint.
use crate::config::Config;
use crate::error::{Error, Result};
use crate::stages::evaluate::ErrorStats;
use crate::stages::localize::{errors_at_ground_truth, localize_track, walk_track, RadioMap};
use rfslam_graph::variables::Pose2;

/// Where the leave-one-out map's fingerprints are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MapPositions {
    /// The pipeline's estimate of the other walks (what a user would have).
    #[default]
    Estimate,
    /// The other walks' ground truth at each fingerprint's time (evaluation only): a perfect map, so the
    /// errors are what the WiFi matching itself allows.
    GroundTruth,
}

/// Leave-one-walk-out on a floor: each walk in turn is left out of a pipeline run (with `cfg`) whose
/// estimate becomes the radio map, then localised on it. Returns the errors of the localised walks and
/// of the same walks' raw PDR anchored at their first waypoint, and the walks that could not be placed.
pub struct LeaveOneOut {
    /// Errors of the localised walks at their waypoints, m.
    pub localized: ErrorStats,
    /// Errors of the same walks' raw PDR, anchored at their first waypoint, m.
    pub anchored_pdr: ErrorStats,
    /// Number of walks localised.
    pub walks: usize,
    /// The walks that could not be localised, each as `NAME: why`.
    pub failed: Vec<String>,
    /// Each localised walk, in the dataset's order.
    pub per_walk: Vec<LeftOut>,
}

/// One walk of a leave-one-out: its errors at its waypoints, localised and as anchored raw PDR, and how
/// its fit turned it and how many of its nodes matched the map.
#[derive(Clone, Debug)]
pub struct LeftOut {
    /// The walk's (user's) name.
    pub user: String,
    /// Errors of the localised walk at its waypoints, m.
    pub localized: Vec<f64>,
    /// Errors of its raw PDR anchored at its first waypoint, at the same waypoints, m.
    pub anchored_pdr: Vec<f64>,
    /// The rotation its fit turned it by, rad.
    pub rotation: f64,
    /// The fit's margin over the best fit elsewhere ([`super::WalkFit::margin`]).
    pub margin: f64,
    /// Number of its nodes with a position prior from matches near the fitted place.
    pub matched: usize,
    /// Number of its nodes.
    pub nodes: usize,
}

/// The header of `leave_one_out.csv`.
pub const LEAVE_ONE_OUT_HEADER: [&str; 12] = [
    "user",
    "nodes",
    "matched",
    "fit_rotation",
    "fit_margin",
    "waypoints",
    "localized_mean",
    "localized_median",
    "localized_max",
    "anchored_pdr_mean",
    "anchored_pdr_median",
    "anchored_pdr_max",
];

impl LeaveOneOut {
    /// The summary `rfslam localize --leave-one-out` prints: how many walks, which map, and the errors
    /// localised beside the anchored raw PDR's as a markdown table.
    pub fn summary(&self, name: &str, positions: MapPositions) -> String {
        let mut summary = format!(
            "{}: leave-one-walk-out over {} walks ({} not localised), {}, errors at the ground-truth waypoints:\n",
            name,
            self.walks,
            self.failed.len(),
            match positions {
                MapPositions::GroundTruth => "the map at the other walks' ground truth (evaluation only)",
                MapPositions::Estimate => "the map at the pipeline's estimate of the other walks",
            }
        );
        summary += "| estimate | mean +/- std | median | p90 | max | RMSE | waypoints |\n|---|---|---|---|---|---|---|\n";
        for (row, e) in [
            ("localised on the map", &self.localized),
            (
                "raw PDR, anchored at its first waypoint",
                &self.anchored_pdr,
            ),
        ] {
            summary += &format!(
                "| {row} | {:.2} +/- {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} |\n",
                e.mean, e.std, e.median, e.p90, e.max, e.rmse, e.count
            );
        }
        summary
    }

    /// One row per walk: its waypoints' errors localised and as anchored raw PDR, and its fit.
    pub fn csv(&self) -> String {
        let rows = self.per_walk.iter().map(|w| {
            let (l, p) = (
                ErrorStats::from_errors(&w.localized),
                ErrorStats::from_errors(&w.anchored_pdr),
            );
            let m = |v: f64| format!("{v:.3}");
            vec![
                w.user.clone(),
                w.nodes.to_string(),
                w.matched.to_string(),
                format!("{:.4}", w.rotation),
                m(w.margin),
                l.count.to_string(),
                m(l.mean),
                m(l.median),
                m(l.max),
                m(p.mean),
                m(p.median),
                m(p.max),
            ]
        });
        crate::io::output::csv_table(&LEAVE_ONE_OUT_HEADER, rows)
    }

    /// The distribution of the localised walks' errors beside their anchored raw PDR's.
    pub fn error_plot(&self, title: &str) -> crate::plot::XyPlot {
        let all = |f: fn(&LeftOut) -> &Vec<f64>| -> Vec<f64> {
            self.per_walk
                .iter()
                .flat_map(|w| f(w).iter().copied())
                .collect()
        };
        let (loc, pdr) = (all(|w| &w.localized), all(|w| &w.anchored_pdr));
        crate::plot::error_distribution(
            title,
            &[
                (
                    self.localized.legend("localised on the map"),
                    "#1f77b4",
                    &loc,
                ),
                (
                    self.anchored_pdr
                        .legend("raw PDR, anchored at its first waypoint"),
                    "#d62728",
                    &pdr,
                ),
            ],
        )
    }
}

/// `progress`: count the walks done on a terminal.
pub fn leave_one_out(
    ds: &crate::dataset::Dataset,
    cfg: &Config,
    positions: MapPositions,
    progress: bool,
) -> Result<LeaveOneOut> {
    use rayon::prelude::*;
    let walks_with_truth: Vec<usize> = (0..ds.users.len())
        .filter(|&w| !ds.users[w].ground_truth.is_empty())
        .collect();
    let counter = crate::pipeline::progress::Counter::start(
        progress,
        "leave-one-walk-out",
        walks_with_truth.len(),
    );
    let per_walk: Vec<WalkErrors> = walks_with_truth
        .into_par_iter()
        .map(|w| {
            let out = leave_out(ds, w, cfg, positions);
            counter.tick();
            out
        })
        .collect();
    counter.finish();
    let (mut loc, mut pdr, mut failed, mut kept) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for w in per_walk {
        match w {
            Ok(Some(l)) if !l.localized.is_empty() => {
                loc.extend(&l.localized);
                pdr.extend(&l.anchored_pdr);
                kept.push(l);
            }
            Ok(_) => {}
            Err(f) => failed.push(f),
        }
    }
    // A table of no walks would read as a result.
    if kept.is_empty() {
        let why = failed
            .iter()
            .take(3)
            .cloned()
            .collect::<Vec<_>>()
            .join("; ");
        return Err(Error::Invalid(format!(
            "{}: leave-one-walk-out localised no walk with waypoints{}",
            ds.name,
            if why.is_empty() {
                String::new()
            } else {
                format!(" ({why})")
            }
        )));
    }
    Ok(LeaveOneOut {
        localized: ErrorStats::from_errors(&loc),
        anchored_pdr: ErrorStats::from_errors(&pdr),
        walks: kept.len(),
        failed,
        per_walk: kept,
    })
}

/// One walk left out: localised on the map of the others (nothing for a walk without two scans with
/// motion), or why it failed.
type WalkErrors = std::result::Result<Option<LeftOut>, String>;

fn leave_out(
    ds: &crate::dataset::Dataset,
    w: usize,
    cfg: &Config,
    positions: MapPositions,
) -> WalkErrors {
    let log = &ds.users[w];
    let fail = |e: Error| Err(format!("{}: {e}", log.name));
    // A walk that cannot be localised needs no map.
    let Ok(Some(track)) = walk_track(log, cfg) else {
        return Ok(None);
    };
    let mut rest = ds.clone();
    rest.users.remove(w);
    let pipeline = crate::pipeline::PipelineOptions {
        config: cfg.clone(),
        ..Default::default()
    };
    let r = match crate::pipeline::run(&rest, &pipeline) {
        Ok(r) => r,
        Err(e) => return fail(e),
    };
    // The map and the walk's fingerprints are read as the run read them.
    let cfg = &r.setup.config;
    let scans = |t: usize| rest.users[r.motion.user_of_track[t]].scans.as_slice();
    let map = match positions {
        MapPositions::Estimate => RadioMap::of_walks(
            &r.motion.tracks,
            &r.estimate.poses,
            r.estimate.covariances.as_deref(),
            scans,
            cfg,
        ),
        MapPositions::GroundTruth => {
            let mut map = RadioMap::with_measure(&cfg.fingerprint);
            for (t, tr) in r.motion.tracks.iter().enumerate() {
                let u = &rest.users[r.motion.user_of_track[t]];
                for n in &tr.nodes {
                    if let Some(p) = crate::stages::evaluate::ground_truth_at(&u.ground_truth, n.t)
                    {
                        map.push(p, &u.scans[n.scan]);
                    }
                }
            }
            map
        }
    };
    // The raw baseline keeps the compass as measured.
    let anchored = match crate::stages::motion::walk_track(log, &cfg.motion, true, None) {
        Ok(a) => a,
        Err(e) => return fail(e),
    };
    let raw: Vec<Pose2> = anchored.nodes.iter().map(|n| n.pose).collect();
    let pdr = errors_at_ground_truth(&anchored, &raw, log);
    match localize_track(w, log, track, &map, &[], cfg) {
        Ok(l) => Ok(Some(LeftOut {
            user: log.name.clone(),
            localized: errors_at_ground_truth(&l.track, &l.placed.poses, log),
            anchored_pdr: pdr,
            rotation: l.placed.fit.rotation,
            margin: l.placed.fit.margin,
            matched: l.placed.matched,
            nodes: l.placed.poses.len(),
        })),
        // Its errors name the walk already.
        Err(e) => Err(e.to_string()),
    }
}
