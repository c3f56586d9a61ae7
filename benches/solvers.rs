//! `cargo bench --bench solvers`: both backends on M3500, intel, MITb and city10000 from ../shared/data,
//! one thread, timed from the file's initial guess to the optimum: with the default options (the dogleg
//! from LAGO's initial guess, `defaults`) and as Ceres solves (Levenberg–Marquardt from the file's
//! poses, `lm_odometry`, up to 1000 iterations).
//! A synthetic grid graph is benchmarked too, so the bench runs without the shared data. The `marginals`
//! group times each backend's marginal covariances of every pose at the optimum (grid and intel). The
//! `solvers3` group times both backends' 3-D solves (defaults: the dogleg from the chordal guess) on
//! ../shared/data/posegraph3d's sphere2500, parking-garage and torus3D.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use rfslam_graph::optimizers::{self, InitialGuess, Minimizer, SolverOptions};
use rfslam_graph::synth::GridWorld;
use rfslam_graph::PoseGraph;
use std::path::PathBuf;
use std::time::Duration;

fn graphs() -> Vec<(String, PoseGraph)> {
    let mut out = vec![(
        "grid2000".to_string(),
        GridWorld {
            poses: 2000,
            ..Default::default()
        }
        .generate()
        .graph,
    )];
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/posegraph");
    for name in ["M3500", "intel", "MITb", "city10000"] {
        let path = dir.join(format!("{name}.g2o"));
        match rfslam_graph::io::read_graph(&path) {
            Ok(l) => out.push((name.to_string(), l.graph)),
            Err(e) => eprintln!("SKIPPED {name}: {e}"),
        }
    }
    out
}

fn solvers(c: &mut Criterion) {
    let variants = [
        ("defaults", SolverOptions::default()),
        (
            "lm_odometry",
            SolverOptions {
                minimizer: Minimizer::LevenbergMarquardt,
                init: InitialGuess::Odometry,
                max_iterations: 1000,
                ..Default::default()
            },
        ),
    ];
    let mut group = c.benchmark_group("solvers");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    for (name, graph) in graphs() {
        for backend in rfslam_graph::backends::available() {
            let b = rfslam_graph::backends::by_name(backend).unwrap();
            for (variant, options) in &variants {
                let id = BenchmarkId::new(format!("{backend}/{variant}"), &name);
                group.bench_with_input(id, &graph, |bench, g| {
                    bench.iter(|| optimizers::solve(g, b.as_ref(), options).unwrap())
                });
            }
        }
    }
    group.finish();
}

fn marginals(c: &mut Criterion) {
    let options = SolverOptions::default();
    let mut group = c.benchmark_group("marginals");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    for (name, graph) in graphs()
        .into_iter()
        .filter(|(n, _)| n == "grid2000" || n == "intel")
    {
        let rust = optimizers::RustBackend;
        let optimum = optimizers::solve(&graph, &rust, &options).unwrap().poses;
        for backend in rfslam_graph::backends::available() {
            let b = rfslam_graph::backends::by_name(backend).unwrap();
            group.bench_with_input(BenchmarkId::new(backend, &name), &graph, |bench, g| {
                bench.iter(|| optimizers::marginals(g, &optimum, b.as_ref(), &options).unwrap())
            });
        }
    }
    group.finish();
}

fn solvers3(c: &mut Criterion) {
    let mut group = c.benchmark_group("solvers3");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(8))
        .warm_up_time(Duration::from_secs(1));
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/posegraph3d");
    for name in ["sphere2500", "parking-garage", "torus3D"] {
        let graph = match rfslam_graph::io::read_graph3(&dir.join(format!("{name}.g2o"))) {
            Ok(l) => l.graph,
            Err(e) => {
                eprintln!("SKIPPED {name}: {e}");
                continue;
            }
        };
        for backend in rfslam_graph::backends::available() {
            let b = rfslam_graph::backends::by_name(backend).unwrap();
            let options = SolverOptions::default();
            group.bench_with_input(BenchmarkId::new(backend, name), &graph, |bench, g| {
                bench.iter(|| optimizers::solve3(g, b.as_ref(), &options).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, solvers, marginals, solvers3);
criterion_main!(benches);
