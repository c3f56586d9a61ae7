//! Seeded starts (beyond the paper): a few walks anchored at their first waypoint, the crowd placed onto
//! their map as it grows. Each round runs the anchored pipeline on what is anchored so far, localises
//! every other walk on its map (as `rfslam localize` does) and anchors the most confident where they
//! were placed, at most doubling the map; the next round solves them all together.
use super::{run_on, PipelineOptions, PipelineResult};
use crate::config::{StartConfig, StartProtocol, Unanchored};
use crate::dataset::{Dataset, GroundTruth};
use crate::error::Result;
use crate::stages::evaluate::ErrorStats;
use crate::stages::floor_plan::share_inside;
use crate::stages::localize::{errors_at_ground_truth, LocalizedWalk};
use crate::stages::seeded::{
    not_confident, seeds, Confidence, PlacedWalk, SeededReport, UnplacedWalk,
};
use std::collections::BTreeMap;

/// `ds` with only the anchors as waypoints: each anchored walk's one waypoint, no other walk's.
fn view(ds: &Dataset, anchors: &BTreeMap<usize, GroundTruth>) -> Dataset {
    let mut v = ds.clone();
    for (u, log) in v.users.iter_mut().enumerate() {
        log.ground_truth = anchors.get(&u).map(|g| vec![*g]).unwrap_or_default();
    }
    v
}

/// Runs `ds` under seeded starts.
pub(super) fn run(ds: &Dataset, opts: &PipelineOptions) -> Result<PipelineResult> {
    opts.config.validate()?;
    let s = &opts.config.start;
    let seeds = seeds(ds, s)?;
    let mut anchors: BTreeMap<usize, GroundTruth> = (seeds.iter())
        .map(|&u| (u, ds.users[u].ground_truth[0]))
        .collect();
    // Each round is an anchored run; the seeded keys are this loop's, not the round's.
    let mut inner = opts.clone();
    inner.config.start = StartConfig {
        protocol: StartProtocol::Anchored,
        unanchored: Unanchored::Localize,
        ..StartConfig {
            anchor_xy_variance: s.anchor_xy_variance,
            anchor_heading_variance: s.anchor_heading_variance,
            ..StartConfig::default()
        }
    };
    let started_at = std::time::SystemTime::now();
    // With a floor plan, a placement through walls is not confident (the plan is read once here).
    let plan = super::floor_plan::load(ds, &opts.config)?;
    let why_not = |w: &LocalizedWalk| {
        let inside = plan
            .as_ref()
            .and_then(|p| share_inside(&p.area, w.placed.poses.iter().map(|q| [q.x, q.y])));
        not_confident(w, Confidence::seeded(s), s, inside)
    };
    let mut placed: Vec<PlacedWalk> = Vec::new();
    let mut round = 0;
    let last = loop {
        inner.placed_walks = (anchors.keys())
            .filter(|u| !seeds.contains(u))
            .map(|&u| (u, s.placed_xy_variance))
            .collect();
        opts.progress.step(&format!(
            "seeded solve {}: {} anchored walks ({} seeds, {} placed), then the other {} localised on their map",
            round + 1,
            anchors.len(),
            seeds.len(),
            placed.len(),
            ds.users.len() - anchors.len()
        ));
        let r = run_on(&view(ds, &anchors), ds, &inner)?;
        let mut confident: Vec<_> = (r.localized.iter())
            .filter(|w| why_not(w).is_none())
            .collect();
        // The most confident first; ties by dataset order, so the rounds do not depend on threads.
        confident.sort_by(|a, b| {
            (b.placed.fit.margin.total_cmp(&a.placed.fit.margin)).then(a.user.cmp(&b.user))
        });
        confident.truncate(anchors.len());
        if confident.is_empty() || round == s.grow_rounds {
            break r;
        }
        round += 1;
        for w in confident {
            let (first, at) = (&w.track.nodes[0], &w.placed.poses[0]);
            let anchor = GroundTruth {
                t: first.t,
                x: at.x,
                y: at.y,
            };
            anchors.insert(w.user, anchor);
            placed.push(PlacedWalk {
                user: ds.users[w.user].name.clone(),
                round,
                margin: w
                    .placed
                    .fit
                    .margin
                    .is_finite()
                    .then_some(w.placed.fit.margin),
            });
        }
    };
    opts.progress.step(&format!(
        "seeded: {} of {} walks placed in {round} growth round{} ({} solves)",
        placed.len(),
        ds.users.len() - seeds.len(),
        if round == 1 { "" } else { "s" },
        round + 1
    ));
    let mut r = finish(ds, last, &seeds, placed, round, s, &why_not);
    // The keys the user set that a seeded run does not use (the rounds saw only their own config).
    let resolved = opts.config.for_protocol(StartProtocol::Seeded);
    let rounds_unused = std::mem::take(&mut r.setup.unused);
    r.warnings.retain(|w| !rounds_unused.contains(w));
    r.setup.unused = opts.config.unused_keys(&resolved, None);
    r.warnings.extend(r.setup.unused.iter().cloned());
    // As run: the given start section, and the provenance of the seeded run as a whole.
    r.setup.config.start = StartConfig {
        protocol: StartProtocol::Seeded,
        ..s.clone()
    };
    r.provenance = super::provenance::Provenance::of_run(
        &opts.config,
        &r.setup.config,
        &ds.source,
        (opts.input_fingerprint.as_ref())
            .filter(|(path, _)| *path == ds.source)
            .map(|(_, f)| f.as_str()),
        started_at,
    )?;
    Ok(r)
}

/// The last round's result as a seeded run's: its protocol, and what the rounds did.
fn finish(
    ds: &Dataset,
    mut r: PipelineResult,
    seeds: &[usize],
    placed: Vec<PlacedWalk>,
    rounds: usize,
    s: &StartConfig,
    why_not: &dyn Fn(&LocalizedWalk) -> Option<String>,
) -> PipelineResult {
    r.setup.protocol = StartProtocol::Seeded;
    let name = |u: usize| ds.users[u].name.clone();
    let is_placed = |n: &str| placed.iter().any(|p| p.user == n);
    let mut unplaced = Vec::new();
    for u in (0..ds.users.len()).filter(|u| !seeds.contains(u)) {
        let n = name(u);
        if is_placed(&n) {
            continue;
        }
        let reason = match r.localized.iter().find(|w| w.user == u) {
            Some(w) => why_not(w).unwrap_or_else(|| {
                let rounds = s.grow_rounds;
                format!("confident, but start.grow_rounds ({rounds}) ended the growth first")
            }),
            None => "not localised (report.json's warnings say why)".into(),
        };
        unplaced.push(UnplacedWalk { user: n, reason });
    }
    // The placed walks' errors against the truth, at their solved poses (no alignment).
    let (mut errors, mut beyond, mut scored) = (Vec::new(), 0, 0);
    for (t, tr) in r.motion.tracks.iter().enumerate() {
        let u = r.motion.user_of_track[t];
        if seeds.contains(&u) || !is_placed(&ds.users[u].name) {
            continue;
        }
        let e = errors_at_ground_truth(tr, &r.estimate.poses[t], &ds.users[u]);
        if e.is_empty() {
            continue;
        }
        scored += 1;
        if ErrorStats::from_errors(&e).median > 10.0 {
            beyond += 1;
        }
        errors.extend(e);
    }
    let report = SeededReport {
        seeds: seeds.iter().map(|&u| name(u)).collect(),
        rounds,
        placed_errors: (!errors.is_empty()).then(|| ErrorStats::from_errors(&errors)),
        placed_beyond_10m: (scored > 0).then(|| beyond as f64 / scored as f64),
        placed,
        unplaced,
    };
    if !report.unplaced.is_empty() {
        r.warnings.push(format!(
            "seeded starts: {} of {} walks not placed (report.json's seeded.unplaced says why)",
            report.unplaced.len(),
            ds.users.len() - seeds.len()
        ));
    }
    r.seeded = Some(report);
    r
}
