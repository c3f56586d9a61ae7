//! What the pipeline warns about, and bad or corrupted datasets: each fails naming the file and line, or
//! runs with a warning, and leaves nothing behind.
mod common;

use common::pipeline::*;
use rfslam::config::MotionSource;
use rfslam::dataset::{ilc::IlcOptions, Dataset};
use rfslam::pipeline::run;
use rfslam::simulate::{simulate, SimConfig};
use std::process::Command;

#[test]
fn no_loop_found_is_a_warning_not_a_failure() {
    let mut ds = small();
    // Every scan of every user hears its own private APs: nothing is ever similar.
    for u in 0..ds.users.len() {
        deafen(&mut ds, u);
    }
    let mut opts = with(MotionSource::Tango, "rust");
    opts.config.model.min_bin_samples = 1;
    let r = run(&ds, &opts).unwrap();
    assert_eq!(r.loops.edges.len(), 0);
    assert!(
        r.warnings.iter().any(|w| w.contains("no loop closure")),
        "{:?}",
        r.warnings
    );
    assert!(
        r.warnings.iter().any(|w| w.contains("borrow")),
        "thin model bins are reported: {:?}",
        r.warnings
    );
}

#[test]
fn a_track_linked_to_the_others_only_at_the_start_keeps_its_odometry_heading() {
    // Two users of 200 s who share only the common start (3 loops there, all within 2 m). The loops'
    // zero headings used to turn one track about the start (30 m mean error against 1.7 m for the raw
    // odometry); its track link now holds the relative heading the odometry starts with, and the run
    // says so.
    let ds = simulate(&SimConfig {
        users: 2,
        duration: 200.0,
        ..Default::default()
    });
    let r = run(&ds, &with(MotionSource::Tango, "rust")).unwrap();
    let unoriented: Vec<&String> = r
        .warnings
        .iter()
        .filter(|w| w.contains("heading relative to the other users is barely observed"))
        .collect();
    assert_eq!(unoriented.len(), 2, "{:?}", r.warnings);
    // Two VIO tracks in one frame: held at the VIO pair's variance, and the warning names its key.
    assert!(unoriented
        .iter()
        .all(|w| w.contains("its track link holds it")
            && w.contains("(+-3 deg, start.link_heading_variance_vio)")));
    assert_eq!(
        r.solve.solution.summary.termination,
        Some(rfslam_graph::optimizers::Termination::Convergence)
    );
    let a = r.evaluation.accuracy.as_ref().unwrap();
    assert!(
        a.estimate.rmse < 1.1 * a.odometry.rmse,
        "{} against the odometry's {}",
        a.estimate.rmse,
        a.odometry.rmse
    );
    // The paper's four users of 600 s meet all over the building: no such warning.
    let r = run(
        &simulate(&SimConfig::default()),
        &with(MotionSource::Tango, "rust"),
    )
    .unwrap();
    assert!(
        !r.warnings.iter().any(|w| w.contains("barely observed")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn a_hand_built_dataset_reading_a_bssid_past_its_table_is_an_error() {
    let mut ds = small();
    let n = ds.bssids.len() as u32;
    let scan = &mut ds.users[1].scans[3];
    scan.readings.last_mut().unwrap().bssid = n + 7;
    let t = scan.t;
    let Err(err) = run(&ds, &with(MotionSource::Tango, "rust")) else {
        panic!("a reading past the BSSID table must fail the run");
    };
    let err = err.to_string();
    let walk = ds.users[1].source.display().to_string();
    assert!(
        err.contains(&walk) && err.contains(&format!("t = {t} s")),
        "{err}"
    );
    assert!(err.contains(&format!("BSSID id {}", n + 7)), "{err}");
    // Writing it out fails the same way, and writes nothing.
    let out = std::env::temp_dir().join(format!("rfslam_bad_bssid_{}", std::process::id()));
    let err = rfslam::dataset::format::write_dataset(&ds, &out).unwrap_err();
    assert!(
        err.to_string().contains("past the dataset's table"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn a_building_of_few_access_points_is_reported() {
    // Three APs: 0.3 per fingerprint at -70 dBm, and one-AP cosines of 1 join distant places (measured:
    // 28 m against 15 m raw odometry). The run must say why its loops cannot be trusted.
    let ds = simulate(&SimConfig {
        access_points: 3,
        mobile_hotspots: 0,
        ..Default::default()
    });
    let r = run(&ds, &with(MotionSource::Tango, "rust")).unwrap();
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("access points on average above theta_r = -70 dBm")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn bad_runs_fail_clearly_and_leave_nothing() {
    let dir = common::scratch("pipeline_bad");
    // A dataset whose users have scans but no motion.
    let data = dir.join("data");
    std::fs::create_dir_all(data.join("alice")).unwrap();
    std::fs::write(
        data.join("alice/wifi.csv"),
        "t,bssid,rss_dbm\n1,aa:bb:cc:dd:ee:ff,-50\n",
    )
    .unwrap();
    let out = dir.join("out");
    let run_into_out = |data: &std::path::Path| {
        Command::new(common::rfslam_bin())
            .arg("run")
            .arg(data)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = run_into_out(&data);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains("no user has both WiFi scans and motion") && e.contains("alice"),
        "{e}"
    );
    assert!(!out.exists(), "a failed run leaves no output folder");
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        1,
        "and no partial folder"
    );
    // Too little of a walk to learn var(d|s) from: the error names the dataset and the way out.
    let tiny = dir.join("tiny");
    std::fs::create_dir_all(tiny.join("bob")).unwrap();
    std::fs::write(
        tiny.join("bob/wifi.csv"),
        "t,bssid,rss_dbm\n1,aa:bb:cc:dd:ee:ff,-50\n2,aa:bb:cc:dd:ee:ff,-60\n",
    )
    .unwrap();
    std::fs::write(
        tiny.join("bob/odometry.csv"),
        "t,x,y,theta\n1,0,0,0\n2,1,0,0\n",
    )
    .unwrap();
    let o = run_into_out(&tiny);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        e.contains(&format!(
            "{}: cannot train the variance model",
            tiny.display()
        )) && e.contains("--model"),
        "{e}"
    );
    assert!(!out.exists());
    // A config with a misspelt key.
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, "[loops]\nsimilarity = 0.8\n").unwrap();
    let o = Command::new(common::rfslam_bin())
        .arg("config")
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success()
            && e.contains("bad.toml:2:")
            && e.contains("unknown field `similarity`"),
        "{e}"
    );
}

#[test]
fn corrupted_datasets_run_or_fail_naming_file_and_line() {
    use rand::{RngExt, SeedableRng};
    let ds = simulate(&SimConfig {
        users: 2,
        duration: 120.0,
        seed: 3,
        ..Default::default()
    });
    let base = common::scratch("corrupted");
    let clean = base.join("clean");
    rfslam::dataset::format::write_dataset(&ds, &clean).unwrap();
    let mut files: Vec<std::path::PathBuf> = Vec::new();
    for user in ["user1", "user2"] {
        for f in [
            "wifi.csv",
            "odometry.csv",
            "accelerometer.csv",
            "heading.csv",
            "ground_truth.csv",
        ] {
            files.push(std::path::Path::new(user).join(f));
        }
    }
    let tokens = [
        "", "nan", "inf", "-1e308", "1e308", "abc", "0", "-0", "1e-320", "\"", ",", "9e99",
        "-200.5",
    ];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let (mut ran, mut failed) = (0, 0);
    for case in 0..40 {
        let dir = base.join(format!("case{case}"));
        common::copy_dir(&clean, &dir);
        let file = &files[rng.random_range(0..files.len())];
        let path = dir.join(file);
        let text = std::fs::read_to_string(&path).unwrap();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let n = rng.random_range(0..lines.len());
        match rng.random_range(0..6) {
            0 => {
                let mut fields: Vec<String> = lines[n].split(',').map(str::to_string).collect();
                let k = rng.random_range(0..fields.len());
                fields[k] = tokens[rng.random_range(0..tokens.len())].to_string();
                lines[n] = fields.join(",");
            }
            1 => {
                let keep = rng.random_range(0..=lines[n].len());
                lines[n].truncate(keep);
            }
            2 => {
                let m = rng.random_range(0..lines.len());
                lines.swap(n, m);
            }
            3 => lines.insert(n, tokens[rng.random_range(0..tokens.len())].to_string()),
            4 => lines.truncate(rng.random_range(0..2)),
            _ => {
                let dup = lines[n].clone();
                lines.insert(n, dup);
            }
        }
        std::fs::write(&path, lines.join("\n")).unwrap();
        // A panic fails the test; an error must say where.
        let result = Dataset::open(&dir, &IlcOptions::default())
            .and_then(|d| run(&d, &with(MotionSource::Auto, "rust")));
        match result {
            Ok(_) => ran += 1,
            Err(e) => {
                failed += 1;
                let e = e.to_string();
                let name = file.file_name().unwrap().to_string_lossy();
                assert!(e.contains(&*name), "case {case}, {}: {e}", file.display());
            }
        }
    }
    eprintln!("corrupted datasets: {ran} ran, {failed} failed with the file named");
    assert!(ran > 0 && failed > 0, "{ran} ran, {failed} failed");
}

#[test]
fn a_key_of_the_loop_method_not_in_use_is_a_warning_in_the_report() {
    // Walks that start apart, each with a waypoint: the protocol is anchored, which finds loops by
    // consensus, so the paper's theta_s changes nothing, and the run must say so.
    let ds = simulate(&SimConfig {
        users: 4,
        duration: 120.0,
        seed: 3,
        start_anywhere: true,
        ..Default::default()
    });
    let mut opts = rfslam::pipeline::PipelineOptions::default();
    opts.config.solver.backend = "rust".into();
    opts.config.loops.paper.similarity_threshold = 0.8;
    let r = run(&ds, &opts).unwrap();
    let w: Vec<&String> = r
        .warnings
        .iter()
        .filter(|w| w.contains("loops.similarity_threshold"))
        .collect();
    assert_eq!(
        w,
        ["loops.similarity_threshold is set but not used, so it changes nothing: this run's loops.method is consensus (start.protocol anchored sets it; set loops.method yourself to choose)"],
        "{:?}",
        r.warnings
    );
    // Chosen by the config itself, the paper's rule uses it and nothing is said.
    opts.config.loops.method = Some(rfslam::config::LoopMethod::Paper);
    let r = run(&ds, &opts).unwrap();
    assert!(
        !r.warnings.iter().any(|w| w.contains("not used")),
        "{:?}",
        r.warnings
    );
}
