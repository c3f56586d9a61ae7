//! The simulator is deterministic and stays calibrated to the paper (docs/SIMULATOR.md): APs per scan per
//! RSS threshold, raw odometry error of both kinds, and a walking signal the real step counter counts.
mod common;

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

/// The walks and both kinds of motion are the same in two simulations.
fn assert_same_motion(a: &rfslam::dataset::Dataset, b: &rfslam::dataset::Dataset) {
    for (u, v) in a.users.iter().zip(&b.users) {
        assert_eq!(u.ground_truth, v.ground_truth);
        assert_eq!(u.odometry, v.odometry);
        assert_eq!(u.accelerometer, v.accelerometer);
        assert_eq!(u.heading, v.heading);
    }
}

#[test]
fn mobile_hotspots_move_and_leave_the_rest_unchanged() {
    let base = SimConfig {
        users: 2,
        duration: 200.0,
        seed: 5,
        ..Default::default()
    };
    let plain = simulate(&base);
    let with = simulate(&SimConfig {
        mobile_hotspots: 3,
        ..base.clone()
    });
    assert_eq!(with.bssids.len(), plain.bssids.len() + 3);
    let first_hotspot = base.access_points as u32;
    let mut heard_at: Vec<[f64; 2]> = Vec::new();
    assert_same_motion(&plain, &with);
    for (u, v) in plain.users.iter().zip(&with.users) {
        for ((s, w), g) in u.scans.iter().zip(&v.scans).zip(&v.ground_truth) {
            let fixed: Vec<_> = w
                .readings
                .iter()
                .filter(|r| r.bssid < first_hotspot)
                .copied()
                .collect();
            assert_eq!(
                fixed, s.readings,
                "the access points are heard as without hotspots"
            );
            if w.readings.iter().any(|r| r.bssid == first_hotspot) {
                heard_at.push([g.x, g.y]);
            }
        }
    }
    // The first hotspot is heard, and in places far apart: it moves.
    assert!(heard_at.len() > 5, "{}", heard_at.len());
    let spread = heard_at
        .iter()
        .flat_map(|a| {
            heard_at
                .iter()
                .map(move |b| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
        })
        .fold(0.0, f64::max);
    assert!(spread > 30.0, "heard within {spread:.1} m only");
}

#[test]
fn tango_poses_every_five_seconds_are_interpolated_at_the_scans() {
    let ds = simulate(&SimConfig {
        users: 3,
        duration: 400.0,
        seed: 4,
        tango_interval: 5.0,
        ..Default::default()
    });
    let odo = &ds.users[0].odometry;
    assert!((odo[1].t - odo[0].t - 5.0).abs() < 1e-9);
    assert_eq!(
        odo.last().unwrap().t,
        ds.users[0].ground_truth.last().unwrap().t
    );
    let mut config = Config::default();
    config.motion.source = MotionSource::Tango;
    config.solver.backend = "rust".into();
    let r = run(
        &ds,
        &PipelineOptions {
            config,
            ..Default::default()
        },
    )
    .unwrap();
    // Every scan is a node, and the map still beats the odometry by far.
    assert_eq!(r.counts.nodes, ds.num_scans());
    let a = r.accuracy.unwrap();
    eprintln!(
        "tango every 5 s: estimate {:.2}, odometry {:.2}",
        a.estimate.mean, a.odometry.mean
    );
    assert!(a.estimate.mean < 0.4 * a.odometry.mean);
}

#[test]
fn simulate_writes_only_the_motion_asked_for() {
    let out = common::scratch("simulate_pdr_tango");
    let o = std::process::Command::new(common::rfslam_bin())
        .args([
            "simulate",
            "--users",
            "1",
            "--duration",
            "60",
            "--pdr",
            "tango",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("user1/odometry.csv").is_file());
    assert!(!out.join("user1/accelerometer.csv").exists());
    assert!(!out.join("user1/heading.csv").exists());
    let bad = std::process::Command::new(common::rfslam_bin())
        .args(["simulate", "--pdr", "wheel", "--out"])
        .arg(common::scratch("simulate_pdr_bad"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--pdr must be tango, step or both"));
}

#[test]
fn walls_attenuate_are_written_out_and_read_back() {
    let base = SimConfig {
        users: 2,
        duration: 150.0,
        seed: 2,
        ..Default::default()
    };
    let plain = simulate(&base);
    // Walls alone change what is heard, never the walks or the motion.
    let walled = simulate(&SimConfig {
        wall_loss_db: 8.0,
        ..base.clone()
    });
    let heard = |ds: &rfslam::dataset::Dataset| -> usize {
        ds.users
            .iter()
            .flat_map(|u| &u.scans)
            .map(|s| s.readings.len())
            .sum()
    };
    assert!(heard(&walled) < heard(&plain));
    assert_same_motion(&plain, &walled);
    let plan = walled.floor_plan.as_ref().expect("walls make a floor plan");
    assert_eq!(plan.walls.len(), rfslam::simulate::walls(&base).len());
    assert!(plain.floor_plan.is_none());
    // The documented calibration with walls: n = 3.5, 8 dB a wall, -28 dBm at 1 m.
    let calibrated = simulate(&SimConfig {
        wall_loss_db: 8.0,
        path_loss_exponent: 3.5,
        tx_power: -28.0,
        ..base
    });
    let per_scan = |th: f64| {
        let scans: Vec<_> = calibrated.users.iter().flat_map(|u| &u.scans).collect();
        scans
            .iter()
            .map(|s| s.readings.iter().filter(|r| r.rss_dbm >= th).count())
            .sum::<usize>() as f64
            / scans.len() as f64
    };
    let (a70, a90) = (per_scan(-70.0), per_scan(-90.0));
    eprintln!("with walls: {a90:.1} APs per scan at -90 dBm, {a70:.1} at -70 dBm");
    assert!((a70 - 47.97).abs() < 0.25 * 47.97, "{a70}");
    assert!((a90 - 179.23).abs() < 0.25 * 179.23, "{a90}");
    // Written with the dataset and read back with it.
    let dir = common::scratch("walls_round_trip");
    let out = dir.join("ds");
    rfslam::dataset::format::write_dataset(&calibrated, &out).unwrap();
    assert!(out.join("walls.csv").is_file());
    let back = rfslam::dataset::format::read_dataset(&out).unwrap();
    assert_eq!(back.users.len(), 2, "walls.csv is not a user");
    assert_eq!(
        back.floor_plan.unwrap().walls,
        calibrated.floor_plan.unwrap().walls
    );
}
