//! The Rust and Ceres backends minimise the same objective: on random graphs they agree on chi2 and poses,
//! step for step under default options and to 1e-6 at a tight optimum.
#![cfg(feature = "ceres")]
mod common;

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rfslam_graph::ceres::CeresBackend;
use rfslam_graph::optimizers::{
    self, Backend, InitialGuess, Minimizer, RustBackend, SolverOptions, Termination,
};
use rfslam_graph::robust::{RobustLoss, RobustPolicy};
use rfslam_graph::synth::GridWorld;
use rfslam_graph::variables::wrap_angle;

fn tight() -> SolverOptions {
    SolverOptions {
        max_iterations: 500,
        function_tolerance: 1e-14,
        gradient_tolerance: 1e-14,
        parameter_tolerance: 1e-14,
        ..Default::default()
    }
}

fn max_pose_difference(a: &[rfslam_graph::Pose2], b: &[rfslam_graph::Pose2]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| {
            (p.x - q.x)
                .abs()
                .max((p.y - q.y).abs())
                .max(wrap_angle(p.theta - q.theta).abs())
        })
        .fold(0.0, f64::max)
}

proptest! {
    // A fixed seed: the same cases on every run.
    #![proptest_config(ProptestConfig { cases: 24, rng_seed: RngSeed::Fixed(20261213), ..ProptestConfig::default() })]

    #[test]
    fn same_optimum_on_random_graphs(
        seed in 0u64..10_000,
        poses in 20usize..300,
        sx in 0.01f64..0.2,
        st in 0.002f64..0.05,
        correlation in -0.8f64..0.8,
        robust in prop::bool::ANY,
    ) {
        let world = GridWorld { poses, seed, sigma: [sx, 0.5 * sx, st], correlation, ..Default::default() };
        let g = world.generate().graph;
        let mut o = tight();
        if robust {
            o.robust = RobustPolicy::on_loops(RobustLoss::Huber(1.0));
        }
        let r = optimizers::solve(&g, &RustBackend, &o).unwrap();
        let c = optimizers::solve(&g, &CeresBackend, &o).unwrap();
        prop_assert_eq!(r.summary.termination, Some(Termination::Convergence), "{}", r.summary.message);
        prop_assert_eq!(c.summary.termination, Some(Termination::Convergence), "{}", c.summary.message);
        // The objective is the same function on both sides of the FFI.
        prop_assert!((r.summary.initial_cost - c.summary.initial_cost).abs() <= 1e-9 * c.summary.initial_cost.max(1.0));
        let rel = (r.summary.final_cost - c.summary.final_cost).abs() / c.summary.final_cost.max(1e-12);
        prop_assert!(rel <= 1e-6, "final cost rust {} ceres {}", r.summary.final_cost, c.summary.final_cost);
        let d = max_pose_difference(&r.poses, &c.poses);
        prop_assert!(d <= 1e-6, "poses differ by {d}");
    }
}

#[test]
fn same_iterations_under_default_options() {
    // The defaults (dogleg from LAGO), and each trust-region strategy from the given poses and LAGO.
    let mut variants = vec![SolverOptions::default()];
    for minimizer in [Minimizer::LevenbergMarquardt, Minimizer::Dogleg] {
        for init in [InitialGuess::Odometry, InitialGuess::Lago] {
            variants.push(SolverOptions {
                minimizer,
                init,
                ..Default::default()
            });
        }
    }
    for o in &variants {
        for seed in 1..6 {
            let g = GridWorld {
                poses: 400,
                seed,
                ..Default::default()
            }
            .generate()
            .graph;
            let r = optimizers::solve(&g, &RustBackend, o).unwrap();
            let c = optimizers::solve(&g, &CeresBackend, o).unwrap();
            let what = format!("seed {seed}, {} from {}", o.minimizer.name(), o.init.name());
            assert_eq!(r.summary.iterations, c.summary.iterations, "{what}");
            assert_eq!(
                r.summary.successful_steps, c.summary.successful_steps,
                "{what}"
            );
            let rel = (r.summary.final_chi2 - c.summary.final_chi2).abs() / c.summary.final_chi2;
            assert!(
                rel < 1e-8,
                "{what}: {} vs {}",
                r.summary.final_chi2,
                c.summary.final_chi2
            );
        }
    }
}

/// CHOLMOD's BLAS calls bind to the system's `libblas.so.3` choice (Debian's alternatives), not to the
/// ATLAS library that Debian's libceres also names; the summary says which file it is.
#[test]
fn ceres_runs_on_the_systems_blas_and_names_it() {
    let g = GridWorld {
        poses: 200,
        seed: 4,
        ..Default::default()
    }
    .generate()
    .graph;
    let c = optimizers::solve(&g, &CeresBackend, &SolverOptions::default()).unwrap();
    let ls = &c.summary.linear_solver;
    let file = ls
        .split(", BLAS ")
        .nth(1)
        .and_then(|t| t.strip_suffix(')'))
        .unwrap_or_else(|| panic!("no BLAS in {ls:?}"));
    assert!(std::path::Path::new(file).is_file(), "{ls:?}");
    let alternative = std::path::Path::new("/usr/lib/x86_64-linux-gnu/libblas.so.3");
    if alternative.exists() {
        assert_eq!(
            std::path::Path::new(file),
            std::fs::canonicalize(alternative).unwrap(),
            "{ls:?}"
        );
    }
}

/// One thread (the default): CHOLMOD's OpenMP regions run inline through the bridge's GOMP_parallel,
/// which this test binary exports (build.rs), and the summary says so; two threads reach the same optimum.
/// city10000, because CHOLMOD enters its regions only in the supernodal factorisation, which its
/// analysis picks for graphs as dense in loops as that one (not for intel or M3500).
#[test]
fn one_thread_solves_run_cholmods_openmp_regions_inline() {
    let Some(dir) = common::shared_or_skip(
        "posegraph",
        "one_thread_solves_run_cholmods_openmp_regions_inline",
    ) else {
        return;
    };
    let g = rfslam_graph::io::read_graph(&dir.join("city10000.g2o"))
        .unwrap()
        .graph;
    let one = optimizers::solve(&g, &CeresBackend, &SolverOptions::default()).unwrap();
    let ls = &one.summary.linear_solver;
    assert!(ls.contains(", OpenMP inline, "), "{ls:?}");
    let two_threads = SolverOptions {
        threads: 2,
        ..Default::default()
    };
    // Whether its regions run inline depends on the other tests' one-thread solves running meanwhile
    // (the setting is the process's, as OpenMP's own max-active-levels is); its optimum does not.
    let two = optimizers::solve(&g, &CeresBackend, &two_threads).unwrap();
    let (a, b) = (one.summary.final_chi2, two.summary.final_chi2);
    assert!((a - b).abs() <= 1e-9 * a, "{a} vs {b}");
}

#[test]
fn initial_cost_is_half_chi2_on_both_sides() {
    let g = GridWorld {
        poses: 300,
        seed: 9,
        correlation: 0.7,
        ..Default::default()
    }
    .generate()
    .graph;
    let o = SolverOptions {
        max_iterations: 0,
        init: InitialGuess::Odometry,
        ..Default::default()
    };
    let c = optimizers::solve(&g, &CeresBackend, &o).unwrap();
    let r = optimizers::solve(&g, &RustBackend, &o).unwrap();
    let chi2 = g.chi2();
    assert!((2.0 * c.summary.initial_cost - chi2).abs() <= 1e-10 * chi2);
    assert!((2.0 * r.summary.initial_cost - chi2).abs() <= 1e-10 * chi2);
    assert_eq!(c.summary.initial_chi2, chi2);
    // Stopped by the iteration limit, both say so, and say what to do.
    for s in [&c.summary, &r.summary] {
        assert_eq!(s.termination, Some(optimizers::Termination::NoConvergence));
        assert!(
            s.warnings
                .iter()
                .any(|w| w.contains("stopped before converging") && w.contains("more iterations")),
            "{:?}",
            s.warnings
        );
    }
    // A converged solve has no such warning.
    let done = optimizers::solve(&g, &RustBackend, &SolverOptions::default()).unwrap();
    assert_eq!(
        done.summary.termination,
        Some(optimizers::Termination::Convergence)
    );
    assert!(!done
        .summary
        .warnings
        .iter()
        .any(|w| w.contains("stopped before converging")));
}

#[test]
fn robust_loss_resists_outliers_on_both_backends() {
    let w = GridWorld {
        poses: 400,
        seed: 3,
        outlier_fraction: 0.15,
        ..Default::default()
    };
    let gen = w.generate();
    assert!(gen.outliers > 3, "the generator made outliers");
    let truth_error = |poses: &[rfslam_graph::Pose2]| {
        poses
            .iter()
            .zip(&gen.truth)
            .map(|(p, t)| ((p.x - t.x).powi(2) + (p.y - t.y).powi(2)).sqrt())
            .fold(0.0, f64::max)
    };
    let plain = optimizers::solve(&gen.graph, &RustBackend, &tight()).unwrap();
    for backend in [&RustBackend as &dyn Backend, &CeresBackend] {
        let o = SolverOptions {
            robust: RobustPolicy::on_loops(RobustLoss::Cauchy(1.0)),
            ..tight()
        };
        let robust = optimizers::solve(&gen.graph, backend, &o).unwrap();
        let (e_plain, e_robust) = (truth_error(&plain.poses), truth_error(&robust.poses));
        eprintln!(
            "{}: max error plain {e_plain:.3} m, cauchy {e_robust:.3} m",
            backend.name()
        );
        assert!(
            e_robust < 0.5 * e_plain,
            "{}: {e_robust} vs {e_plain}",
            backend.name()
        );
    }
}

#[test]
fn ceres_failures_come_back_as_errors() {
    let g = GridWorld {
        poses: 30,
        ..Default::default()
    }
    .generate()
    .graph;
    // Bypassing `optimizers::solve`'s validation: Ceres rejects the options in C++, which must be an Err.
    let bad = SolverOptions {
        min_lm_diagonal: 1.0,
        max_lm_diagonal: 0.5,
        ..Default::default()
    };
    let mut g = g;
    g.fix_gauge();
    let err = CeresBackend.solve(&g, &bad).unwrap_err().to_string();
    assert!(
        err.contains("ceres backend failed") && err.contains("invalid Ceres options"),
        "{err}"
    );
    // The same options through the front door are rejected before any C++ runs.
    let err = optimizers::solve(&g, &CeresBackend, &bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("min_lm_diagonal"), "{err}");
}

/// Estimating odometry scales alternates solves with closed-form scale updates: with both backends
/// solving each round, the scales agree.
#[test]
fn odometry_scales_agree() {
    let (g, tracks) = rfslam_graph::synth::stretched_tracks([1.05, 0.92], true);
    let sopts = optimizers::ScaleOptions {
        mean_fixed: false,
        tolerance: 1e-9,
        max_rounds: 500,
        ..Default::default()
    };
    let mut out = Vec::new();
    for backend in [&RustBackend as &dyn Backend, &CeresBackend] {
        let (sol, _, report) =
            optimizers::solve_estimating_scales(&g, &tracks, backend, &tight(), &sopts).unwrap();
        assert!(report.converged, "{}: {report:?}", backend.name());
        out.push((sol, report));
    }
    let (a, b) = (&out[0], &out[1]);
    for (x, y) in a.1.scales.iter().zip(&b.1.scales) {
        assert!((x - y).abs() < 1e-6, "rust {:?} ceres {:?}", a.1, b.1);
    }
    assert!(max_pose_difference(&a.0.poses, &b.0.poses) < 1e-5);
}

/// Both backends' marginal covariances at the same estimate agree: on a grid world with and without a
/// robust loss on its loops, and on the Intel benchmark (anisotropic information, 1728 poses).
#[test]
fn marginals_agree() {
    let compare = |g: &rfslam_graph::graph::PoseGraph, o: &SolverOptions, what: &str| {
        let sol = optimizers::solve(g, &RustBackend, o).unwrap();
        let r = optimizers::marginals(g, &sol.poses, &RustBackend, o).unwrap();
        let c = optimizers::marginals(g, &sol.poses, &CeresBackend, o).unwrap();
        let mut worst: f64 = 0.0;
        for (a, b) in r.covariances.iter().zip(&c.covariances) {
            match (a, b) {
                (Some(a), Some(b)) => {
                    let scale = b.abs().max().max(1e-12);
                    worst = worst.max((a - b).abs().max() / scale);
                }
                (None, None) => {}
                _ => panic!("{what}: one backend holds a vertex fixed that the other does not"),
            }
        }
        eprintln!(
            "{what}: marginals differ by {worst:.2e} (relative); rust {:.3} s, ceres {:.3} s",
            r.seconds, c.seconds
        );
        assert!(worst < 1e-6, "{what}: {worst}");
        assert_eq!(r.covariances.iter().filter(|c| c.is_none()).count(), 1);
    };
    let world = GridWorld {
        poses: 400,
        seed: 3,
        ..Default::default()
    };
    let g = world.generate().graph;
    compare(&g, &tight(), "grid world");
    let robust = SolverOptions {
        robust: RobustPolicy::on_loops(RobustLoss::Cauchy(1.0)),
        ..tight()
    };
    compare(&g, &robust, "grid world, Cauchy loops");
    if let Some(dir) = common::shared_or_skip("posegraph", "marginals_agree (intel)") {
        let g = rfslam_graph::io::read_graph(&dir.join("intel.g2o"))
            .unwrap()
            .graph;
        compare(&g, &tight(), "intel.g2o");
    }
}
