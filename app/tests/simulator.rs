//! The simulator is deterministic and stays calibrated to the paper (docs/SIMULATOR.md): APs per scan per
//! RSS threshold, raw odometry error of both kinds, and a walking signal the real step counter counts.
mod common;

use rfslam::config::{Config, MotionSource};
use rfslam::motion::StepCounter;
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, simulate_with_truth, SimConfig};

/// `rfslam ARGS FLAG CONFIG --out OUT`.
fn rfslam_with_config(
    args: &[&str],
    flag: &str,
    config: &std::path::Path,
    out: &std::path::Path,
) -> std::process::Output {
    std::process::Command::new(common::rfslam_bin())
        .args(args)
        .arg(flag)
        .arg(config)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// The simulation config a dataset records (`simulation.toml`).
fn recorded(dataset: &std::path::Path) -> SimConfig {
    let text = std::fs::read_to_string(dataset.join("simulation.toml")).unwrap();
    toml::from_str(&text).unwrap()
}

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
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--pdr must be tango, step or both"));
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
    let o = rfslam_with_config(&["simulate", "--seed", "3"], "--config", &cfg, &out);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("user2").is_dir() && !out.join("user3").exists());
    // The dataset records the config it was made with (the option overriding the file).
    let made = recorded(&out);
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
        let o = rfslam_with_config(&["simulate"], "--config", &cfg, &dir.join("bad"));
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
    let o = rfslam_with_config(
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
    let made = recorded(&out.join("dataset"));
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

/// The radio statistics docs/SIMULATOR.md puts beside the real floors' ("As hard as real WiFi").
struct RadioStats {
    /// Median cosine similarity (readings at -80 dBm and above, valued rss + 100) of scan pairs of two
    /// users, by their true distance: 0-1, 1-2, 2-3, 3-5, 5-10, 10-20 and 20-40 m.
    curve: [f64; 7],
    aps_per_scan: f64,
    aps_per_scan_80: f64,
    rss_median: f64,
    rss_p99: f64,
    rss_min: f64,
    /// Standard deviation of a BSSID's RSS change from one scan of a user to the next (both >= -80).
    consecutive_change: f64,
    /// Share of the BSSIDs heard in a user's scans before and after (at -80 to -70 dBm on average)
    /// that the scan between hears.
    redetected_80: f64,
}

fn radio_stats(ds: &rfslam::dataset::Dataset) -> RadioStats {
    use std::collections::BTreeMap;
    const BINS: [f64; 8] = [0.0, 1.0, 2.0, 3.0, 5.0, 10.0, 20.0, 40.0];
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 {
            v[n / 2]
        } else {
            (v[n / 2 - 1] + v[n / 2]) / 2.0
        }
    };
    // (user, position, unit fingerprint)
    let mut nodes = Vec::new();
    let (mut heard, mut heard_80, mut scans) = (0usize, 0usize, 0usize);
    let mut rss = Vec::new();
    let (mut changes, mut again, mut between) = (Vec::new(), 0usize, 0usize);
    for (u, log) in ds.users.iter().enumerate() {
        let maps: Vec<BTreeMap<u32, f64>> = log
            .scans
            .iter()
            .map(|s| s.readings.iter().map(|r| (r.bssid, r.rss_dbm)).collect())
            .collect();
        for (s, g) in log.scans.iter().zip(&log.ground_truth) {
            assert_eq!(s.t, g.t);
            scans += 1;
            heard += s.readings.len();
            rss.extend(s.readings.iter().map(|r| r.rss_dbm));
            let mut fp: Vec<(u32, f64)> = s
                .readings
                .iter()
                .filter(|r| r.rss_dbm >= -80.0)
                .map(|r| (r.bssid, r.rss_dbm + 100.0))
                .collect();
            heard_80 += fp.len();
            fp.sort_by_key(|e| e.0);
            let norm = fp.iter().map(|e| e.1 * e.1).sum::<f64>().sqrt().max(1e-12);
            fp.iter_mut().for_each(|e| e.1 /= norm);
            nodes.push((u, [g.x, g.y], fp));
        }
        for w in maps.windows(2) {
            for (b, a) in &w[0] {
                if let Some(c) = w[1].get(b) {
                    if *a >= -80.0 && *c >= -80.0 {
                        changes.push(c - a);
                    }
                }
            }
        }
        for w in maps.windows(3) {
            for (b, a) in &w[0] {
                if let Some(c) = w[2].get(b) {
                    if (-80.0..-70.0).contains(&((a + c) / 2.0)) {
                        between += 1;
                        again += w[1].contains_key(b) as usize;
                    }
                }
            }
        }
    }
    let mut bins: Vec<Vec<f64>> = vec![Vec::new(); 7];
    for (i, (ui, pi, fi)) in nodes.iter().enumerate() {
        for (uj, pj, fj) in &nodes[i + 1..] {
            if ui == uj {
                continue;
            }
            let d = (pi[0] - pj[0]).hypot(pi[1] - pj[1]);
            let Some(k) = (0..7).find(|&k| d >= BINS[k] && d < BINS[k + 1]) else {
                continue;
            };
            let (mut a, mut b, mut dot) = (0, 0, 0.0);
            while a < fi.len() && b < fj.len() {
                match fi[a].0.cmp(&fj[b].0) {
                    std::cmp::Ordering::Less => a += 1,
                    std::cmp::Ordering::Greater => b += 1,
                    std::cmp::Ordering::Equal => {
                        dot += fi[a].1 * fj[b].1;
                        a += 1;
                        b += 1;
                    }
                }
            }
            bins[k].push(dot);
        }
    }
    let mut curve = [0.0; 7];
    for (c, b) in curve.iter_mut().zip(&mut bins) {
        *c = median(b);
    }
    let mean_change = changes.iter().sum::<f64>() / changes.len() as f64;
    let sd = (changes
        .iter()
        .map(|c| (c - mean_change).powi(2))
        .sum::<f64>()
        / changes.len() as f64)
        .sqrt();
    rss.sort_by(f64::total_cmp);
    RadioStats {
        curve,
        aps_per_scan: heard as f64 / scans as f64,
        aps_per_scan_80: heard_80 as f64 / scans as f64,
        rss_median: median(&mut rss.clone()),
        rss_p99: rss[(0.99 * (rss.len() - 1) as f64).round() as usize],
        rss_min: rss[0],
        consecutive_change: sd,
        redetected_80: again as f64 / between as f64,
    }
}

#[test]
fn the_real_preset_reproduces_the_real_floors_radio() {
    // Bounds: the 8 real ILC floors' range (docs/SIMULATOR.md, "As hard as real WiFi"); the values this
    // seed gives are in the comments.
    let real = SimConfig::real();
    let (ds, truth) = simulate_with_truth(&real);
    let s = radio_stats(&ds);
    eprintln!(
        "curve {:.3?}, APs per scan {:.1} ({:.1} at -80), RSS median {} p99 {} min {}, change {:.2} dB, \
         re-detected {:.3}, cached {} of {}",
        s.curve,
        s.aps_per_scan,
        s.aps_per_scan_80,
        s.rss_median,
        s.rss_p99,
        s.rss_min,
        s.consecutive_change,
        s.redetected_80,
        truth.cached_entries,
        truth.fresh_entries + truth.cached_entries
    );
    let c = s.curve;
    let within = |name: &str, v: f64, lo: f64, hi: f64| {
        assert!((lo..=hi).contains(&v), "{name}: {v} outside [{lo}, {hi}]");
    };
    // Real: 0.46-0.79 at 0-1 m; flat to 5 m (-0.04 to +0.01), a little lower at 5-10 m (-0.05 to -0.11),
    // 0.20-0.57 at 10-20 m and 0.06-0.28 at 20-40 m. Measured 0.728, -0.025, -0.075, 0.509, 0.267.
    within("similarity at 0-1 m", c[0], 0.46, 0.79);
    within("similarity 3-5 m less 0-1 m", c[3] - c[0], -0.045, 0.01);
    within("similarity 5-10 m less 0-1 m", c[4] - c[0], -0.11, -0.05);
    within("similarity at 10-20 m", c[5], 0.20, 0.57);
    within("similarity at 20-40 m", c[6], 0.06, 0.28);
    // Real: 59-166 readings a scan (cached re-reports dropped), 43-115 at -80 dBm and above. Measured
    // 148.1 and 87.7.
    within("APs per scan", s.aps_per_scan, 59.0, 166.0);
    within("APs per scan at -80 dBm", s.aps_per_scan_80, 43.0, 115.0);
    // Real: RSS median -73 to -78, 99th percentile -43 to -49, never below -93. Measured -78, -46, -93.
    within("RSS median", s.rss_median, -78.0, -73.0);
    within("RSS 99th percentile", s.rss_p99, -49.0, -43.0);
    within("RSS minimum", s.rss_min, -93.0, -93.0);
    // Real: 4.8-5.7 dB from scan to scan, 0.76-0.87 re-detected at -80 to -70 dBm. Measured 5.30, 0.788.
    within("RSS change scan to scan", s.consecutive_change, 4.8, 5.7);
    within("re-detected at -80 to -70 dBm", s.redetected_80, 0.76, 0.87);
    // Real: 53-65 % of the logged entries are cache re-reports. Measured 53.6 %.
    let cached = truth.cached_entries as f64 / (truth.fresh_entries + truth.cached_entries) as f64;
    within("cached share", cached, 0.53, 0.65);
    // Left out of the scans unless asked for; then every one is there, with the readings as they were.
    let (kept, kept_truth) = simulate_with_truth(&SimConfig {
        keep_cached: true,
        ..real.clone()
    });
    let logged: usize = kept
        .users
        .iter()
        .flat_map(|u| &u.scans)
        .map(|s| s.readings.len())
        .sum();
    assert_eq!(logged, truth.fresh_entries + truth.cached_entries);
    assert_eq!(kept_truth, truth);
    for (u, v) in kept.users.iter().zip(&ds.users) {
        for (a, b) in u.scans.iter().zip(&v.scans) {
            assert!(b.readings.iter().all(|r| a.readings.contains(r)));
        }
    }
    // The walkers and their steps are the paper's: the radio and the scan rate are what changed (and the
    // compass's local disturbance, drawn after the access points, whose number changed).
    let paper = simulate(&SimConfig::paper());
    for (u, v) in paper.users.iter().zip(&ds.users) {
        assert!(u.accelerometer == v.accelerometer, "{}", u.name);
    }
    // The paper preset is the default, whose radio is far more telling: flat neither at 3-5 m nor 5-10 m.
    assert_eq!(SimConfig::paper(), SimConfig::default());
    let p = radio_stats(&paper).curve;
    eprintln!("paper preset: curve {p:.3?}");
    assert!(p[3] - p[0] < -0.08 && p[4] - p[0] < -0.15, "{p:?}");
}

#[test]
fn a_config_names_its_preset_and_sets_keys_over_it() {
    let dir = common::scratch("simulate_preset");
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("sim.toml");
    let load = |text: &str| {
        std::fs::write(&cfg, text).unwrap();
        SimConfig::load(&cfg)
    };
    assert_eq!(load("preset = \"real\"\n").unwrap(), SimConfig::real());
    assert_eq!(load("preset = \"paper\"\n").unwrap(), SimConfig::default());
    assert_eq!(
        load("users = 2\npreset = \"real\"\nwall_loss_db = 8.0\n").unwrap(),
        SimConfig {
            users: 2,
            wall_loss_db: 8.0,
            ..SimConfig::real()
        }
    );
    // Without a preset, the paper's values stand for the missing keys.
    assert_eq!(
        load("cache_seconds = 30.0\n").unwrap(),
        SimConfig {
            cache_seconds: 30.0,
            ..Default::default()
        }
    );
    for (text, message) in [
        ("preset = \"lab\"\n", "sim.toml:1: unknown preset \"lab\""),
        (
            "users = 2\npreset = 3\n",
            "sim.toml:2: preset must be a string",
        ),
        (
            "preset = \"real\"\nwals = 3\n",
            "sim.toml:2: unknown field `wals`",
        ),
        (
            "scan_lag = [2.0, 1.0]\n",
            "scan_lag must be [earliest, latest]",
        ),
        (
            "bssids_per_ap = 0\n",
            "bssids_per_ap must lie between 1 and 256",
        ),
    ] {
        let err = load(text).unwrap_err().to_string();
        assert!(err.contains(message), "{text}: {err}");
    }
    // The command line: --preset, over a config's own; the dataset records the config in full.
    std::fs::write(&cfg, "users = 1\nduration = 30.0\n").unwrap();
    let out = dir.join("ds");
    let o = rfslam_with_config(
        &["simulate", "--preset", "real", "--keep-cached"],
        "--config",
        &cfg,
        &out,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("re-reports (written into the scans)"));
    assert_eq!(
        recorded(&out),
        SimConfig {
            users: 1,
            duration: 30.0,
            keep_cached: true,
            ..SimConfig::real()
        }
    );
    let bad = std::process::Command::new(common::rfslam_bin())
        .args(["simulate", "--preset", "lab", "--out"])
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--preset: unknown preset \"lab\""));
}
