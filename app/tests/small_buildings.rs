//! Small buildings (issue 36): 40 generated two-user buildings of two minutes each
//! (`rfslam simulate --users 2 --duration 120 --seed K`, K = 1..40), run with the defaults. Every solve
//! converges, and the trust check (`stages::trust`) keeps the estimates its loops do not confirm at dead
//! reckoning, so almost none ends worse than the raw odometry.
use rfslam::config::Config;
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, SimConfig};

#[test]
fn small_buildings_end_no_worse_than_their_odometry() {
    let mut config = Config::default();
    config.solver.backend = "rust".into();
    let opts = PipelineOptions {
        config,
        ..Default::default()
    };
    let mut ratios = Vec::new();
    let mut fell_back = Vec::new();
    for seed in 1..=40u64 {
        let ds = simulate(&SimConfig {
            users: 2,
            duration: 120.0,
            seed,
            ..Default::default()
        });
        let r = run(&ds, &opts).unwrap();
        let summary = &r.solve.solution.summary;
        assert_eq!(
            summary.termination,
            Some(rfslam_graph::optimizers::Termination::Convergence),
            "seed {seed}: {}",
            summary.message
        );
        let a = r.evaluation.accuracy.as_ref().unwrap();
        let ratio = a.estimate.rmse / a.raw().rmse;
        let trust = r.trust.as_ref().unwrap();
        if trust.fell_back {
            // Dead reckoning is the raw odometry: the same error.
            assert!((ratio - 1.0).abs() < 1e-9, "seed {seed}: {ratio}");
            fell_back.push(seed);
        }
        ratios.push((seed, ratio));
    }
    let worse: Vec<_> = ratios.iter().filter(|(_, q)| *q > 1.1).collect();
    let mean = ratios.iter().map(|(_, q)| q).sum::<f64>() / ratios.len() as f64;
    println!("RMSE / raw odometry's: mean {mean:.3}; above 1.1: {worse:?}; dead reckoning kept: {fell_back:?}");
    // Measured: mean 0.751 (0.759 without the check, 1.27 before the heading tie); one above 1.1
    // (seed 27, 1.155: its 29 loops agree with each other, and the odometry is better than they are).
    assert!(mean < 0.76, "mean {mean}");
    assert!(
        worse.len() <= 1 && worse.iter().all(|(_, q)| *q < 1.16),
        "{worse:?}"
    );
    // Without the check seeds 2, 29 and 37 end 1.29, 1.14 and 1.12 times worse than the odometry.
    for seed in [2, 29, 37] {
        assert!(
            fell_back.contains(&seed),
            "seed {seed} was trusted: {fell_back:?}"
        );
    }
    // The check keeps 14 of 40 at dead reckoning; 5 of them had gained from their loops (at best
    // seed 17, 0.81).
    assert!(fell_back.len() <= 15, "{fell_back:?}");
}
