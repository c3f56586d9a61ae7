//! The Ceres backend's unit tests: the report's cut orderings and the bridge's edge arrays and errors.
use super::*;

#[test]
fn long_ordering_lines_are_cut() {
    let groups = vec!["1"; 5000].join(",");
    let report = format!(
        "Solver Summary\nLinear solver ordering              AUTOMATIC {groups}\nTotal 1\n"
    );
    let short = shorten_orderings(&report);
    assert!(short.len() < 300, "{short}");
    assert!(short.contains("(5000 groups)") && short.ends_with("Total 1\n"));
    assert_eq!(shorten_orderings("a\nb"), "a\nb");
}

/// A small chain whose priors sit between its relative edges: the bridge keeps the two kinds of
/// cost function in arrays of their own, so both must be filled in edge order.
fn chain_with_priors() -> PoseGraph {
    let mut g = PoseGraph::new();
    for i in 0..6u64 {
        g.add_vertex(i, Pose2::new(1.1 * i as f64, 0.2, 0.1))
            .unwrap();
    }
    let odo = crate::Information::from_variances([0.01, 0.01, 0.001]).unwrap();
    let prior = crate::Information::from_variances([0.1, 0.1, 0.01]).unwrap();
    for i in 0..5u64 {
        g.add_edge(
            Some(i),
            i + 1,
            Pose2::new(1.0, 0.0, 0.05),
            odo,
            crate::EdgeKind::Odometry,
        )
        .unwrap();
        if i % 2 == 1 {
            let at = Pose2::new(i as f64, 0.5, 0.05 * i as f64);
            g.add_edge(None, i, at, prior, crate::EdgeKind::Prior)
                .unwrap();
        }
    }
    g
}

#[test]
fn priors_between_edges_reach_the_rust_backends_optimum() {
    let g = chain_with_priors();
    let o = SolverOptions::default();
    let ceres = crate::optimizers::solve(&g, &CeresBackend, &o).unwrap();
    let rust = crate::optimizers::solve(&g, &crate::RustBackend, &o).unwrap();
    let rel = (ceres.summary.final_chi2 - rust.summary.final_chi2).abs() / rust.summary.final_chi2;
    assert!(
        rel < 1e-6,
        "{} vs {}",
        ceres.summary.final_chi2,
        rust.summary.final_chi2
    );
    for (a, b) in ceres.poses.iter().zip(&rust.poses) {
        let close = a
            .to_array()
            .iter()
            .zip(b.to_array())
            .all(|(x, y)| (x - y).abs() < 1e-5);
        assert!(close, "{a:?} vs {b:?}");
    }
}

#[test]
fn the_bridge_names_a_non_finite_value() {
    let g = chain_with_priors();
    let o = SolverOptions::default();
    type Spoil = fn(&mut ffi::Graph2d);
    let cases: [(Spoil, &str); 3] = [
        (|f| f.poses[4] = f64::NAN, "pose value 4 is not finite"),
        (
            |f| f.measurements[7] = f64::NAN,
            "measurement value 7 is not finite",
        ),
        (
            |f| f.sqrt_info[10] = f64::INFINITY,
            "square-root information entry 10 is not finite",
        ),
    ];
    for (spoil, message) in cases {
        let mut flat = flatten(&g, &o).unwrap();
        spoil(&mut flat);
        let e = ffi::solve_pose_graph_2d(&mut flat, &ceres_options(&o).unwrap(), &[])
            .err()
            .unwrap();
        assert_eq!(e.what(), message);
    }
}
