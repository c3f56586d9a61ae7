//! Radio-map localisation (the paper's stated next step): a new walk is placed on an existing map. Each
//! of its fingerprints is matched to the map's most similar ones (weighted kNN); their mean position,
//! with the learned var(d|s) of the best similarity as its variance, becomes a position prior on the node
//! (Cauchy-robust: a wrong match must not drag the walk), the compass a heading prior; the walk's PDR
//! joins the nodes, and the small pose graph is solved.
use crate::config::Config;
use crate::dataset::{BssidTable, Reading, Scan, UserLog};
use crate::error::{Error, Result};
use crate::evaluate::ErrorStats;
use crate::fingerprint::Fingerprint;
use crate::graph::{EdgeKind, PoseGraph};
use crate::model::VarianceModel;
use crate::motion::Track;
use crate::noise::Information;
use crate::optimizers::{self, RustBackend, SolverOptions};
use crate::robust::{RobustLoss, RobustPolicy};
use crate::variables::Pose2;
use serde::Deserialize;
use std::path::Path;

/// Fingerprints at known positions.
#[derive(Clone, Debug, Default)]
pub struct RadioMap {
    pub positions: Vec<[f64; 2]>,
    pub fingerprints: Vec<Fingerprint>,
}

impl RadioMap {
    /// Reads `radio_map.json` as `rfslam run` writes it; its BSSIDs are interned into `bssids` so the
    /// map's fingerprints and a walk read with the same table share ids.
    pub fn load(path: &Path, bssids: &mut BssidTable, cfg: &Config) -> Result<Self> {
        #[derive(Deserialize)]
        struct Entry {
            x: f64,
            y: f64,
            readings: Vec<(u32, f64)>,
        }
        #[derive(Deserialize)]
        struct File {
            bssids: Vec<String>,
            fingerprints: Vec<Entry>,
        }
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let f: File = serde_json::from_str(&text)
            .map_err(|e| Error::parse(path, e.line(), format!("not a radio map: {e}")))?;
        let ids: Vec<u32> = f.bssids.iter().map(|b| bssids.intern(b)).collect();
        let mut map = RadioMap::default();
        for (k, e) in f.fingerprints.iter().enumerate() {
            if !(e.x.is_finite() && e.y.is_finite()) {
                return Err(Error::Invalid(format!(
                    "{}: fingerprint {k} has a non-finite position",
                    path.display()
                )));
            }
            let mut readings = Vec::with_capacity(e.readings.len());
            for &(b, rss) in &e.readings {
                let id = *ids.get(b as usize).ok_or_else(|| {
                    Error::Invalid(format!(
                        "{}: fingerprint {k} names BSSID index {b}, beyond the {} listed",
                        path.display(),
                        ids.len()
                    ))
                })?;
                readings.push(Reading {
                    bssid: id,
                    rss_dbm: rss,
                });
            }
            readings.sort_by_key(|r| r.bssid);
            readings.dedup_by_key(|r| r.bssid);
            map.push([e.x, e.y], &Scan { t: 0.0, readings }, cfg);
        }
        if map.positions.is_empty() {
            return Err(Error::Invalid(format!(
                "{}: the radio map is empty",
                path.display()
            )));
        }
        Ok(map)
    }

    pub fn push(&mut self, position: [f64; 2], scan: &Scan, cfg: &Config) {
        self.positions.push(position);
        self.fingerprints
            .push(Fingerprint::from_scan(scan, &cfg.fingerprint));
    }

    /// The `k` most similar map fingerprints at least `threshold` similar: `(similarity, index)`, best
    /// first (ties by index).
    pub fn nearest(&self, f: &Fingerprint, k: usize, threshold: f64) -> Vec<(f64, usize)> {
        let mut best: Vec<(f64, usize)> = self
            .fingerprints
            .iter()
            .enumerate()
            .map(|(i, g)| (f.similarity(g), i))
            .filter(|(s, _)| *s >= threshold)
            .collect();
        best.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        best.truncate(k);
        best
    }
}

/// Localisation settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalizeOptions {
    /// Map fingerprints averaged per node.
    pub k: usize,
    /// Matches below this similarity are ignored.
    pub similarity_threshold: f64,
    /// Cauchy scale on the position priors (whitened).
    pub prior_loss: f64,
    /// Heading variance of the compass prior, rad^2.
    pub heading_variance: f64,
}

impl Default for LocalizeOptions {
    fn default() -> Self {
        LocalizeOptions {
            k: 5,
            similarity_threshold: 0.7,
            prior_loss: 1.0,
            heading_variance: 0.1,
        }
    }
}

/// A walk placed on the map: a pose per node of its track and how many nodes had a match.
#[derive(Clone, Debug)]
pub struct Localized {
    pub poses: Vec<Pose2>,
    pub matched: usize,
}

/// Places `track` (its fingerprints `fps`, one per node) on `map`.
pub fn localize(
    track: &Track,
    fps: &[Fingerprint],
    map: &RadioMap,
    model: &VarianceModel,
    opts: &LocalizeOptions,
) -> Result<Localized> {
    // Per node: the weighted mean of its matches and the variance of its best similarity.
    let fixes: Vec<Option<([f64; 2], f64)>> = fps
        .iter()
        .map(|f| {
            let near = map.nearest(f, opts.k, opts.similarity_threshold);
            let (s0, _) = *near.first()?;
            let w: f64 = near.iter().map(|(s, _)| s).sum();
            let x = near
                .iter()
                .map(|(s, i)| s * map.positions[*i][0])
                .sum::<f64>()
                / w;
            let y = near
                .iter()
                .map(|(s, i)| s * map.positions[*i][1])
                .sum::<f64>()
                / w;
            Some(([x, y], model.variance(s0)))
        })
        .collect();
    let matched = fixes.iter().flatten().count();
    if matched == 0 {
        return Err(Error::Invalid(format!(
            "{}: no fingerprint of the walk matches the map (similarity >= {})",
            track.user, opts.similarity_threshold
        )));
    }
    // Initial guess: the PDR moved by the median offset to its fixes.
    let median = |mut v: Vec<f64>| {
        v.sort_by(|a, b| a.total_cmp(b));
        v[v.len() / 2]
    };
    let offsets: Vec<[f64; 2]> = track
        .nodes
        .iter()
        .zip(&fixes)
        .filter_map(|(n, f)| f.map(|(p, _)| [p[0] - n.pose.x, p[1] - n.pose.y]))
        .collect();
    let (dx, dy) = (
        median(offsets.iter().map(|o| o[0]).collect()),
        median(offsets.iter().map(|o| o[1]).collect()),
    );
    let mut g = PoseGraph::new();
    for (k, n) in track.nodes.iter().enumerate() {
        g.add_vertex(
            k as u64,
            Pose2::new(n.pose.x + dx, n.pose.y + dy, n.pose.theta),
        )
        .map_err(|e| Error::Invalid(format!("{}: {e}", track.user)))?;
    }
    for e in &track.edges {
        g.add_edge(
            Some(e.from as u64),
            (e.from + 1) as u64,
            e.measurement,
            e.information,
            EdgeKind::Odometry,
        )
        .map_err(|e| Error::Invalid(format!("{}: {e}", track.user)))?;
    }
    for (k, (n, f)) in track.nodes.iter().zip(&fixes).enumerate() {
        let Some((p, var)) = f else { continue };
        let info = Information::from_variances([*var, *var, opts.heading_variance])
            .map_err(|e| Error::Invalid(format!("fix variance {var}: {e}")))?;
        g.add_edge(
            None,
            k as u64,
            Pose2::new(p[0], p[1], n.pose.theta),
            info,
            EdgeKind::Prior,
        )
        .map_err(|e| Error::Invalid(format!("{}: {e}", track.user)))?;
    }
    let mut robust = RobustPolicy::none();
    robust.set(EdgeKind::Prior, Some(RobustLoss::Cauchy(opts.prior_loss)));
    let options = SolverOptions {
        robust,
        ..Default::default()
    };
    let solution = optimizers::solve(&g, &RustBackend, &options)?;
    Ok(Localized {
        poses: solution.poses,
        matched,
    })
}

/// Errors at every ground-truth sample within the track's time span, `poses` (one per node) interpolated
/// at it, in the ground truth's frame (the evaluation of [`crate::evaluate::accuracy`], unaligned).
pub fn errors_at_ground_truth(track: &Track, poses: &[Pose2], log: &UserLog) -> Vec<f64> {
    crate::evaluate::accuracy(
        std::slice::from_ref(track),
        &[poses.to_vec()],
        &[log],
        false,
    )
    .map(|a| a.errors.iter().map(|e| e.1).collect())
    .unwrap_or_default()
}

/// Leave-one-walk-out on a floor: each walk in turn is left out of a pipeline run (with `cfg`) whose
/// estimate becomes the radio map, then localised on it. Returns the errors of the localised walks and
/// of the same walks' raw PDR anchored at their first waypoint, and the walks that could not be placed.
pub struct LeaveOneOut {
    pub localized: ErrorStats,
    pub anchored_pdr: ErrorStats,
    pub walks: usize,
    pub failed: Vec<String>,
}

/// `progress`: count the walks done on a terminal.
pub fn leave_one_out(
    ds: &crate::dataset::Dataset,
    cfg: &Config,
    opts: &LocalizeOptions,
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
            let out = leave_out(ds, w, cfg, opts);
            counter.tick();
            out
        })
        .collect();
    counter.finish();
    let (mut loc, mut pdr, mut failed, mut walks) = (Vec::new(), Vec::new(), Vec::new(), 0);
    for (l, p, f) in per_walk {
        if let Some(f) = f {
            failed.push(f);
        } else if !l.is_empty() {
            walks += 1;
            loc.extend(l);
            pdr.extend(p);
        }
    }
    Ok(LeaveOneOut {
        localized: ErrorStats::from_errors(&loc),
        anchored_pdr: ErrorStats::from_errors(&pdr),
        walks,
        failed,
    })
}

/// One walk left out: its errors localised on the map of the others and as anchored PDR, or why it failed
/// (nothing at all for a walk without two scans with motion).
type WalkErrors = (Vec<f64>, Vec<f64>, Option<String>);

fn leave_out(
    ds: &crate::dataset::Dataset,
    w: usize,
    cfg: &Config,
    opts: &LocalizeOptions,
) -> WalkErrors {
    let log = &ds.users[w];
    let fail = |e: Error| (Vec::new(), Vec::new(), Some(format!("{}: {e}", log.name)));
    let Ok(track) = crate::pipeline::user_track(log, &with_protocol(cfg, false)) else {
        return (Vec::new(), Vec::new(), None);
    };
    if track.nodes.len() < 2 {
        return (Vec::new(), Vec::new(), None);
    }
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
    let mut map = RadioMap::default();
    for (t, tr) in r.tracks.iter().enumerate() {
        let u = &rest.users[r.user_of_track[t]];
        for (k, n) in tr.nodes.iter().enumerate() {
            let p = r.estimate[t][k];
            map.push([p.x, p.y], &u.scans[n.scan], cfg);
        }
    }
    let fps: Vec<Fingerprint> = track
        .nodes
        .iter()
        .map(|n| Fingerprint::from_scan(&log.scans[n.scan], &cfg.fingerprint))
        .collect();
    let anchored = match crate::pipeline::user_track(log, &with_protocol(cfg, true)) {
        Ok(a) => a,
        Err(e) => return fail(e),
    };
    let raw: Vec<Pose2> = anchored.nodes.iter().map(|n| n.pose).collect();
    let pdr = errors_at_ground_truth(&anchored, &raw, log);
    match localize(&track, &fps, &map, &r.model, opts) {
        Ok(l) => (errors_at_ground_truth(&track, &l.poses, log), pdr, None),
        // Its errors name the walk already.
        Err(e) => (Vec::new(), Vec::new(), Some(e.to_string())),
    }
}

fn with_protocol(cfg: &Config, anchored: bool) -> Config {
    let mut c = cfg.clone();
    c.start.protocol = if anchored {
        crate::config::StartProtocol::Anchored
    } else {
        crate::config::StartProtocol::Common
    };
    c
}
