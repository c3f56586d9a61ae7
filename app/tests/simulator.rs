//! The simulator is deterministic and stays calibrated to the paper (docs/SIMULATOR.md): APs per scan per
//! RSS threshold, raw odometry error of both kinds, and a walking signal the real step counter counts.
mod common;

use rfslam::config::{Config, MotionSource};
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, simulate_with_truth, SimConfig};
use rfslam::stages::motion::StepCounter;

/// The pipeline with the paper's parameters on the Rust backend.
fn run_with(
    ds: &rfslam::dataset::Dataset,
    source: MotionSource,
) -> rfslam::pipeline::PipelineResult {
    let mut config = Config::default();
    config.motion.source = source;
    config.solver.backend = "rust".into();
    run(
        ds,
        &PipelineOptions {
            config,
            ..Default::default()
        },
    )
    .unwrap()
}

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
    // Calibrated over seeds 1-10 (docs/SIMULATOR.md); checked here on seeds 1-5.
    let seeds = 1..=5u64;
    let mut aps = [0.0; 3];
    let mut raw = [[0.0; 2]; 2];
    for seed in seeds.clone() {
        let (ds, truth) = simulate_with_truth(&SimConfig {
            seed,
            ..Default::default()
        });
        for (k, thr) in [-90.0, -70.0, -60.0].into_iter().enumerate() {
            aps[k] += ds
                .users
                .iter()
                .flat_map(|u| &u.scans)
                .map(|s| s.readings.iter().filter(|r| r.rss_dbm >= thr).count())
                .sum::<usize>() as f64
                / ds.num_scans() as f64;
        }
        for (k, source) in [MotionSource::Tango, MotionSource::Step]
            .into_iter()
            .enumerate()
        {
            let o = run_with(&ds, source).evaluation.accuracy.unwrap().odometry;
            eprintln!(
                "seed {seed}, {source:?}: raw odometry {:.2} +/- {:.2}, max {:.2}",
                o.mean, o.std, o.max
            );
            raw[k][0] += o.mean;
            raw[k][1] += o.max;
        }
        // The walking signal is counted to within 2 % of the true number of steps.
        for (u, &steps) in ds.users.iter().zip(&truth.steps) {
            let counted = StepCounter::default().detect(&u.accelerometer).steps.len();
            let rel = (counted as f64 - steps as f64).abs() / steps as f64;
            eprintln!(
                "seed {seed}, {}: {counted} steps counted, {steps} true",
                u.name
            );
            assert!(
                rel <= 0.02,
                "seed {seed}, {}: {counted} counted vs {steps} true",
                u.name
            );
        }
    }
    let n = seeds.count() as f64;
    // Paper (Tango data): 179.23 at -90, 47.97 at -70, 16.22 at -60 dBm. Tolerance +/- 25 %.
    for (a, (thr, paper)) in aps
        .iter()
        .zip([(-90.0, 179.23), (-70.0, 47.97), (-60.0, 16.22)])
    {
        let got = a / n;
        eprintln!("{thr} dBm: {got:.1} APs per scan (paper {paper})");
        assert!((got / paper - 1.0).abs() < 0.25, "{thr} dBm: {got:.1}");
    }
    // Raw odometry error over the four users, as rfslam measures it, averaged over the seeds. Paper: Tango
    // 8.03 +/- 7.80 (max 31.55), step counter 15.39 +/- 7.89 (max 41.23). Tolerance: mean +/- 15 %, max
    // +/- 30 %. Measured: 7.49 (max 28.40) and 16.06 (max 41.76).
    for (r, (name, mean, max)) in raw
        .iter()
        .zip([("Tango", 8.03, 31.55), ("step", 15.39, 41.23)])
    {
        let (m, x) = (r[0] / n, r[1] / n);
        eprintln!("{name}: raw odometry mean {m:.2}, max {x:.2} over the seeds");
        assert!((m / mean - 1.0).abs() < 0.15, "{name}: mean {m} vs {mean}");
        assert!((x / max - 1.0).abs() < 0.3, "{name}: max {x} vs {max}");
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
        mobile_hotspots: 0,
        ..Default::default()
    };
    let plain = simulate(&base);
    let (with, truth) = simulate_with_truth(&SimConfig {
        mobile_hotspots: 3,
        ..base.clone()
    });
    assert_eq!(with.bssids.len(), plain.bssids.len() + 3);
    assert_same_motion(&plain, &with);
    let first_hotspot = base.access_points as u32;
    // Where each hotspot is at a time (its route sampled once a second).
    let at = |k: usize, t: f64| -> [f64; 2] {
        let route = &truth.hotspots[k];
        route[(t.round() as usize).min(route.len() - 1)].1
    };
    let (mut heard, mut unheard) = (Vec::new(), Vec::new());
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
            for k in 0..3 {
                let h = at(k, w.t);
                let d = (h[0] - g.x).hypot(h[1] - g.y);
                if w.readings
                    .iter()
                    .any(|r| r.bssid == first_hotspot + k as u32)
                {
                    heard.push(d);
                } else {
                    unheard.push(d);
                }
            }
        }
    }
    // The hotspots walk: each ends far from where it started.
    for route in &truth.hotspots {
        let (a, b) = (route[0].1, route.last().unwrap().1);
        assert!((a[0] - b[0]).hypot(a[1] - b[1]) > 20.0, "{a:?} -> {b:?}");
    }
    // And a phone hears a hotspot where the hotspot is then: near it.
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "hotspots heard {} times at {:.1} m on average, not heard at {:.1} m",
        heard.len(),
        mean(&heard),
        mean(&unheard)
    );
    assert!(heard.len() > 5, "{}", heard.len());
    assert!(mean(&heard) < 0.5 * mean(&unheard));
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
    let r = run_with(&ds, MotionSource::Tango);
    // Every scan is a node, and the map still beats the odometry by far.
    assert_eq!(r.counts.nodes, ds.num_scans());
    let a = r.evaluation.accuracy.unwrap();
    eprintln!(
        "tango every 5 s: estimate {:.2}, odometry {:.2}",
        a.estimate.mean, a.odometry.mean
    );
    // Measured 2.34 against 5.86 m (2.27 m with a pose at every scan).
    assert!(a.estimate.mean < 0.45 * a.odometry.mean);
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
    assert!(String::from_utf8_lossy(&bad.stderr).contains("invalid value"));
}

#[test]
fn walls_attenuate_are_written_out_and_read_back() {
    let walled = SimConfig {
        users: 2,
        duration: 150.0,
        seed: 2,
        ..Default::default()
    };
    let with_walls = simulate(&walled);
    // The default building has walls; without them more is heard, and the walks and motion are the same.
    let open = simulate(&SimConfig {
        wall_loss_db: 0.0,
        ..walled.clone()
    });
    let heard = |ds: &rfslam::dataset::Dataset| -> usize {
        ds.users
            .iter()
            .flat_map(|u| &u.scans)
            .map(|s| s.readings.len())
            .sum()
    };
    assert!(heard(&with_walls) < heard(&open));
    assert_same_motion(&open, &with_walls);
    let plan = with_walls
        .floor_plan
        .as_ref()
        .expect("walls make a floor plan");
    assert_eq!(plan.walls.len(), rfslam::simulate::walls(&walled).len());
    assert!(open.floor_plan.is_none());
    // Any other radio model (here the no-walls calibration) draws the same walks and motion too: radio
    // options are paired comparisons.
    let folded = simulate(&SimConfig {
        wall_loss_db: 0.0,
        path_loss_exponent: 5.0,
        tx_power: -18.5,
        ..walled.clone()
    });
    assert_same_motion(&folded, &with_walls);
    assert_ne!(folded.users[0].scans, open.users[0].scans);
    // Written with the dataset and read back with it.
    let dir = common::scratch("walls_round_trip");
    let out = dir.join("ds");
    rfslam::dataset::format::write_dataset(&with_walls, &out).unwrap();
    assert!(out.join("walls.csv").is_file());
    let back = rfslam::dataset::format::read_dataset(&out).unwrap();
    assert_eq!(back.users.len(), 2, "walls.csv is not a user");
    assert_eq!(
        back.floor_plan.unwrap().walls,
        with_walls.floor_plan.unwrap().walls
    );
}

#[test]
fn simulate_reads_a_config_records_it_and_rejects_bad_values() {
    let dir = common::scratch("simulate_config");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("sim.toml");
    std::fs::write(
        &cfg,
        "users = 2\nduration = 30.0\ncompass_bias_sigma = 0.3\n",
    )
    .unwrap();
    let out = dir.join("ds");
    let o = common::rfslam_with_config(&["simulate", "--seed", "3"], "--config", &cfg, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("user2").is_dir() && !out.join("user3").exists());
    // The dataset records the config it was made with (the option overriding the file).
    let made = common::recorded(&out);
    let expected = SimConfig {
        seed: 3,
        users: 2,
        duration: 30.0,
        compass_bias_sigma: 0.3,
        ..Default::default()
    };
    assert_eq!(made, expected);
    // It is what the library simulates for that config.
    let back = rfslam::dataset::format::read_dataset(&out).unwrap();
    assert_eq!(
        back.users[0].odometry,
        simulate(&expected).users[0].odometry
    );
    for (text, message) in [
        ("speed = -1.0\n", "speed must be positive"),
        // Far beyond a walker's range, the phone's logs would hold NaN accelerations.
        (
            "users = 2\nspeed = 1e308\n",
            "sim.toml:2: speed must lie in (0, 10] m/s, got 1e308",
        ),
        (
            "tx_power = -1e308\n",
            "sim.toml:1: tx_power must lie in [-100, 50] dBm, got -1e308",
        ),
        (
            "miss_probability = 1.5\n",
            "miss_probability must lie in [0, 1)",
        ),
        ("walls = 3\n", "unknown field"),
        (
            "duration = 1e12\n",
            "4 users x 1000000000000 s at one scan per 1 s is 4.000e12 scans",
        ),
        (
            "mobile_hotspots = 100000000\n",
            "at most 1e6, got 100001702",
        ),
    ] {
        std::fs::write(&cfg, text).unwrap();
        let o = common::rfslam_with_config(&["simulate"], "--config", &cfg, &dir.join("bad"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success());
        assert!(
            err.contains("sim.toml") && err.contains(message),
            "{text}: {err}"
        );
        assert!(!dir.join("bad").exists());
    }
}

#[test]
fn demo_runs_on_another_simulated_building() {
    let dir = common::scratch("demo_sim_config");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("small.toml");
    std::fs::write(&cfg, "users = 2\nduration = 120.0\nwall_loss_db = 0.0\n").unwrap();
    let out = dir.join("demo");
    let o = common::rfslam_with_config(
        &["demo", "--backend", "rust", "--seed", "2"],
        "--sim-config",
        &cfg,
        &out,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("2 users") && stdout.contains("(seed 2)"),
        "{stdout}"
    );
    let made = common::recorded(&out.join("dataset"));
    assert_eq!(
        made,
        SimConfig {
            seed: 2,
            users: 2,
            duration: 120.0,
            wall_loss_db: 0.0,
            ..Default::default()
        }
    );
    // No walls asked for: none written.
    assert!(!out.join("dataset/walls.csv").exists());
    assert!(out.join("tango/report.json").is_file() && out.join("step/report.json").is_file());
}

#[test]
fn turned_tango_frames_change_nothing_but_the_frames() {
    let base = SimConfig {
        users: 3,
        duration: 120.0,
        seed: 4,
        ..Default::default()
    };
    let plain = simulate(&base);
    let turned = simulate(&SimConfig {
        tango_frames_turned: true,
        ..base
    });
    let mut yaws = Vec::new();
    for (k, (u, v)) in plain.users.iter().zip(&turned.users).enumerate() {
        assert_eq!(u.ground_truth, v.ground_truth);
        assert_eq!(u.scans, v.scans);
        assert_eq!(u.accelerometer, v.accelerometer);
        assert_eq!(u.heading, v.heading);
        assert_eq!(u.odometry.len(), v.odometry.len());
        if k == 0 {
            assert_eq!(u.odometry, v.odometry, "the first user's frame stays");
            continue;
        }
        // One rotation about the frame's origin: distances kept, every heading turned alike.
        let (a, b) = (
            u.odometry.last().unwrap().pose,
            v.odometry.last().unwrap().pose,
        );
        let yaw = rfslam_graph::variables::wrap_angle(b.theta - a.theta);
        for (p, q) in u.odometry.iter().zip(&v.odometry) {
            assert!((p.pose.x.hypot(p.pose.y) - q.pose.x.hypot(q.pose.y)).abs() < 1e-9);
            let d = rfslam_graph::variables::wrap_angle(q.pose.theta - p.pose.theta - yaw);
            assert!(d.abs() < 1e-9);
        }
        yaws.push(yaw);
    }
    assert!(
        yaws.iter().all(|y| y.abs() > 1e-3) && (yaws[0] - yaws[1]).abs() > 1e-3,
        "{yaws:?}"
    );
}
