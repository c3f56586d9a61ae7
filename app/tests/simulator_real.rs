//! The simulator's real-WiFi preset (`--preset real`) reproduces the real ILC floors' radio statistics
//! (docs/SIMULATOR.md, "As hard as real WiFi"), and a config names its preset.
mod common;

use rfslam::simulate::{simulate, simulate_with_truth, SimConfig};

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
    let o = common::rfslam_with_config(
        &["simulate", "--preset", "real", "--keep-cached"],
        "--config",
        &cfg,
        &out,
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("re-reports (written into the scans)"));
    assert_eq!(
        common::recorded(&out),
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
