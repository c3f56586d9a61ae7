//! The simulator is deterministic and stays calibrated to the paper (docs/SIMULATOR.md): APs per scan per
//! RSS threshold, raw odometry error of both kinds, and a walking signal the real step counter counts.
use rfslam::config::{Config, MotionSource};
use rfslam::motion::StepCounter;
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, simulate_with_truth, SimConfig};

#[test]
fn deterministic_for_a_seed() {
    let c = SimConfig {
        users: 2,
        duration: 120.0,
        ..Default::default()
    };
    let (a, b) = (simulate(&c), simulate(&c));
    for (u, v) in a.users.iter().zip(&b.users) {
        assert_eq!(u.scans, v.scans);
        assert_eq!(u.odometry, v.odometry);
        assert_eq!(u.accelerometer, v.accelerometer);
    }
    let d = simulate(&SimConfig { seed: 2, ..c });
    assert_ne!(a.users[0].scans, d.users[0].scans);
}

#[test]
fn calibration_stays_within_tolerance() {
    let (ds, truth) = simulate_with_truth(&SimConfig::default());
    let per_scan = |thr: f64| {
        ds.users
            .iter()
            .flat_map(|u| &u.scans)
            .map(|s| s.readings.iter().filter(|r| r.rss_dbm >= thr).count())
            .sum::<usize>() as f64
            / ds.num_scans() as f64
    };
    // Paper (Tango data): 179.23 at -90, 47.97 at -70, 16.22 at -60 dBm. Tolerance +/- 25 %.
    for (thr, paper) in [(-90.0, 179.23), (-70.0, 47.97), (-60.0, 16.22)] {
        let got = per_scan(thr);
        assert!(
            (got / paper - 1.0).abs() < 0.25,
            "{thr} dBm: {got:.1} APs per scan, paper {paper}"
        );
    }
    // Raw odometry error over the four users, as rfslam measures it. Paper: Tango 8.03 +/- 7.80 (max 31.55),
    // step counter 15.39 +/- 7.89 (max 41.23). Tolerance: mean +/- 20 %, max +/- 30 %.
    for (source, mean, max) in [
        (MotionSource::Tango, 8.03, 31.55),
        (MotionSource::Step, 15.39, 41.23),
    ] {
        let mut config = Config::default();
        config.motion.source = source;
        config.solver.backend = "rust".into();
        let r = run(
            &ds,
            &PipelineOptions {
                config,
                ..Default::default()
            },
        )
        .unwrap();
        let o = r.accuracy.unwrap().odometry;
        eprintln!(
            "{source:?}: raw odometry {:.2} +/- {:.2}, max {:.2}",
            o.mean, o.std, o.max
        );
        assert!(
            (o.mean / mean - 1.0).abs() < 0.2,
            "{source:?}: mean {} vs paper {mean}",
            o.mean
        );
        assert!(
            (o.max / max - 1.0).abs() < 0.3,
            "{source:?}: max {} vs paper {max}",
            o.max
        );
    }
    // The walking signal is counted to within 2 % of the true number of steps.
    for (u, &steps) in ds.users.iter().zip(&truth.steps) {
        let counted = StepCounter::default().detect(&u.accelerometer).steps.len();
        let rel = (counted as f64 - steps as f64).abs() / steps as f64;
        eprintln!("{}: {counted} steps counted, {steps} true", u.name);
        assert!(rel <= 0.02, "{}: {counted} counted vs {steps} true", u.name);
    }
}
