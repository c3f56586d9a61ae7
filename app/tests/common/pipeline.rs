//! Helpers shared by the pipeline tests: small generated datasets and the options they run with.
use rfslam::config::{Config, MotionSource, StartProtocol};
use rfslam::dataset::Dataset;
use rfslam::pipeline::PipelineOptions;
use rfslam::simulate::{simulate, SimConfig};

pub fn small() -> Dataset {
    simulate(&SimConfig {
        users: 3,
        duration: 300.0,
        seed: 7,
        ..Default::default()
    })
}

/// Gives every reading of user `u` a BSSID of its own (a new name in the table), so no scan of it is
/// like any other.
pub fn deafen(ds: &mut Dataset, u: usize) {
    let mut scans = std::mem::take(&mut ds.users[u].scans);
    for (k, r) in scans.iter_mut().flat_map(|s| &mut s.readings).enumerate() {
        r.bssid = ds.bssids.intern(&format!("deaf:{u}:{k}"));
    }
    ds.users[u].scans = scans;
}

pub fn count_edges(
    r: &rfslam::pipeline::PipelineResult,
    group: rfslam::config::edge_groups::EdgeGroup,
) -> usize {
    group.count(&r.solve.graph)
}

/// The Rust backend under a start protocol.
pub fn with_start(source: MotionSource, protocol: StartProtocol) -> PipelineOptions {
    let mut opts = with(source, "rust");
    opts.config.start.protocol = protocol;
    opts
}

/// The settings used for short crowdsourced walks (docs/MOTION.md): the step counter and a turning window
/// of 10 poses, under a start protocol.
pub fn short_walks(protocol: StartProtocol) -> PipelineOptions {
    let mut opts = with_start(MotionSource::Step, protocol);
    opts.config.turning.window = 10;
    opts
}

/// The paper's graph whatever the start protocol (`Config::with_papers_methods`), so each figure below
/// is one method's; `anchored_walks_on_real_floors_end_better_than_their_dead_reckoning` also checks
/// what the anchored protocol decides when nothing is set.
pub fn with(source: MotionSource, backend: &str) -> PipelineOptions {
    let mut config = Config::default().with_papers_methods();
    config.motion.source = source;
    config.solver.backend = backend.into();
    PipelineOptions {
        config,
        ..Default::default()
    }
}

/// Each track's dead reckoning passes its first waypoint at that waypoint's time: no other ground truth
/// places it (the ground truth interpolated at the first node's time would use the second waypoint).
pub fn assert_anchored_at_first_waypoints(
    tracks: &[rfslam::stages::motion::Track],
    user_of_track: &[usize],
    ds: &Dataset,
) {
    for (tr, &u) in tracks.iter().zip(user_of_track) {
        let g = ds.users[u].ground_truth[0];
        let p = rfslam::stages::motion::interpolate_pose(&tr.dense, g.t).unwrap_or(tr.dense[0].1);
        assert!(
            (p.x - g.x).hypot(p.y - g.y) < 1e-6,
            "{}: {p:?} at the first waypoint {g:?}",
            tr.user
        );
    }
}

/// One simulated phone's long walk cut into walks of 60 s with 5 s pauses, as crowdsourced walks are:
/// each piece a user of its own, recorded by one device, starting where the previous one ended.
pub fn one_phone_in_pieces(seed: u64, device: Option<&str>) -> Dataset {
    let whole = simulate(&SimConfig {
        users: 1,
        duration: 600.0,
        seed,
        ..Default::default()
    });
    let u = &whole.users[0];
    let mut ds = Dataset {
        name: "pieces".into(),
        walks_start_apart: true,
        bssids: whole.bssids.clone(),
        ..Default::default()
    };
    for k in 0..9 {
        let (t0, t1) = (k as f64 * 65.0, k as f64 * 65.0 + 60.0);
        let within = |t: f64| t >= t0 && t < t1;
        ds.users.push(rfslam::dataset::UserLog {
            name: format!("walk{k}"),
            device: device.map(str::to_string),
            scans: u.scans.iter().filter(|s| within(s.t)).cloned().collect(),
            accelerometer: u
                .accelerometer
                .iter()
                .filter(|a| within(a.t))
                .copied()
                .collect(),
            heading: u.heading.iter().filter(|h| within(h.t)).copied().collect(),
            ground_truth: u
                .ground_truth
                .iter()
                .filter(|g| within(g.t))
                .copied()
                .collect(),
            ..Default::default()
        });
    }
    ds
}

/// Every `k`th user's waypoints, taken away (and returned, for the evaluation).
pub fn strip_waypoints(ds: &mut Dataset, k: usize) -> Vec<(usize, rfslam::dataset::UserLog)> {
    (0..ds.users.len())
        .filter(|u| u % k == k - 1)
        .map(|u| {
            let log = ds.users[u].clone();
            ds.users[u].ground_truth.clear();
            (u, log)
        })
        .collect()
}

/// The localised walks' errors at their (stripped) waypoints, and the same walks' raw PDR anchored at
/// their first waypoint.
pub fn localised_errors(
    r: &rfslam::pipeline::PipelineResult,
    stripped: &[(usize, rfslam::dataset::UserLog)],
    cfg: &Config,
) -> (
    rfslam::stages::evaluate::ErrorStats,
    rfslam::stages::evaluate::ErrorStats,
) {
    use rfslam::stages::localize::errors_at_ground_truth;
    let (mut loc, mut pdr) = (Vec::new(), Vec::new());
    let mut anchored = cfg.clone();
    anchored.start.protocol = StartProtocol::Anchored;
    for w in &r.localized {
        let (_, log) = stripped.iter().find(|(u, _)| *u == w.user).unwrap();
        loc.extend(errors_at_ground_truth(&w.track, &w.placed.poses, log));
        let a = rfslam::stages::motion::walk_track(log, &anchored.motion, true, None).unwrap();
        let raw: Vec<_> = a.nodes.iter().map(|n| n.pose).collect();
        pdr.extend(errors_at_ground_truth(&a, &raw, log));
    }
    (
        rfslam::stages::evaluate::ErrorStats::from_errors(&loc),
        rfslam::stages::evaluate::ErrorStats::from_errors(&pdr),
    )
}
