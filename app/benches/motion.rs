//! `cargo bench --bench motion`: reading a whole ILC floor, step-counter PDR over it, the whole pipeline
//! on it (the anchored protocol's defaults, and the paper's graph; from ../shared/data/ilc20, skipped
//! when absent), and ICP turning matching for a batch of candidate pairs (generated). Throughput is
//! printed as elements per second (walks, accelerometer samples, pairs).
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rfslam::dataset::{ilc::IlcOptions, Dataset};
use rfslam::pipeline::PipelineOptions;
use rfslam::stages::motion::{MotionNoise, Pdr};
use rfslam::stages::turning::TurnMatcher;
use rfslam_graph::variables::Pose2;
use std::path::PathBuf;
use std::time::Duration;

fn floor_dir() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join("../shared/data/ilc20/site1/F4");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!("SKIPPED ILC benches: {} is not present", d.display());
        None
    }
}

fn ilc(c: &mut Criterion) {
    let Some(dir) = floor_dir() else { return };
    let mut g = c.benchmark_group("ilc_F4");
    g.sample_size(10).measurement_time(Duration::from_secs(6));
    let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    g.throughput(Throughput::Elements(ds.users.len() as u64));
    g.bench_function("read_floor", |b| {
        b.iter(|| Dataset::open(&dir, &IlcOptions::default()).unwrap())
    });
    let samples: usize = ds.users.iter().map(|u| u.accelerometer.len()).sum();
    g.throughput(Throughput::Elements(samples as u64));
    let pdr = Pdr::default();
    g.bench_function("pdr_floor", |b| {
        b.iter(|| {
            ds.users
                .iter()
                .filter_map(|u| pdr.track(u, Pose2::IDENTITY, &MotionNoise::PDR).ok())
                .map(|t| t.nodes.len())
                .sum::<usize>()
        })
    });
    // What `rfslam run FLOOR` does after reading (the Rust backend, so the bench needs no Ceres), and
    // the same with the paper's graph pinned (`configs/anchored.toml`'s five keys).
    g.throughput(Throughput::Elements(ds.users.len() as u64));
    let mut defaults = PipelineOptions::default();
    defaults.config.solver.backend = "rust".into();
    let mut papers = defaults.clone();
    papers.config = papers.config.with_papers_methods();
    for (name, opts) in [("defaults", &defaults), ("papers_graph", &papers)] {
        g.bench_function(format!("pipeline_floor_anchored_{name}"), |b| {
            b.iter(|| rfslam::pipeline::run(&ds, opts).unwrap().counts.nodes)
        });
    }
    g.finish();
}

/// An L-shaped walk (one pose per metre) with a little noise, turning left after `before` metres.
fn l_walk(before: usize, jitter: f64) -> Vec<Pose2> {
    let mut poses = vec![Pose2::IDENTITY];
    for k in 1..60usize {
        let (x, y, th) = if k <= before {
            (k as f64, 0.0, 0.0)
        } else {
            (
                before as f64,
                (k - before) as f64,
                std::f64::consts::FRAC_PI_2,
            )
        };
        let n = (k as f64 * 12.9898 + jitter).sin() * 0.1;
        poses.push(Pose2::new(x + n, y - n, th));
    }
    poses
}

fn turn_matching(c: &mut Criterion) {
    let tracks: Vec<Vec<Pose2>> = (0..20).map(|k| l_walk(20 + k % 5, k as f64)).collect();
    let pairs: Vec<_> = (0..1000)
        .map(|k| ((k % 20, 20 + k % 5), ((k * 7) % 20, 20 + (k * 7) % 5)))
        .collect();
    let m = TurnMatcher::default();
    let mut g = c.benchmark_group("turning");
    g.sample_size(10).measurement_time(Duration::from_secs(6));
    g.throughput(Throughput::Elements(pairs.len() as u64));
    g.bench_function("match_1000_pairs", |b| {
        b.iter(|| {
            m.compare_all(&tracks, &pairs)
                .iter()
                .filter(|r| r.is_some_and(|r| r.is_match))
                .count()
        })
    });
    g.finish();
}

criterion_group!(benches, ilc, turn_matching);
criterion_main!(benches);
