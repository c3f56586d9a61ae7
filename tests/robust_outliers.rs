//! False loops cannot break the recommended loop loss (DCS, `dcs:1`): with 1000 random (and 100
//! grouped) Vertigo-style false loops on M3500, intel and city10000, the vertex RMSE against the clean
//! solution after one rigid alignment is at most max(0.1 m, 1 % of the clean graph's extent), at least
//! 99 % of the false loops are rejected and 99 % of the true ones kept. Without false loops the robust
//! solve ends at the clean optimum. GNC runs above both backends and agrees between them.
mod common;

use rfslam_graph::optimizers::{self, Backend, PlainFirst, RustBackend, SolverOptions};
use rfslam_graph::outliers::{
    add_false_loops, aligned_rmse, extent, rejection_shares, OutlierKind,
};
use rfslam_graph::robust::{RobustLoss, RobustPolicy};
use rfslam_graph::synth::GridWorld;
use rfslam_graph::{EdgeKind, Information, Pose2, PoseGraph};

/// The README's loss for loops.
const RECOMMENDED: RobustLoss = RobustLoss::Dcs(1.0);
const SEED: u64 = 1;

fn robust() -> SolverOptions {
    SolverOptions {
        robust: RobustPolicy::on_loops(RECOMMENDED),
        ..Default::default()
    }
}

fn check(graph: &str, count: usize, kind: OutlierKind, backend: &dyn Backend) {
    let Some(dir) = common::shared_or_skip("posegraph", "robust_outliers") else {
        return;
    };
    let g = rfslam_graph::io::read_graph(&dir.join(format!("{graph}.g2o")))
        .unwrap()
        .graph;
    let clean = optimizers::solve(&g, backend, &SolverOptions::default()).unwrap();
    let noisy = add_false_loops(&g, count, kind, SEED).unwrap();
    let sol = optimizers::solve(&noisy.graph, backend, &robust()).unwrap();
    let rmse = aligned_rmse(&sol.poses, &clean.poses);
    let bound = (0.01 * extent(&clean.poses)).max(0.1);
    let (rejected, kept) =
        rejection_shares(&noisy.graph, &sol.summary.edge_weights, &noisy.false_loops);
    eprintln!(
        "{} {graph} {count} {kind:?}: RMSE {rmse:.4} m (bound {bound:.3}), false rejected {:.2} %, true kept {:.2} %",
        backend.name(),
        100.0 * rejected,
        100.0 * kept
    );
    assert!(rmse <= bound, "{graph}: RMSE {rmse} > {bound}");
    assert!(rejected >= 0.99, "{graph}: {rejected}");
    assert!(kept >= 0.99, "{graph}: {kept}");
    let loops = sol
        .summary
        .groups
        .iter()
        .find(|s| s.name == "loop")
        .unwrap();
    assert!(loops.rejected >= noisy.false_loops.len() * 99 / 100);
    // The plain solve first saw the false loops, and the robust solve ran.
    assert!(
        matches!(sol.summary.plain_first, PlainFirst::RejectedAtStart { edges } if edges > 0),
        "{:?}",
        sol.summary.plain_first
    );
}

#[test]
fn dcs_rejects_random_false_loops() {
    for graph in ["M3500", "intel", "city10000"] {
        check(graph, 1000, OutlierKind::Random, &RustBackend);
    }
}

#[test]
fn dcs_rejects_grouped_false_loops() {
    for graph in ["M3500", "intel", "city10000"] {
        check(graph, 100, OutlierKind::Grouped, &RustBackend);
    }
}

#[cfg(feature = "ceres")]
#[test]
fn dcs_rejects_false_loops_on_ceres() {
    check(
        "intel",
        1000,
        OutlierKind::Random,
        &rfslam_graph::ceres::CeresBackend,
    );
}

/// Without false loops DCS and GNC-TLS end at every shared graph's clean optimum (the plain default
/// solve's; on MITb below the README's reference, `tests/reference_optima.rs`): the plain solve they
/// run first rejects no edge there, so it stands.
#[test]
fn robust_losses_keep_the_clean_optimum() {
    let Some(dir) = common::shared_or_skip("posegraph", "robust_clean_optimum") else {
        return;
    };
    let readme = std::fs::read_to_string(dir.join("../README.md")).unwrap();
    let refs = common::reference_chi2(&readme);
    assert!(refs.len() >= 7);
    // The README's table also lists the 3-D graphs of posegraph3d/.
    for (file, _) in refs.iter().filter(|(f, _)| dir.join(f).exists()) {
        let g = rfslam_graph::io::read_graph(&dir.join(file)).unwrap().graph;
        let clean = optimizers::solve(&g, &RustBackend, &SolverOptions::default())
            .unwrap()
            .summary
            .final_chi2;
        for loss in [RECOMMENDED, "gnc:tls".parse().unwrap()] {
            let o = SolverOptions {
                robust: RobustPolicy::on_loops(loss),
                ..Default::default()
            };
            let sol = optimizers::solve(&g, &RustBackend, &o).unwrap();
            let rel = (sol.summary.final_chi2 - clean) / clean;
            eprintln!(
                "{file} {loss}: chi2 {:.6} rel {rel:.1e}",
                sol.summary.final_chi2
            );
            assert!(
                rel.abs() <= 1e-5,
                "{file} {loss}: {}",
                sol.summary.final_chi2
            );
            assert!(
                sol.summary.edge_weights.iter().all(|&w| w > 0.1),
                "{file} {loss}"
            );
            assert!(
                matches!(sol.summary.plain_first, PlainFirst::Kept { .. }),
                "{file} {loss}: {:?}",
                sol.summary.plain_first
            );
        }
    }
}

/// A false loop that the plain solve spreads over the cycle it closes passes the edge-by-edge test (its
/// `s` at the plain optimum is about 1), but leaving it out, as DCS does, lowers chi2 by about 99:
/// the robust solution stands. A chain of 100 one-metre steps, its ends joined by a loop 10 m short.
#[test]
fn a_false_loop_spread_over_its_cycle_is_still_rejected() {
    let mut g = PoseGraph::new();
    for i in 0..=100u64 {
        g.add_vertex(i, Pose2::new(i as f64, 0.0, 0.0)).unwrap();
    }
    let info = Information::from_variances([0.01, 0.01, 1e-4]).unwrap();
    let step = Pose2::new(1.0, 0.0, 0.0);
    for i in 0..100u64 {
        g.add_edge(Some(i), i + 1, step, info, EdgeKind::Odometry)
            .unwrap();
    }
    let short = Pose2::new(90.0, 0.0, 0.0);
    g.add_edge(Some(0), 100, short, info, EdgeKind::Loop)
        .unwrap();
    let sol = optimizers::solve(&g, &RustBackend, &robust()).unwrap();
    let PlainFirst::Inconsistent { left_out } = sol.summary.plain_first else {
        panic!("{:?}", sol.summary.plain_first);
    };
    assert_eq!(left_out.edges, 1);
    assert!(
        (left_out.chi2_drop - 99.0).abs() < 1.0 && left_out.bound < 17.0,
        "{left_out:?}"
    );
    // The chain stays straight: the loop is rejected.
    let end = sol.poses[100].to_array();
    assert!((end[0] - 100.0).abs() < 1e-3, "{end:?}");
    assert!(sol.summary.edge_weights[100] < 0.1);
}

/// Without the plain solve first, DCS ends at its own minimum: on CSAIL that leaves out three true
/// loops (docs/SOLVER.md), far from the clean optimum.
#[test]
fn dcs_alone_ends_at_its_own_minimum() {
    let Some(dir) = common::shared_or_skip("posegraph", "dcs_alone_ends_at_its_own_minimum") else {
        return;
    };
    let g = rfslam_graph::io::read_graph(&dir.join("CSAIL.g2o"))
        .unwrap()
        .graph;
    let o = SolverOptions {
        plain_first: false,
        ..robust()
    };
    let sol = optimizers::solve(&g, &RustBackend, &o).unwrap();
    assert_eq!(sol.summary.plain_first, PlainFirst::NotRun);
    let rejected = sol
        .summary
        .edge_weights
        .iter()
        .filter(|&&w| w < 0.1)
        .count();
    assert_eq!(rejected, 3);
    assert!(sol.summary.final_chi2 > 1e4, "{}", sol.summary.final_chi2);
}

/// GNC is one outer loop for both backends: on intel with 100 random false loops both reject them
/// all, in the same rounds, to the same poses; a backend handed a GNC loss directly says to use
/// `solve`.
#[test]
fn gnc_runs_above_both_backends() {
    let Some(dir) = common::shared_or_skip("posegraph", "gnc_runs_above_both_backends") else {
        return;
    };
    let g = rfslam_graph::io::read_graph(&dir.join("intel.g2o"))
        .unwrap()
        .graph;
    let clean = optimizers::solve(&g, &RustBackend, &SolverOptions::default()).unwrap();
    let noisy = add_false_loops(&g, 100, OutlierKind::Random, SEED).unwrap();
    for loss in ["gnc:tls", "gnc:gm"] {
        let o = SolverOptions {
            robust: RobustPolicy::on_loops(loss.parse().unwrap()),
            ..Default::default()
        };
        let r = optimizers::solve(&noisy.graph, &RustBackend, &o).unwrap();
        let (rejected, kept) =
            rejection_shares(&noisy.graph, &r.summary.edge_weights, &noisy.false_loops);
        let rmse = aligned_rmse(&r.poses, &clean.poses);
        eprintln!(
            "{loss}: {} rounds, RMSE {rmse:.4}, rejected {rejected}, kept {kept}",
            r.summary.robust_rounds
        );
        assert!(r.summary.robust_rounds > 1);
        assert!(rejected == 1.0 && kept >= 0.99 && rmse < 0.1, "{loss}");
        #[cfg(feature = "ceres")]
        {
            let c =
                optimizers::solve(&noisy.graph, &rfslam_graph::ceres::CeresBackend, &o).unwrap();
            assert_eq!(c.summary.robust_rounds, r.summary.robust_rounds, "{loss}");
            let d = aligned_rmse(&c.poses, &r.poses);
            assert!(d < 1e-6, "{loss}: backends differ by {d}");
        }
    }
    let mut fixed = GridWorld::default().generate().graph;
    fixed.fix_gauge();
    let o = SolverOptions {
        robust: RobustPolicy::on_loops(RobustLoss::GncTls(9.0)),
        ..Default::default()
    };
    let err = RustBackend.solve(&fixed, &o).unwrap_err().to_string();
    assert!(err.contains("outer loop"), "{err}");
}
