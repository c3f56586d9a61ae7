//! The minimisers (Levenberg–Marquardt, dogleg, Gauss–Newton) and LAGO's initial guess on graphs made
//! here: the same optimum from every combination, bit for bit on a repeat, LAGO exact on a consistent
//! graph, several components with priors and fixed vertices, and the fallbacks `auto` takes.
use rfslam_graph::optimizers::{self, InitialGuess, Minimizer, RustBackend, SolverOptions};
use rfslam_graph::robust::{RobustLoss, RobustPolicy};
use rfslam_graph::synth::GridWorld;
use rfslam_graph::{EdgeKind, Information, Pose2, PoseGraph};

fn tight(minimizer: Minimizer, init: InitialGuess) -> SolverOptions {
    SolverOptions {
        minimizer,
        init,
        max_iterations: 500,
        function_tolerance: 1e-12,
        parameter_tolerance: 1e-12,
        ..Default::default()
    }
}

#[test]
fn every_minimizer_from_every_start_reaches_one_optimum_and_repeats_bit_for_bit() {
    let g = GridWorld {
        poses: 300,
        seed: 4,
        ..Default::default()
    }
    .generate()
    .graph;
    let reference = optimizers::solve(
        &g,
        &RustBackend,
        &tight(Minimizer::LevenbergMarquardt, InitialGuess::Odometry),
    )
    .unwrap()
    .summary
    .final_chi2;
    for m in [
        Minimizer::LevenbergMarquardt,
        Minimizer::Dogleg,
        Minimizer::GaussNewton,
    ] {
        for init in [
            InitialGuess::Odometry,
            InitialGuess::Lago,
            InitialGuess::Auto,
        ] {
            let o = tight(m, init);
            let a = optimizers::solve(&g, &RustBackend, &o).unwrap();
            let b = optimizers::solve(&g, &RustBackend, &o).unwrap();
            let what = format!("{} from {}", m.name(), init.name());
            assert_eq!(
                a.summary.termination,
                Some(optimizers::Termination::Convergence),
                "{what}: {}",
                a.summary.message
            );
            let rel = (a.summary.final_chi2 - reference).abs() / reference;
            assert!(
                rel < 1e-9,
                "{what}: {} vs {reference}",
                a.summary.final_chi2
            );
            let bits = |s: &optimizers::Solution| -> Vec<u64> {
                s.poses
                    .iter()
                    .flat_map(|p| p.to_array().map(f64::to_bits))
                    .collect()
            };
            assert_eq!(bits(&a), bits(&b), "{what} differs on a repeat");
            assert_eq!(a.summary.minimizer, m.describe());
        }
    }
}

/// A trajectory that turns through many full circles, with exact measurements: LAGO recovers it
/// exactly, whatever the unwrapping, from a start that is nowhere near.
#[test]
fn lago_is_exact_on_a_consistent_graph() {
    let n = 200;
    let truth: Vec<Pose2> = (0..n)
        .map(|k| {
            let t = k as f64 * 0.35;
            Pose2::new(10.0 * t.cos() + 0.1 * k as f64, 10.0 * t.sin(), t + 1.5)
        })
        .map(|p| Pose2::new(p.x, p.y, rfslam_graph::variables::wrap_angle(p.theta)))
        .collect();
    let mut g = PoseGraph::new();
    for k in 0..n {
        let start = if k == 0 { truth[0] } else { Pose2::IDENTITY };
        g.add_vertex(k as u64, start).unwrap();
    }
    let info = Information::from_variances([0.01, 0.02, 0.001]).unwrap();
    let mut link = |i: usize, j: usize, kind| {
        let z = truth[i].between(&truth[j]);
        g.add_edge(Some(i as u64), j as u64, z, info, kind).unwrap();
    };
    for k in 1..n {
        link(k - 1, k, EdgeKind::Odometry);
    }
    for k in (20..n).step_by(9) {
        link(k - 18, k, EdgeKind::Loop);
    }
    let o = SolverOptions {
        init: InitialGuess::Lago,
        max_iterations: 0,
        ..Default::default()
    };
    let sol = optimizers::solve(&g, &RustBackend, &o).unwrap();
    assert_eq!(sol.summary.init.used, "lago");
    assert!(sol.summary.init.chi2 < 1e-16, "{}", sol.summary.init.chi2);
    for (p, t) in sol.poses.iter().zip(&truth) {
        assert!((p.x - t.x).abs() < 1e-9 && (p.y - t.y).abs() < 1e-9);
        assert!(rfslam_graph::variables::wrap_angle(p.theta - t.theta).abs() < 1e-9);
    }
}

/// Three components: one held by a prior, one by a fixed vertex, one by nothing (the gauge): LAGO
/// starts each where the optimum is, and the solve ends where Levenberg–Marquardt does.
#[test]
fn lago_handles_components_priors_and_fixed_vertices() {
    let parts: Vec<PoseGraph> = (1..=3)
        .map(|seed| {
            GridWorld {
                poses: 150,
                seed,
                ..Default::default()
            }
            .generate()
            .graph
        })
        .collect();
    let mut g = PoseGraph::new();
    for (c, part) in parts.iter().enumerate() {
        let base = 1000 * c as u64;
        for v in part.vertices() {
            g.add_vertex(base + v.id, v.pose).unwrap();
        }
        for e in part.edges() {
            let id = |i: usize| base + part.vertices()[i].id;
            g.add_edge(
                e.from.map(id),
                id(e.to),
                e.measurement,
                e.information,
                e.kind,
            )
            .unwrap();
        }
    }
    let prior = Information::from_variances([0.1, 0.1, 0.01]).unwrap();
    g.add_edge(None, 10, Pose2::new(5.0, -3.0, 2.5), prior, EdgeKind::Prior)
        .unwrap();
    g.add_edge(None, 60, Pose2::new(9.0, 4.0, -2.0), prior, EdgeKind::Prior)
        .unwrap();
    g.set_fixed(1000 + 20, true).unwrap();
    let lm = optimizers::solve(
        &g,
        &RustBackend,
        &tight(Minimizer::LevenbergMarquardt, InitialGuess::Odometry),
    )
    .unwrap();
    let sol = optimizers::solve(&g, &RustBackend, &SolverOptions::default()).unwrap();
    assert_eq!(sol.summary.init.used, "lago", "{}", sol.summary.init.reason);
    assert_eq!(sol.summary.gauge_fixed, vec![2000]);
    assert!(
        sol.summary.init.chi2 < 1.2 * lm.summary.final_chi2,
        "{:?}",
        sol.summary.init
    );
    let rel = (sol.summary.final_chi2 - lm.summary.final_chi2).abs() / lm.summary.final_chi2;
    assert!(
        rel < 1e-5,
        "{} vs {}",
        sol.summary.final_chi2,
        lm.summary.final_chi2
    );
    // The fixed vertex stayed where it was.
    let k = g.vertex_index(1020).unwrap();
    assert_eq!(sol.poses[k], g.vertices()[k].pose);
}

#[test]
fn auto_keeps_the_given_poses_under_robust_losses_or_when_they_are_better() {
    let g = GridWorld {
        poses: 200,
        seed: 7,
        ..Default::default()
    }
    .generate()
    .graph;
    let robust = SolverOptions {
        robust: RobustPolicy::on_loops(RobustLoss::Cauchy(1.0)),
        ..Default::default()
    };
    let sol = optimizers::solve(&g, &RustBackend, &robust).unwrap();
    assert_eq!(sol.summary.init.used, "odometry");
    assert!(sol.summary.init.reason.contains("robust"));
    // Started at its own optimum, the graph keeps its poses.
    let optimum = optimizers::solve(
        &g,
        &RustBackend,
        &tight(Minimizer::Dogleg, InitialGuess::Auto),
    )
    .unwrap()
    .poses;
    let mut warm = g.clone();
    warm.set_poses(&optimum);
    let again = optimizers::solve(&warm, &RustBackend, &SolverOptions::default()).unwrap();
    assert_eq!(
        again.summary.init.used, "odometry",
        "{}",
        again.summary.init.reason
    );
    for (name, m) in [
        ("lm", Minimizer::LevenbergMarquardt),
        ("gn", Minimizer::GaussNewton),
    ] {
        assert_eq!(Minimizer::from_name(name), Some(m));
    }
    assert_eq!(InitialGuess::from_name("lago"), Some(InitialGuess::Lago));
    assert_eq!(Minimizer::from_name("newton"), None);
}

#[cfg(feature = "ceres")]
#[test]
fn ceres_has_no_gauss_newton_and_says_which_to_use() {
    let g = GridWorld {
        poses: 50,
        ..Default::default()
    }
    .generate()
    .graph;
    let o = SolverOptions {
        minimizer: Minimizer::GaussNewton,
        ..Default::default()
    };
    let e = optimizers::solve(&g, &rfslam_graph::ceres::CeresBackend, &o)
        .unwrap_err()
        .to_string();
    assert!(e.contains("Gauss-Newton") && e.contains("dogleg"), "{e}");
}

/// The dogleg's and Gauss–Newton's damping caps the diagonal; Levenberg–Marquardt keeps Ceres's bounds;
/// a damping the bounds cannot express is an options error naming it.
#[test]
fn gauss_newton_damping_caps_the_diagonal_of_the_dogleg_only() {
    let o = SolverOptions::default();
    assert_eq!(o.diagonal_bounds(), (1e-6, 1e-12 / 1e-8));
    let lm = SolverOptions {
        minimizer: Minimizer::LevenbergMarquardt,
        ..Default::default()
    };
    assert_eq!(lm.diagonal_bounds(), (1e-6, 1e32));
    let g = GridWorld::default().generate().graph;
    for bad in [0.0, f64::NAN, 1e-15] {
        let o = SolverOptions {
            gauss_newton_damping: bad,
            ..Default::default()
        };
        let err = optimizers::solve(&g, &RustBackend, &o).unwrap_err();
        assert!(err.to_string().contains("gauss_newton_damping"), "{err}");
    }
}
