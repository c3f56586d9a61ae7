//! `cargo bench --bench pipeline`: fingerprint similarity, loop-candidate search and the whole pipeline
//! on a simulated 4-user dataset of the paper's size (~2200 scans, 1702 APs), and candidate search on a
//! simulated crowd of 100k scans, candidate search and the whole pipeline (the latter also timed stage by
//! stage, with reading and writing, by `rfslam run` itself: see README); frame alignment on turned
//! Tango-like frames; and the walk refit on 100 short walks, and one walk localised on their map.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rfslam::config::{Config, MotionSource};
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, SimConfig};
use rfslam::stages::fingerprints::Fingerprint;
use rfslam::stages::loops::find_candidates;
use rfslam::stages::motion::{tango, MotionNoise};
use std::time::Duration;

/// The paper's experiment: 4 walks of ~550 s (it recorded 2179 s in all) in the calibrated building
/// (1702 APs, ~48 per fingerprint at -70 dBm).
fn paper_size() -> SimConfig {
    SimConfig {
        users: 4,
        duration: 550.0,
        ..Default::default()
    }
}

fn prepare(sim: &SimConfig) -> (Vec<rfslam::stages::motion::Track>, Vec<Vec<Fingerprint>>) {
    let ds = simulate(sim);
    let cfg = Config::default();
    let tracks: Vec<_> = ds
        .users
        .iter()
        .map(|u| tango::track(u, &MotionNoise::TANGO).unwrap())
        .collect();
    let fps = tracks
        .iter()
        .zip(&ds.users)
        .map(|(t, u)| {
            t.nodes
                .iter()
                .map(|n| Fingerprint::from_scan(&u.scans[n.scan], &cfg.fingerprint))
                .collect()
        })
        .collect();
    (tracks, fps)
}

fn benches(c: &mut Criterion) {
    let mut g = c.benchmark_group("pipeline");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let (tracks, fps) = prepare(&paper_size());
    let flat: Vec<&Fingerprint> = fps.iter().flatten().collect();
    let pairs = 1000usize;
    g.throughput(Throughput::Elements((pairs * pairs) as u64));
    g.bench_function("similarity_1000x1000", |b| {
        b.iter(|| {
            let mut s = 0.0;
            for a in flat.iter().take(pairs) {
                for c in flat.iter().skip(pairs).take(pairs) {
                    s += a.similarity(c);
                }
            }
            s
        })
    });
    g.throughput(Throughput::Elements(flat.len() as u64));
    let cfg = Config::default();
    g.bench_function("candidates_paper_size", |b| {
        b.iter(|| {
            find_candidates(
                &tracks,
                &fps,
                &cfg.loops.paper,
                cfg.loops.min_travel_same_track,
            )
            .len()
        })
    });
    let ds = simulate(&paper_size());
    for source in [MotionSource::Tango, MotionSource::Step] {
        let mut config = Config::default();
        config.motion.source = source;
        config.solver.backend = "rust".into();
        let opts = PipelineOptions {
            config,
            ..Default::default()
        };
        g.bench_function(
            format!("whole_pipeline_paper_size_{source:?}").to_lowercase(),
            |b| b.iter(|| run(&ds, &opts).unwrap().loops.edges.len()),
        );
    }
    // Beyond the paper: per-track odometry scales (tens of alternated solves) and, on top, the loops'
    // variance components.
    for (name, variances) in [("scales", false), ("scales_and_loop_variances", true)] {
        let mut config = Config::default();
        config.motion.source = MotionSource::Tango;
        config.solver.backend = "rust".into();
        config.motion.estimate_scale = true;
        if variances {
            config.solver.estimate_variances = vec![
                rfslam::config::edge_groups::EdgeGroup::FingerprintLoop,
                rfslam::config::edge_groups::EdgeGroup::TurningLoop,
            ];
        }
        let opts = PipelineOptions {
            config,
            ..Default::default()
        };
        g.bench_function(format!("whole_pipeline_paper_size_tango_{name}"), |b| {
            b.iter(|| run(&ds, &opts).unwrap().loops.edges.len())
        });
    }
    // Beyond the paper: frame alignment by WiFi, on the paper-size building with the Tango-like frames
    // turned (`rfslam simulate --turn-tango-frames`).
    let (tracks, fps) = prepare(&SimConfig {
        tango_frames_turned: true,
        ..paper_size()
    });
    let movable = vec![true; tracks.len()];
    let frames = rfslam::config::FramesConfig::default();
    g.throughput(Throughput::Elements(flat.len() as u64));
    g.bench_function("frame_alignment_paper_size", |b| {
        b.iter(|| rfslam::stages::frames::align(&tracks, &fps, &movable, &frames).aligned())
    });
    // Beyond the paper: the walk refit, on a crowdsourced floor's shape (100 one-minute step-counter
    // walks from anywhere, anchored at their first ground-truth position), after the pipeline's solve.
    let floor = simulate(&SimConfig {
        users: 100,
        duration: 60.0,
        start_anywhere: true,
        ..paper_size()
    });
    let mut config = Config::default();
    config.motion.source = MotionSource::Step;
    config.start.protocol = rfslam::config::StartProtocol::Anchored;
    config.turning.window = 10;
    config.solver.backend = "rust".into();
    // The paper's graph (as the bench measured before the anchored defaults): the refit below is timed
    // on the plain solve, and the map reads fingerprints as `config` does.
    let config = config.with_papers_methods();
    let solved = run(
        &floor,
        &PipelineOptions {
            config: config.clone(),
            ..Default::default()
        },
    )
    .unwrap();
    g.throughput(Throughput::Elements(solved.counts.nodes as u64));
    g.bench_function("refit_100_walks_of_60s", |b| {
        b.iter(|| {
            rfslam::stages::refit::refit(
                &solved.motion.tracks,
                &solved.estimate.poses,
                &solved.radio.fingerprints,
                &[],
                &config.refit,
                None,
            )
            .1
            .mean_shift
        })
    });
    // A walk with no waypoint placed on that floor's map (`start.unanchored`, `rfslam localize`).
    let scans = |t: usize| floor.users[solved.motion.user_of_track[t]].scans.as_slice();
    let map = rfslam::stages::localize::RadioMap::of_walks(
        &solved.motion.tracks,
        &solved.estimate.poses,
        None,
        scans,
        &config,
    );
    let walk = &floor.users[0];
    g.throughput(Throughput::Elements(1));
    g.bench_function("localize_60s_walk_on_100_walks_map", |b| {
        b.iter(|| {
            rfslam::stages::localize::localize_user(0, walk, &map, &config)
                .unwrap()
                .unwrap()
                .placed
                .matched
        })
    });
    let (tracks, fps) = prepare(&SimConfig {
        users: 100,
        duration: 1000.0,
        ..paper_size()
    });
    let n: usize = fps.iter().map(|f| f.len()).sum();
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("candidates_crowd_100k", |b| {
        b.iter(|| {
            find_candidates(
                &tracks,
                &fps,
                &cfg.loops.paper,
                cfg.loops.min_travel_same_track,
            )
            .len()
        })
    });
    // The whole crowd (Tango-like, Rust backend): ~25 s a run, so the fewest samples criterion allows.
    let crowd = simulate(&SimConfig {
        users: 100,
        duration: 1000.0,
        ..paper_size()
    });
    let mut config = Config::default();
    config.motion.source = MotionSource::Tango;
    config.solver.backend = "rust".into();
    let opts = PipelineOptions {
        config,
        ..Default::default()
    };
    g.sample_size(10).measurement_time(Duration::from_secs(60));
    g.bench_function("whole_pipeline_crowd_100k_tango", |b| {
        b.iter(|| run(&crowd, &opts).unwrap().loops.edges.len())
    });
    g.finish();
}

criterion_group!(pipeline, benches);
criterion_main!(pipeline);
