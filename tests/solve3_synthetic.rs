//! 3-D solves on generated graphs, with no shared data: the chordal initialisation recovers a
//! noise-free graph exactly from a scrambled start, and both backends reach one optimum on a noisy one.
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rfslam_graph::optimizers::{self, InitialGuess, SolverOptions};
use rfslam_graph::{EdgeKind, Information6, Pose3, PoseGraph3};

/// A helix of `n` poses with odometry and loops to the pose one turn below; measurements perturbed by
/// `noise` (m and rad), the start scrambled by `scramble`.
fn helix(n: usize, noise: f64, scramble: f64, seed: u64) -> (PoseGraph3, Vec<Pose3>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut jitter =
        |s: f64| -> [f64; 6] { std::array::from_fn(|_| s * (rng.random::<f64>() - 0.5)) };
    let truth: Vec<Pose3> = (0..n)
        .map(|k| {
            let a = k as f64 * 0.3;
            let yaw = a + std::f64::consts::FRAC_PI_2;
            Pose3::from_xyz_quat(
                [5.0 * a.cos(), 5.0 * a.sin(), 0.05 * k as f64],
                [0.0, 0.0, (yaw / 2.0).sin(), (yaw / 2.0).cos()],
            )
            .unwrap()
        })
        .collect();
    let mut g = PoseGraph3::new();
    for (k, p) in truth.iter().enumerate() {
        g.add_vertex(k as u64, p.plus(&jitter(scramble))).unwrap();
    }
    let turn = 21;
    for k in 0..n {
        for d in [1, turn] {
            if k + d < n {
                let z = truth[k].between(&truth[k + d]).plus(&jitter(noise));
                let kind = if d == 1 {
                    EdgeKind::Odometry
                } else {
                    EdgeKind::Loop
                };
                g.add_edge(
                    Some(k as u64),
                    (k + d) as u64,
                    z,
                    Information6::identity(),
                    kind,
                )
                .unwrap();
            }
        }
    }
    g.set_fixed(0, true).unwrap();
    g.set_poses(&{
        let mut p = g.poses();
        p[0] = truth[0];
        p
    });
    (g, truth)
}

#[test]
fn chordal_initialisation_recovers_a_noise_free_graph() {
    let (g, truth) = helix(120, 0.0, 2.0, 1);
    let o = SolverOptions {
        init: InitialGuess::Lago,
        max_iterations: 1,
        ..Default::default()
    };
    let sol = optimizers::solve3(&g, &rfslam_graph::RustBackend, &o).unwrap();
    assert_eq!(sol.summary.init.used, "chordal");
    // The start itself is the truth: chi2 at the initial guess is zero to rounding.
    assert!(
        sol.summary.init.chi2 < 1e-18,
        "chordal start chi2 {}",
        sol.summary.init.chi2
    );
    let worst = sol
        .poses
        .iter()
        .zip(&truth)
        .map(|(a, b)| (a.t - b.t).norm().max(a.q.angle_to(&b.q)))
        .fold(0.0, f64::max);
    assert!(worst < 1e-9, "worst pose error {worst}");
}

#[test]
fn both_backends_reach_one_optimum_on_a_noisy_graph() {
    let (g, _) = helix(200, 0.05, 0.5, 2);
    let tight = SolverOptions {
        function_tolerance: 1e-12,
        max_iterations: 200,
        ..Default::default()
    };
    let rust = optimizers::solve3(&g, &rfslam_graph::RustBackend, &tight).unwrap();
    assert_eq!(
        rust.summary.termination,
        Some(optimizers::Termination::Convergence)
    );
    assert!(rust.summary.final_chi2 < 0.01 * rust.summary.initial_chi2);
    #[cfg(feature = "ceres")]
    {
        let ceres = optimizers::solve3(&g, &rfslam_graph::ceres::CeresBackend, &tight).unwrap();
        let rel =
            (rust.summary.final_chi2 - ceres.summary.final_chi2).abs() / ceres.summary.final_chi2;
        assert!(
            rel < 1e-8,
            "rust {} vs ceres {}",
            rust.summary.final_chi2,
            ceres.summary.final_chi2
        );
    }
}
