//! The C-SLAM-RF pipeline end to end on generated data with known ground truth, and on a real ILC floor.
mod common;

use rfslam::config::{Config, MotionSource, RssWeighting, StartProtocol};
use rfslam::dataset::{ilc::IlcOptions, Dataset};
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::run_folder::write_run as write_outputs;
use rfslam::simulate::{simulate, SimConfig};
use std::process::Command;

fn small() -> Dataset {
    simulate(&SimConfig {
        users: 3,
        duration: 300.0,
        seed: 7,
        ..Default::default()
    })
}

/// Gives every reading of user `u` a BSSID of its own (past every id in use), so no scan of it is like
/// any other.
fn deafen(ds: &mut Dataset, u: usize) {
    let mut next = ds
        .users
        .iter()
        .flat_map(|u| &u.scans)
        .flat_map(|s| &s.readings)
        .map(|r| r.bssid + 1)
        .max()
        .unwrap_or(0)
        .max(ds.bssids.len() as u32);
    for s in &mut ds.users[u].scans {
        for r in &mut s.readings {
            r.bssid = next;
            next += 1;
        }
    }
}

fn count_edges(r: &rfslam::pipeline::PipelineResult, group: rfslam::edges::EdgeGroup) -> usize {
    group.count(&r.graph)
}

/// The Rust backend under a start protocol.
fn with_start(source: MotionSource, protocol: StartProtocol) -> PipelineOptions {
    let mut opts = with(source, "rust");
    opts.config.start.protocol = protocol;
    opts
}

/// The settings used for short crowdsourced walks (docs/MOTION.md): the step counter and a turning window
/// of 10 poses, under a start protocol.
fn short_walks(protocol: StartProtocol) -> PipelineOptions {
    let mut opts = with_start(MotionSource::Step, protocol);
    opts.config.turning.window = 10;
    opts
}

/// The paper's graph whatever the start protocol (`Config::with_papers_methods`), so each figure below
/// is one method's; `anchored_walks_on_real_floors_end_better_than_their_dead_reckoning` also checks
/// what the anchored protocol decides when nothing is set.
fn with(source: MotionSource, backend: &str) -> PipelineOptions {
    let mut config = Config::default().with_papers_methods();
    config.motion.source = source;
    config.solver.backend = backend.into();
    PipelineOptions {
        config,
        ..Default::default()
    }
}

#[test]
fn building_axes_are_learned_from_the_steps_and_keep_the_measured_baseline() {
    // The simulated floor's corridors run along x and y. Seed 1, the demo's building.
    let ds = simulate(&SimConfig {
        seed: 1,
        ..Default::default()
    });
    let plain = run(&ds, &with(MotionSource::Step, "rust")).unwrap();
    let mut opts = with(MotionSource::Step, "rust");
    opts.config.motion.building_axes = Some(true);
    let r = run(&ds, &opts).unwrap();
    let axes = r.axes.expect("the steps follow the corridors");
    let (a, p) = (r.accuracy.unwrap(), plain.accuracy.unwrap());
    eprintln!(
        "building axes {:.1} deg (strength {:.2}): estimate {:.2} (plain {:.2}), raw snapped {:.2}, as measured {:.2}",
        axes.theta.to_degrees(),
        axes.strength,
        a.estimate.mean,
        p.estimate.mean,
        a.odometry.mean,
        p.odometry.mean
    );
    // Measured: 7.0 degrees (4 walkers' mean compass bias is in it), strength 0.40; estimate 4.26 m
    // against 4.82, raw PDR 13.14 against 17.73 m.
    assert!(axes.theta.abs() < 10f64.to_radians() && axes.strength > 0.3);
    assert_eq!(a.odometry_measured_headings.unwrap().mean, p.odometry.mean);
    assert!(a.odometry.mean < 0.8 * p.odometry.mean);
    assert!(a.estimate.mean < p.estimate.mean);
    // Tango-style tracks keep their headings, with a warning saying so.
    let mut tango = with(MotionSource::Tango, "rust");
    tango.config.motion.building_axes = Some(true);
    let t = run(&ds, &tango).unwrap();
    assert!(t.axes.is_none());
    assert!(
        t.warnings.iter().any(|w| w.contains("building_axes")),
        "{:?}",
        t.warnings
    );
}

#[test]
fn optimised_error_is_far_below_odometry_for_both_motion_sources() {
    let ds = simulate(&SimConfig {
        users: 4,
        duration: 500.0,
        seed: 3,
        ..Default::default()
    });
    for (source, factor) in [(MotionSource::Tango, 0.4), (MotionSource::Step, 0.7)] {
        let r = run(&ds, &with(source, "rust")).unwrap();
        let a = r.accuracy.as_ref().unwrap();
        eprintln!(
            "{source:?}: estimate {:.2} +/- {:.2} (max {:.2}), odometry {:.2} +/- {:.2} (max {:.2}); loops {} fingerprint, {} turning",
            a.estimate.mean, a.estimate.std, a.estimate.max, a.odometry.mean, a.odometry.std, a.odometry.max,
            r.counts.fingerprint_loops, r.counts.turning_loops
        );
        assert!(
            a.estimate.mean < factor * a.odometry.mean,
            "{source:?}: {} vs {}",
            a.estimate.mean,
            a.odometry.mean
        );
        assert!(a.estimate.rmse < factor * a.odometry.rmse);
        assert_eq!(a.per_user.len(), 4);
        assert!(r.counts.fingerprint_loops > 100);
        assert_eq!(r.counts.track_links, 3);
        // The run in words: the counts, the solve, the times and the accuracy table with its numbers.
        let text = r.full_report("sim", None);
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].starts_with(&format!("sim: 4 users, {} nodes, ", r.counts.nodes)));
        assert!(lines.iter().any(|l| l.starts_with("solver (rust): chi2 ")));
        assert!(lines.iter().any(|l| l.starts_with("time (s): motion ")));
        let row = format!(
            "| C-SLAM-RF | {:.2} +/- {:.2} | {:.2} / {:.2} |",
            a.estimate.mean, a.estimate.std, a.estimate.max, a.estimate.median
        );
        assert!(lines.iter().any(|l| l.starts_with(&row)), "{text}");
        assert!(!text.contains("reading"));
        let timed = r.full_report("sim", Some([1.5, 0.25]));
        assert!(timed.contains("time (s): reading 1.500; motion "));
        assert!(timed.contains("; writing 0.250\n"));
    }
}

#[test]
fn the_paper_experiment_holds_over_five_simulated_buildings() {
    // Seed 1 is the demo; the error reduction of one 4-walker realisation varies widely with the seed
    // (docs/SIMULATOR.md, "Seed spread"), so the bounds are per seed and on the mean.
    let mut reductions = [Vec::new(), Vec::new()];
    for seed in 1..=5 {
        let ds = simulate(&SimConfig {
            seed,
            ..Default::default()
        });
        for (k, source) in [MotionSource::Tango, MotionSource::Step]
            .into_iter()
            .enumerate()
        {
            let r = run(&ds, &with(source, "rust")).unwrap();
            let a = r.accuracy.as_ref().unwrap();
            reductions[k].push(1.0 - a.estimate.mean / a.odometry.mean);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "error reductions, seeds 1-5: Tango-like {:?}, step counter {:?}",
        reductions[0], reductions[1]
    );
    // Measured: Tango-like 84.6, 86.8, 85.8, 83.7, 86.0 % (mean 85.4); step counter 72.8, 55.4, 68.1,
    // 76.1, 81.7 % (mean 70.8). Paper: 90.4 and 66.3 %.
    assert!(
        reductions[0].iter().all(|&r| r > 0.82),
        "{:?}",
        reductions[0]
    );
    assert!(
        reductions[1].iter().all(|&r| r > 0.5),
        "{:?}",
        reductions[1]
    );
    assert!(mean(&reductions[0]) > 0.84 && mean(&reductions[1]) > 0.68);
}

#[cfg(feature = "ceres")]
#[test]
fn both_backends_give_the_same_result() {
    let ds = small();
    let a = run(&ds, &with(MotionSource::Tango, "rust")).unwrap();
    let b = run(&ds, &with(MotionSource::Tango, "ceres")).unwrap();
    assert_eq!(a.solution.summary.iterations, b.solution.summary.iterations);
    let mut worst = 0.0f64;
    for (p, q) in a.solution.poses.iter().zip(&b.solution.poses) {
        worst = worst
            .max((p.x - q.x).abs())
            .max((p.y - q.y).abs())
            .max(rfslam_graph::variables::wrap_angle(p.theta - q.theta).abs());
    }
    assert!(worst < 1e-6, "poses differ by {worst}");
    let (ea, eb) = (a.accuracy.unwrap().estimate, b.accuracy.unwrap().estimate);
    assert!((ea.mean - eb.mean).abs() < 1e-6);
}

#[test]
fn same_input_same_output_bit_for_bit() {
    let ds = small();
    let dirs: Vec<_> = (0..2)
        .map(|k| {
            let out = common::scratch(&format!("pipeline_repeat_{k}")).join("out");
            let opts = with(MotionSource::Tango, "rust");
            let r = run(&ds, &opts).unwrap();
            write_outputs(&r, &ds, &out, &Default::default()).unwrap();
            out
        })
        .collect();
    for f in [
        "graph.g2o",
        "loops.csv",
        "radio_map.csv",
        "model.json",
        "trajectories/user1.csv",
        "plots/all_users.svg",
        "plots/errors.svg",
    ] {
        let a = std::fs::read(dirs[0].join(f)).unwrap();
        let b = std::fs::read(dirs[1].join(f)).unwrap();
        assert!(a == b, "{f} differs between two identical runs");
    }
}

#[test]
fn run_writes_every_output_and_refuses_to_overwrite() {
    let dir = common::scratch("pipeline_cli");
    let data = dir.join("data");
    let st = Command::new(common::rfslam_bin())
        .args(["simulate", "--users", "2", "--duration", "200", "--out"])
        .arg(&data)
        .status()
        .unwrap();
    assert!(st.success());
    let out = dir.join("out");
    let o = Command::new(common::rfslam_bin())
        .arg("run")
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .args(["--backend", "rust"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("C-SLAM-RF") && text.contains("raw odometry"),
        "{text}"
    );
    for f in [
        "trajectories/user1.csv",
        "trajectories/user2.csv",
        "radio_map.csv",
        "radio_map.json",
        "graph.g2o",
        "loops.csv",
        "model.json",
        "report.json",
        "summary.txt",
        "plots/user_user1.svg",
        "plots/all_users.svg",
        "plots/variance_model.svg",
        "plots/errors.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    // summary.txt is what the run printed, but for the reading and writing times.
    let summary = std::fs::read_to_string(out.join("summary.txt")).unwrap();
    for line in text
        .lines()
        .filter(|l| !l.starts_with("time (s)") && !l.starts_with("wrote "))
    {
        assert!(
            summary.lines().any(|s| s == line),
            "{line:?} not in summary.txt"
        );
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for key in ["parameters", "counts", "times", "solver", "accuracy"] {
        assert!(!report[key].is_null(), "report lacks {key}");
    }
    assert!(report["times"]["loop_detection"].as_f64().is_some());
    assert!(report["counts"]["fingerprint_loops"].as_u64().unwrap() > 0);
    // The report and the radio map say the same frame: under the common start, the graph's.
    let map: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("radio_map.json")).unwrap())
            .unwrap();
    assert_eq!(map["frame"], report["frame"]);
    assert!(map["frame"]
        .as_str()
        .unwrap()
        .starts_with("graph frame: the first node"));
    // The written graph solves to the same optimum again.
    let g = rfslam_graph::io::read_graph(&out.join("graph.g2o"))
        .unwrap()
        .graph;
    let chi2 = report["solver"]["final_chi2"].as_f64().unwrap();
    assert!((g.chi2() - chi2).abs() <= 1e-9 * chi2);
    // eval reads the run back and agrees with the report.
    let o = Command::new(common::rfslam_bin())
        .arg("eval")
        .arg(&data)
        .arg("--estimate")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success());
    let mean = report["accuracy"]["estimate"]["mean"].as_f64().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("| C-SLAM-RF | {mean:.2} +/-")));
    // ... and refuses to score it against another building's ground truth (same users, same scan times).
    let other = dir.join("other");
    let st = Command::new(common::rfslam_bin())
        .args([
            "simulate",
            "--users",
            "2",
            "--duration",
            "200",
            "--seed",
            "2",
            "--out",
        ])
        .arg(&other)
        .status()
        .unwrap();
    assert!(st.success());
    let o = Command::new(common::rfslam_bin())
        .arg("eval")
        .arg(&other)
        .arg("--estimate")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("another ground truth"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // A second run into the same folder is refused; a model from the first can be reused.
    let again = Command::new(common::rfslam_bin())
        .arg("run")
        .arg(&data)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!again.status.success());
    let out2 = dir.join("out2");
    let o = Command::new(common::rfslam_bin())
        .arg("run")
        .arg(&data)
        .arg("--out")
        .arg(&out2)
        .args(["--backend", "rust", "--model"])
        .arg(out.join("model.json"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("variance model was trained"));
    // The model says which fingerprints it was trained on; a run reading others is told.
    let cfg = dir.join("offset.toml");
    std::fs::write(&cfg, "[fingerprint]\nweighting = \"offset\"\n").unwrap();
    let o = Command::new(common::rfslam_bin())
        .arg("run")
        .arg(&data)
        .arg("--out")
        .arg(dir.join("out3"))
        .args(["--backend", "rust", "--model"])
        .arg(out.join("model.json"))
        .arg("--config")
        .arg(&cfg)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("trained on fingerprints of RSS >= -70 dBm (raw weighting), this run reads them at -70 dBm (offset)"),
        "{err}"
    );
}

#[test]
fn batch_runs_each_dataset_as_run_does_and_reports_the_one_that_fails() {
    let dir = common::scratch("pipeline_batch");
    let rfslam = || Command::new(common::rfslam_bin());
    let mut inputs = Vec::new();
    for (name, seed) in [("a", "1"), ("b", "2")] {
        let data = dir.join("sites").join(name).join("floor");
        let o = rfslam()
            .args([
                "simulate",
                "--users",
                "2",
                "--duration",
                "150",
                "--seed",
                seed,
                "--out",
            ])
            .arg(&data)
            .output()
            .unwrap();
        assert!(o.status.success());
        inputs.push(data);
    }
    let bad = dir.join("not_a_dataset");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("notes.txt"), "nothing here").unwrap();
    let out = dir.join("out");
    let batch = || {
        rfslam()
            .arg("batch")
            .args(&inputs)
            .arg(&bad)
            .args(["--backend", "rust", "--jobs", "2", "--out"])
            .arg(&out)
            .output()
            .unwrap()
    };
    let o = batch();
    // One failure fails the command (exit 3), after the others are written.
    assert_eq!(o.status.code(), Some(3));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("1 of 3 datasets failed: not_a_dataset"),
        "{err}"
    );
    let summary = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let rows: Vec<&str> = summary.lines().collect();
    assert_eq!(rows.len(), 4, "{summary}");
    assert!(
        rows[1].starts_with("a_floor,") && rows[1].contains(",ok,"),
        "{summary}"
    );
    assert!(
        rows[2].starts_with("b_floor,") && rows[2].contains(",ok,"),
        "{summary}"
    );
    assert!(
        rows[3].starts_with("not_a_dataset,") && rows[3].contains("not a dataset"),
        "{summary}"
    );
    assert!(out.join("summary.md").is_file() && !out.join("not_a_dataset").exists());
    let svg = std::fs::read_to_string(out.join("summary.svg")).unwrap();
    assert!(svg.contains("a_floor") && svg.contains("b_floor") && !svg.contains("not_a_dataset"));
    // Each dataset's outputs are those of `rfslam run`, bit for bit.
    let single = dir.join("single");
    let o = rfslam()
        .arg("run")
        .arg(&inputs[1])
        .args(["--backend", "rust", "--out"])
        .arg(&single)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "graph.g2o",
        "loops.csv",
        "radio_map.csv",
        "trajectories/user1.csv",
        "plots/all_users.svg",
    ] {
        assert!(
            std::fs::read(out.join("b_floor").join(f)).unwrap()
                == std::fs::read(single.join(f)).unwrap(),
            "{f} differs from rfslam run's"
        );
    }
    // Without --resume, results already there are not replaced.
    let o = batch();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr)
        .contains("already holds results of a_floor b_floor not_a_dataset"));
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
fn no_loop_found_is_a_warning_not_a_failure() {
    let mut ds = small();
    // Every scan of every user hears its own private APs: nothing is ever similar.
    for u in 0..ds.users.len() {
        deafen(&mut ds, u);
    }
    let mut opts = with(MotionSource::Tango, "rust");
    opts.config.model.min_bin_samples = 1;
    let r = run(&ds, &opts).unwrap();
    assert_eq!(r.loops.len(), 0);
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
fn a_track_linked_to_the_others_only_at_the_start_is_reported_as_unoriented() {
    // Two users of 200 s who share only the common start (3 loops there, all within 2 m): the solve turns
    // one track about the start (measured: 30 m mean error against 1.7 m for the raw odometry), and the
    // run must say that their relative heading is not observed.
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
fn runs_on_a_real_ilc_floor() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "runs_on_a_real_ilc_floor") else {
        return;
    };
    let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    // The floor plan: floor_info.json's size, the GeoJSON's floor and shop outlines in its metres.
    let plan = ds.floor_plan.as_ref().expect("F4 has floor_info.json");
    assert!((plan.width - 241.6437586249384).abs() < 1e-9);
    assert!(plan.rings.len() > 100, "{} rings", plan.rings.len());
    let inside = plan.rings.iter().flatten().all(|p| {
        (-1e-6..=plan.width + 1e-6).contains(&p[0]) && (-1e-6..=plan.height + 1e-6).contains(&p[1])
    });
    assert!(inside, "every outline lies on the floor");
    let opts = short_walks(StartProtocol::Common);
    let r = run(&ds, &opts).unwrap();
    let a = r.accuracy.unwrap();
    eprintln!(
        "ILC F4 (common-start protocol): {} walks, {} loops; estimate {:.2} +/- {:.2} m, odometry {:.2} +/- {:.2} m",
        r.counts.users, r.loops.len(), a.estimate.mean, a.estimate.std, a.odometry.mean, a.odometry.std
    );
    // One of the 109 walks has no WiFi at all and is left out with a warning.
    assert_eq!(r.counts.users, 108);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("5ddb93079191710006b5763b") || w.contains("left out")),
        "{:?}",
        &r.warnings[..3.min(r.warnings.len())]
    );
    assert!(
        a.estimate.count > 500,
        "{} waypoints evaluated",
        a.estimate.count
    );
    assert!(a.estimate.mean.is_finite());
}

#[test]
fn anchored_protocol_uses_priors_not_links() {
    let ds = simulate(&SimConfig {
        users: 3,
        duration: 400.0,
        seed: 4,
        ..Default::default()
    });
    let opts = with_start(MotionSource::Step, StartProtocol::Anchored);
    let r = run(&ds, &opts).unwrap();
    assert_eq!(r.counts.track_links, 0);
    let priors = count_edges(&r, rfslam::edges::EdgeGroup::Prior);
    assert_eq!(priors, 3);
    // Nothing is held fixed: the priors anchor every track.
    assert!(r.solution.summary.gauge_fixed.is_empty());
    let a = r.accuracy.unwrap();
    assert_eq!(
        a.estimate_alignment,
        rfslam_graph::Pose2::IDENTITY,
        "no alignment under the anchored protocol"
    );
    eprintln!(
        "anchored: estimate {:.2}, odometry {:.2}, oracle {:.2}",
        a.estimate.mean, a.odometry.mean, a.odometry_oracle_translation.mean
    );
    // Measured 5.94 m against 15.57 m for the raw PDR (6.94 m without the per-pair cap and the Cauchy
    // loss); the per-walk oracle translation of the raw PDR gives 8.35 m.
    assert!(a.odometry_oracle_translation.mean < a.odometry.mean);
    assert!(
        a.estimate.mean < 0.9 * a.odometry.mean,
        "{} vs {}",
        a.estimate.mean,
        a.odometry.mean
    );
    assert_anchored_at_first_waypoints(&r.tracks, &r.user_of_track, &ds);
}

/// Each track's dead reckoning passes its first waypoint at that waypoint's time: no other ground truth
/// places it (the ground truth interpolated at the first node's time would use the second waypoint).
fn assert_anchored_at_first_waypoints(
    tracks: &[rfslam::motion::Track],
    user_of_track: &[usize],
    ds: &Dataset,
) {
    for (tr, &u) in tracks.iter().zip(user_of_track) {
        let g = ds.users[u].ground_truth[0];
        let p = rfslam::motion::interpolate_pose(&tr.dense, g.t).unwrap_or(tr.dense[0].1);
        assert!(
            (p.x - g.x).hypot(p.y - g.y) < 1e-6,
            "{}: {p:?} at the first waypoint {g:?}",
            tr.user
        );
    }
}

#[test]
fn anchored_walks_on_real_floors_end_better_than_their_dead_reckoning() {
    for floor in ["F4", "B1"] {
        let Some(dir) = common::shared_or_skip(&format!("ilc20/site1/{floor}"), "anchored_walks")
        else {
            return;
        };
        let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
        let opts = short_walks(StartProtocol::Anchored);
        let r = run(&ds, &opts).unwrap();
        let a = r.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, anchored: estimate RMSE {:.2} (median {:.2}), raw PDR RMSE {:.2} (median {:.2}), oracle {:.2}",
            a.estimate.rmse,
            a.estimate.median,
            a.odometry.rmse,
            a.odometry.median,
            a.odometry_oracle_translation.rmse
        );
        // The anchor is the first waypoint alone: each walk's first scan comes ~2 s after it.
        assert_anchored_at_first_waypoints(&r.tracks, &r.user_of_track, &ds);
        // Measured: F4 3.85 against 4.48 m, B1 4.08 against 4.79 m (the issue asks for 30 % below:
        // not met). Without the per-pair cap and the Cauchy loss the loops made it worse: 6.22 and 5.90.
        assert!(
            a.estimate.rmse < 0.92 * a.odometry.rmse,
            "{floor}: {} vs {}",
            a.estimate.rmse,
            a.odometry.rmse
        );
        assert!(a.estimate.median < a.odometry.median);
        // With the walk refit (configs/anchored_refit.toml). Measured: F4 3.53, B1 3.88 m (21 % and 19 %
        // below the raw PDR).
        let mut refit = opts.clone();
        refit.config.refit.enabled = Some(true);
        let rr = run(&ds, &refit).unwrap();
        let b = rr.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, anchored with the walk refit: RMSE {:.2} (median {:.2}), walks moved {:.2} m on average",
            b.estimate.rmse,
            b.estimate.median,
            rr.refit.as_ref().unwrap().mean_shift
        );
        assert!(
            b.estimate.rmse < 0.84 * a.odometry.rmse && b.estimate.rmse < a.estimate.rmse,
            "{floor}: refit {} vs plain {} and raw {}",
            b.estimate.rmse,
            a.estimate.rmse,
            a.odometry.rmse
        );
        // The refit weighing each match by the solve's covariance of the matched node
        // (`refit.map_uncertainty`). Measured: F4 3.53 -> 3.34 m, B1 3.88 -> 3.83 m.
        let mut sure = refit.clone();
        sure.config.solver.marginals = true;
        sure.config.refit.map_uncertainty = true;
        let c = run(&ds, &sure).unwrap().accuracy.unwrap();
        eprintln!(
            "ILC {floor}, the refit with the map's uncertainty: RMSE {:.2} (median {:.2})",
            c.estimate.rmse, c.estimate.median
        );
        assert!(
            c.estimate.rmse < b.estimate.rmse,
            "{floor}: {}",
            c.estimate.rmse
        );
        // Step headings snapped to the floor's walking directions (`motion.building_axes`), alone and with
        // the refit (configs/anchored_axes_refit.toml). Measured: F4 3.53 and 3.25 m (27 % below the raw
        // PDR), B1 3.88 and 3.71 m (23 %); the axes at -13.3 and -10.8 degrees, strength 0.45 and 0.44.
        let mut axes = opts.clone();
        axes.config.motion.building_axes = Some(true);
        let ra = run(&ds, &axes).unwrap();
        let strength = ra.axes.as_ref().map_or(0.0, |x| x.strength);
        let c = ra.accuracy.unwrap();
        axes.config.refit.enabled = Some(true);
        let d = run(&ds, &axes).unwrap().accuracy.unwrap();
        eprintln!(
            "ILC {floor}, anchored with building axes (strength {strength:.2}): RMSE {:.2}, and the walk refit {:.2}; raw PDR snapped {:.2}",
            c.estimate.rmse, d.estimate.rmse, c.odometry.rmse
        );
        assert!(strength > 0.4, "{floor}: strength {strength}");
        // The baseline stays the PDR with the compass as measured.
        assert_eq!(
            c.odometry_measured_headings.as_ref().map(|m| m.rmse),
            Some(a.odometry.rmse)
        );
        assert!(
            c.estimate.rmse < a.estimate.rmse
                && d.estimate.rmse < b.estimate.rmse
                && d.estimate.rmse < 0.81 * a.odometry.rmse,
            "{floor}: axes {} and axes + refit {} vs plain {}, refit {} and raw {}",
            c.estimate.rmse,
            d.estimate.rmse,
            a.estimate.rmse,
            b.estimate.rmse,
            a.odometry.rmse
        );
        // One phone's walks recorded back to back, chained (`[chain]`): alone, and with the axes and the
        // refit (configs/anchored_axes_refit_chain.toml). Measured: F4 84 links, 3.29 and 3.01 m (33 %
        // below the raw PDR); B1 82 links, 3.88 and 3.62 m (24 %).
        let mut chain = opts.clone();
        chain.config.chain.enabled = Some(true);
        let rc = run(&ds, &chain).unwrap();
        assert!(
            rc.counts.chain_links > 70,
            "{floor}: {}",
            rc.counts.chain_links
        );
        let e = rc.accuracy.unwrap();
        axes.config.chain.enabled = Some(true);
        let f = run(&ds, &axes).unwrap().accuracy.unwrap();
        eprintln!(
            "ILC {floor}, anchored with walk chains ({} links): RMSE {:.2}; with the axes and the refit {:.2}",
            rc.counts.chain_links, e.estimate.rmse, f.estimate.rmse
        );
        assert!(
            e.estimate.rmse < 0.97 * a.estimate.rmse
                && f.estimate.rmse < d.estimate.rmse
                && f.estimate.rmse < 0.78 * a.odometry.rmse,
            "{floor}: chained {} and with axes + refit {} vs plain {}, axes + refit {} and raw {}",
            e.estimate.rmse,
            f.estimate.rmse,
            a.estimate.rmse,
            d.estimate.rmse,
            a.odometry.rmse
        );
        // And the fingerprints localisation matches best with (configs/anchored_axes_refit_chain_offset.toml:
        // RSS above a -100 dBm floor, -80 dBm threshold). Measured: F4 2.88 m (35.7 % below the raw
        // PDR), B1 3.35 m (30.2 %): the 30 % on both floors. The bound leaves a little room for
        // another machine's rounding.
        axes.config.fingerprint.weighting = Some(RssWeighting::Offset);
        axes.config.fingerprint.rss_threshold = Some(-80.0);
        let g = run(&ds, &axes).unwrap().accuracy.unwrap();
        eprintln!(
            "ILC {floor}, and with the localisation fingerprints: RMSE {:.2}",
            g.estimate.rmse
        );
        assert!(
            g.estimate.rmse < f.estimate.rmse && g.estimate.rmse < 0.71 * a.odometry.rmse,
            "{floor}: {} vs {} and raw {}",
            g.estimate.rmse,
            f.estimate.rmse,
            a.odometry.rmse
        );
        // Nothing set (what `rfslam run FLOOR` does): the protocol chosen from the floor, and under it
        // all of the above with the consensus loops (docs/LOOPS.md) and the paper's turning window of
        // 40. Measured: F4 3.01 m (32.8 % below the raw PDR), B1 3.56 m (25.7 %; 3.31 m, 30.9 %, with the
        // paper's loops: the consensus loops are right far more often but move B1's walks less well).
        let mut plain = PipelineOptions::default();
        plain.config.solver.backend = "rust".into();
        let rd = run(&ds, &plain).unwrap();
        assert_eq!(rd.protocol, StartProtocol::Anchored);
        assert_eq!(rd.protocol_choices.len(), 6, "{:?}", rd.protocol_choices);
        assert!(rd.notes.is_empty(), "{:?}", rd.notes);
        let h = rd.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, the defaults: RMSE {:.2} (median {:.2})",
            h.estimate.rmse, h.estimate.median
        );
        assert_eq!(
            h.odometry_measured_headings.map(|m| m.rmse),
            Some(a.odometry.rmse)
        );
        assert!(
            h.estimate.rmse < 0.76 * a.odometry.rmse,
            "{floor}: {} vs raw {}",
            h.estimate.rmse,
            a.odometry.rmse
        );
        // And the loops are right: measured 70.8 / 73.4 % within 5 m, 95.3 / 96.9 % within 10 m, 94.8 /
        // 94.0 % inside their own 95 % ellipse (B1 / F4).
        let p = &rd.loop_precision.as_ref().unwrap()[0];
        assert!(p.within_5m > 0.70 && p.within_10m > 0.95, "{floor}: {p:?}");
        assert!((0.92..0.97).contains(&p.inside_own_95), "{floor}: {p:?}");
    }
}

#[test]
fn unknown_starts_place_walks_from_wifi_alone() {
    // Walks starting at different intersections, as crowdsourced walks do.
    let ds = simulate(&SimConfig {
        users: 4,
        duration: 500.0,
        seed: 3,
        start_anywhere: true,
        ..Default::default()
    });
    let starts: Vec<[f64; 2]> = ds
        .users
        .iter()
        .map(|u| [u.ground_truth[0].x, u.ground_truth[0].y])
        .collect();
    assert!(starts.windows(2).any(|w| w[0] != w[1]), "{starts:?}");
    let opts = with_start(MotionSource::Tango, StartProtocol::Unknown);
    let r = run(&ds, &opts).unwrap();
    let p = r.placement.as_ref().unwrap();
    assert_eq!(p.placed(), 4, "{p:?}");
    assert!(r.unplaced.is_empty());
    // Every placed walk is joined by the placement's links, and gets a compass prior on its first node.
    assert!(r.counts.track_links >= 3);
    let priors = count_edges(&r, rfslam::edges::EdgeGroup::Prior);
    assert_eq!(priors, 4);
    let a = r.accuracy.unwrap();
    eprintln!(
        "unknown starts: estimate {:.2}, odometry placed by WiFi {:.2}",
        a.estimate.mean, a.odometry.mean
    );
    // Measured: 1.33 m against 7.00 m.
    assert!(a.estimate.mean < 0.4 * a.odometry.mean);
}

#[test]
fn unknown_starts_on_a_real_floor_report_unplaced_walks() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "unknown_starts_on_a_real_floor")
    else {
        return;
    };
    let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    let opts = short_walks(StartProtocol::Unknown);
    let r = run(&ds, &opts).unwrap();
    let p = r.placement.as_ref().unwrap();
    let a = r.accuracy.unwrap();
    eprintln!(
        "ILC F4, unknown starts: {} of {} walks placed; estimate median {:.2} m, mean {:.2} m",
        p.placed(),
        p.offsets.len(),
        a.estimate.median,
        a.estimate.mean
    );
    // Measured: 8 of 108 placed (median 2.73 m, mean 3.37 m): far from the 95 %.
    assert_eq!(p.placed() + r.unplaced.len(), 108);
    // The ground truth bounds it: walks meeting within 3 m at 3+ nodes form 4 groups, the largest of
    // 96 of the 106 walks with ground truth.
    let o = r.overlap.as_ref().unwrap();
    assert_eq!(
        (o.walks, o.groups.len(), o.largest()),
        (106, 4, 96),
        "{o:?}"
    );
    assert!(p.placed() >= 5);
    assert!(a.estimate.median < 5.0);
    assert!(r.warnings.iter().any(|w| w.contains("could not be placed")));
}

#[test]
fn a_walk_is_localised_on_a_radio_map() {
    use rfslam::localize::{errors_at_ground_truth, localize, RadioMap};
    let ds = simulate(&SimConfig {
        users: 3,
        duration: 400.0,
        seed: 6,
        ..Default::default()
    });
    let mut opts = with(MotionSource::Step, "rust");
    // The map: the first two users' fingerprints at their optimised positions.
    let mut two = ds.clone();
    two.users.truncate(2);
    let r = run(&two, &opts).unwrap();
    let align = r.accuracy.as_ref().unwrap().estimate_alignment;
    let mut map = RadioMap::with_measure(&r.config.fingerprint);
    for (t, tr) in r.tracks.iter().enumerate() {
        for (k, n) in tr.nodes.iter().enumerate() {
            let p = r.estimate[t][k];
            map.push(
                align.transform_point([p.x, p.y]),
                &two.users[r.user_of_track[t]].scans[n.scan],
            );
        }
    }
    // The third walk, from its own PDR (started at the origin) and WiFi only.
    opts.config.start.protocol = StartProtocol::Common;
    let log = &ds.users[2];
    let track = rfslam::motion::walk_track(log, &opts.config.motion, false, None).unwrap();
    let fps: Vec<_> = track
        .nodes
        .iter()
        .map(|n| {
            rfslam::fingerprint::Fingerprint::from_scan(
                &log.scans[n.scan],
                &opts.config.fingerprint,
            )
        })
        .collect();
    let l = localize(&track, &fps, &map, &opts.config.localize).unwrap();
    let e =
        rfslam::evaluate::ErrorStats::from_errors(&errors_at_ground_truth(&track, &l.poses, log));
    let raw: Vec<_> = track.nodes.iter().map(|n| n.pose).collect();
    let unplaced =
        rfslam::evaluate::ErrorStats::from_errors(&errors_at_ground_truth(&track, &raw, log));
    eprintln!(
        "localised: {} of {} nodes matched; median {:.2} m, mean {:.2} m (PDR from the origin: {:.2} m)",
        l.matched,
        l.poses.len(),
        e.median,
        e.mean,
        unplaced.mean
    );
    // Measured: 198 of 401 nodes, median 3.85 m with the similarity field (185 and 3.72 m without it;
    // 3.87 m averaging each node's matches).
    assert!(5 * l.matched > 2 * l.poses.len());
    assert!(e.median < 4.2, "median {}", e.median);
}

#[test]
fn localisation_leave_one_walk_out_on_a_real_floor() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "localisation_leave_one_walk_out")
    else {
        return;
    };
    let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    let opts = short_walks(StartProtocol::Anchored);
    let r =
        rfslam::experiments::leave_one_out(&ds, &opts.config, Default::default(), false).unwrap();
    eprintln!(
        "ILC F4 leave-one-walk-out: {} walks, localised median {:.2} m (mean {:.2}), anchored raw PDR median {:.2} m",
        r.walks, r.localized.median, r.localized.mean, r.anchored_pdr.median
    );
    // Measured: 104 walks, median 3.19 m with the walk fitted whole and the similarity field (3.44 m
    // without it) against 2.80 m for the anchored raw PDR (the issue asks for below it: not met).
    assert!(r.walks >= 100);
    assert!(r.localized.median < 3.5, "median {}", r.localized.median);
    // The per-walk rows add up to the table.
    assert_eq!(r.per_walk.len(), r.walks);
    let waypoints: usize = r.per_walk.iter().map(|w| w.localized.len()).sum();
    assert_eq!(waypoints, r.localized.count);
    assert!(r
        .per_walk
        .iter()
        .all(|w| w.localized.len() == w.anchored_pdr.len() && w.rotation.abs() <= 0.3 + 1e-9));
    // The same walks with one setting changed.
    let variant = |what: &str, change: &dyn Fn(&mut rfslam::config::Config)| {
        let mut cfg = opts.config.clone();
        change(&mut cfg);
        let v = rfslam::experiments::leave_one_out(&ds, &cfg, Default::default(), false).unwrap();
        eprintln!(
            "{what}: median {:.2} m (mean {:.2})",
            v.localized.median, v.localized.mean
        );
        assert_eq!(v.walks, r.walks);
        v
    };
    // Without the similarity field (`localize.field_weight = 0`) the fit has only the matches' likelihood.
    // Measured: median 3.44 m, mean 4.38 m, against 3.19 and 4.03 with it.
    let p = variant("without the similarity field", &|c| {
        c.localize.field_weight = 0.0
    });
    assert!(
        r.localized.median < p.localized.median - 0.1 && r.localized.mean < p.localized.mean - 0.2,
        "with {:?}, without {:?}",
        r.localized,
        p.localized
    );
    // A map with its positions' covariances (`solver.marginals`), the fit trusting uncertain map
    // fingerprints less (`localize.map_uncertainty`). Measured: median 3.19 -> 3.12 m, mean 4.03 -> 3.86 m
    // (without the similarity field 3.44 -> 3.31 m, 4.38 -> 4.09 m).
    let u = variant("with the map's uncertainty", &|c| {
        c.solver.marginals = true;
        c.localize.map_uncertainty = true;
    });
    assert!(
        u.localized.mean < r.localized.mean - 0.15,
        "{}",
        u.localized.mean
    );
    assert!(
        u.localized.median < r.localized.median,
        "{}",
        u.localized.median
    );
}

#[test]
fn localize_command_places_walks_on_a_written_map() {
    let base = common::scratch("localize_cli");
    let (data, out) = (base.join("data"), base.join("out"));
    let ok = |args: &[&std::ffi::OsStr]| {
        let o = Command::new(common::rfslam_bin())
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let s = |x: &str| std::ffi::OsString::from(x);
    ok(&[
        &s("simulate"),
        &s("--users"),
        &s("2"),
        &s("--duration"),
        &s("200"),
        &s("--out"),
        data.as_os_str(),
    ]);
    ok(&[
        &s("run"),
        data.as_os_str(),
        &s("--backend"),
        &s("rust"),
        &s("--out"),
        out.as_os_str(),
    ]);
    // The map records how it read fingerprints, so walks placed on it are read the same way.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("radio_map.json")).unwrap())
            .unwrap();
    assert_eq!(
        json["fingerprint"],
        serde_json::json!({"rss_threshold": -70.0, "weighting": "raw", "offset_floor": -100.0})
    );
    let placed = base.join("placed.csv");
    let picture = base.join("placed.svg");
    let localize = [
        s("localize"),
        data.clone().into(),
        s("--map"),
        out.join("radio_map.json").into(),
        s("--out"),
        placed.clone().into(),
        s("--plot"),
        picture.clone().into(),
    ];
    let refs: Vec<&std::ffi::OsStr> = localize.iter().map(|a| a.as_os_str()).collect();
    let text = ok(&refs);
    assert!(
        text.contains("nodes matched the map") && text.contains("margin"),
        "{text}"
    );
    let csv = std::fs::read_to_string(&placed).unwrap();
    assert!(csv.starts_with("user,t,x,y,theta\n") && csv.lines().count() > 100);
    // The picture: each walk as placed and its ground truth, over the map's fingerprints.
    let svg = std::fs::read_to_string(&picture).unwrap();
    assert!(
        svg.contains("2 walk(s) localised on a radio map")
            && svg.contains("radio map fingerprints")
            && svg.contains("user1: ground truth")
            && svg.matches("<polyline").count() >= 4,
        "{svg}"
    );
    // Neither file is written over.
    let o = Command::new(common::rfslam_bin())
        .args(&localize)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not overwrite"));
    // Walks with no ground truth, under a config whose start protocol is anchored (the map's): each
    // walk is still placed from its own PDR, not refused for want of a waypoint.
    let bare = base.join("bare");
    common::copy_dir(&data, &bare);
    for e in std::fs::read_dir(&bare).unwrap() {
        let truth = e.unwrap().path().join("ground_truth.csv");
        if truth.exists() {
            std::fs::remove_file(truth).unwrap();
        }
    }
    let anchored = base.join("anchored.toml");
    std::fs::write(&anchored, "[start]\nprotocol = \"anchored\"\n").unwrap();
    let text = ok(&[
        &s("localize"),
        bare.as_os_str(),
        &s("--map"),
        out.join("radio_map.json").as_os_str(),
        &s("--config"),
        anchored.as_os_str(),
    ]);
    assert_eq!(text.matches("nodes matched the map").count(), 2, "{text}");
    // A file that is not a radio map: a clear error naming it.
    let o = Command::new(common::rfslam_bin())
        .args([
            s("localize"),
            data.clone().into(),
            s("--map"),
            out.join("model.json").into(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a radio map"));
    // Leave-one-walk-out into a folder: per-walk rows, the error distributions and the table.
    let loo = base.join("loo");
    let args = [
        s("localize"),
        s("--leave-one-out"),
        data.clone().into(),
        s("--backend"),
        s("rust"),
        s("--out"),
        loo.clone().into(),
    ];
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    let text = ok(&refs);
    let rows = std::fs::read_to_string(loo.join("leave_one_out.csv")).unwrap();
    assert!(
        rows.starts_with("user,nodes,matched,fit_rotation,fit_margin,waypoints,"),
        "{rows}"
    );
    assert_eq!(rows.lines().count(), 3, "a row per walk: {rows}");
    let summary = std::fs::read_to_string(loo.join("summary.md")).unwrap();
    assert!(summary.contains("leave-one-walk-out over 2 walks") && text.contains(&summary));
    let svg = std::fs::read_to_string(loo.join("errors.svg")).unwrap();
    assert!(svg.contains("localised on the map") && svg.matches("<polyline").count() == 2);
    // The folder is not written over.
    let o = Command::new(common::rfslam_bin())
        .args(&args)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not empty"));
}

#[test]
fn unknown_starts_with_one_walk_place_it_alone() {
    let ds = simulate(&SimConfig {
        users: 1,
        duration: 200.0,
        seed: 2,
        ..Default::default()
    });
    let opts = with_start(MotionSource::Tango, StartProtocol::Unknown);
    let r = run(&ds, &opts).unwrap();
    assert_eq!(r.placement.as_ref().unwrap().placed(), 1);
    assert!(r.unplaced.is_empty());
    assert_eq!(r.counts.track_links, 0);
}

#[test]
fn unknown_starts_place_a_simulated_crowd_of_short_walks() {
    // 60 walks of a minute each, starting anywhere: the shape of crowdsourced data, with informative WiFi.
    let ds = simulate(&SimConfig {
        users: 60,
        duration: 60.0,
        seed: 9,
        start_anywhere: true,
        ..Default::default()
    });
    let opts = short_walks(StartProtocol::Unknown);
    let r = run(&ds, &opts).unwrap();
    let p = r.placement.as_ref().unwrap();
    let a = r.accuracy.unwrap();
    eprintln!(
        "simulated crowd, unknown starts: {} of {} placed; estimate {:.2} m (median {:.2}), placed raw PDR {:.2} m",
        p.placed(),
        p.offsets.len(),
        a.estimate.mean,
        a.estimate.median,
        a.odometry.mean
    );
    // Measured: 58 of 60 placed, 3.40 m (median 3.17) against 7.28 m.
    assert!(p.placed() as f64 >= 0.95 * p.offsets.len() as f64);
    assert!(a.estimate.mean < 4.0 && a.estimate.median < 3.6);
    assert!(a.estimate.mean < 0.6 * a.odometry.mean);
}

#[test]
fn loop_variances_estimated_from_the_solution_reweight_the_graph() {
    // The demo's building (seed 1), Tango-like odometry: the learned var(d|s) overstates how far apart
    // the accepted loops' fingerprints are, and variance-component estimation measures by how much.
    let ds = simulate(&SimConfig::default());
    let mut opts = with(MotionSource::Tango, "rust");
    let plain = run(&ds, &opts).unwrap();
    opts.config.solver.estimate_variances = vec![
        rfslam::edges::EdgeGroup::FingerprintLoop,
        rfslam::edges::EdgeGroup::TurningLoop,
    ];
    let r = run(&ds, &opts).unwrap();
    let v = r.variances.as_ref().expect("a variance report");
    eprint!("{}", v.table());
    assert!(v.converged);
    let (group, factor) = v.factors[0].clone();
    assert_eq!(group.group, "fingerprint_loop");
    // Measured: 0.112 (the model's variances about 9x the loops' scatter at the solution).
    assert!((0.08..0.2).contains(&factor), "{factor}");
    // The graph carries the reweighted loops: position variance = model variance x factor.
    let first = r
        .graph
        .edges()
        .iter()
        .find(|e| r.graph.group(e.group).name == "fingerprint_loop")
        .unwrap();
    let var = 1.0 / first.information.matrix()[(0, 0)];
    // Loop edges enter the graph in `r.loops` order.
    let learned = r
        .loops
        .iter()
        .find(|l| l.kind == rfslam::loops::LoopKind::Fingerprint)
        .unwrap()
        .xy_variance;
    assert!((var / (learned * factor) - 1.0).abs() < 1e-9);
    // Measured: 0.80 m against 1.05 m with the model's variances as learned.
    let (a, b) = (
        r.accuracy.as_ref().unwrap().estimate.mean,
        plain.accuracy.as_ref().unwrap().estimate.mean,
    );
    eprintln!("estimated loop variances {a:.3} m, learned {b:.3} m");
    assert!(a < 0.85 && b > 1.0, "{a} vs {b}");
    assert!(plain.variances.is_none());
}

#[test]
fn odometry_scales_estimated_with_the_poses_match_the_simulated_ones() {
    // The demo's building (seed 1), Tango-like odometry: each user's odometry is stretched by its own
    // scale error (SIMULATOR.md). From the common start only the ratios are observable (mean held at 1).
    let ds = simulate(&SimConfig::default());
    let mut opts = with(MotionSource::Tango, "rust");
    let plain = run(&ds, &opts).unwrap();
    opts.config.motion.estimate_scale = true;
    let r = run(&ds, &opts).unwrap();
    let report = r.scales.as_ref().expect("a scale report");
    assert!(report.converged, "{report:?}");
    let length = |p: &mut dyn Iterator<Item = (f64, f64)>| {
        let pts: Vec<(f64, f64)> = p.collect();
        pts.windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum::<f64>()
    };
    // The scale that undoes each user's stretch, normalised to mean 1 as the estimate is.
    let truth: Vec<f64> = ds
        .users
        .iter()
        .map(|u| {
            length(&mut u.ground_truth.iter().map(|g| (g.x, g.y)))
                / length(&mut u.odometry.iter().map(|o| (o.pose.x, o.pose.y)))
        })
        .collect();
    let mean = truth.iter().sum::<f64>() / truth.len() as f64;
    for (est, t) in report.scales.iter().zip(&truth) {
        eprintln!("scale {est:.4}, simulated {:.4}", t / mean);
        // Measured: within 0.7 % on every user (Tango-like poses every 5 s, interpolated at the scans).
        assert!(
            (est - t / mean).abs() < 0.01,
            "{:?} vs {truth:?}",
            report.scales
        );
    }
    // Measured: 0.87 m against 1.05 m with the odometry's scale as given.
    let (a, b) = (
        r.accuracy.as_ref().unwrap().estimate.mean,
        plain.accuracy.as_ref().unwrap().estimate.mean,
    );
    eprintln!("with scales {a:.3} m, without {b:.3} m");
    assert!(a < b - 0.1 && b > 1.0, "{a} vs {b}");
    assert!(plain.scales.is_none());
    // With the scales estimated the odometry model is right enough for the loops' variance components:
    // measured 0.69 m (89.9 % below the raw 6.81 m; the paper: 90.4 %).
    opts.config.solver.estimate_variances = vec![
        rfslam::edges::EdgeGroup::FingerprintLoop,
        rfslam::edges::EdgeGroup::TurningLoop,
    ];
    let both = run(&ds, &opts).unwrap();
    assert!(both.scales.is_some() && both.variances.is_some());
    let c = both.accuracy.as_ref().unwrap();
    eprintln!("with scales and loop variances {:.3} m", c.estimate.mean);
    assert!(c.estimate.mean < 0.72 && c.estimate.mean < 0.105 * c.odometry.mean);
}

/// One simulated phone's long walk cut into walks of 60 s with 5 s pauses, as crowdsourced walks are:
/// each piece a user of its own, recorded by one device, starting where the previous one ended.
fn one_phone_in_pieces(seed: u64, device: Option<&str>) -> Dataset {
    let whole = simulate(&SimConfig {
        users: 1,
        duration: 600.0,
        seed,
        ..Default::default()
    });
    let u = &whole.users[0];
    let mut ds = Dataset {
        name: "pieces".into(),
        walks_start_apart: true,
        bssids: whole.bssids.clone(),
        ..Default::default()
    };
    for k in 0..9 {
        let (t0, t1) = (k as f64 * 65.0, k as f64 * 65.0 + 60.0);
        let within = |t: f64| t >= t0 && t < t1;
        ds.users.push(rfslam::dataset::UserLog {
            name: format!("walk{k}"),
            device: device.map(str::to_string),
            scans: u.scans.iter().filter(|s| within(s.t)).cloned().collect(),
            accelerometer: u
                .accelerometer
                .iter()
                .filter(|a| within(a.t))
                .copied()
                .collect(),
            heading: u.heading.iter().filter(|h| within(h.t)).copied().collect(),
            ground_truth: u
                .ground_truth
                .iter()
                .filter(|g| within(g.t))
                .copied()
                .collect(),
            ..Default::default()
        });
    }
    ds
}

#[test]
fn one_phones_consecutive_walks_are_chained() {
    let mut opts = short_walks(StartProtocol::Anchored);
    let plain = run(&one_phone_in_pieces(2, Some("phone")), &opts).unwrap();
    opts.config.chain.enabled = Some(true);
    let r = run(&one_phone_in_pieces(2, Some("phone")), &opts).unwrap();
    // Eight pauses of 5 s (plus the scan spacing): eight links, from each walk's last node to the next
    // walk's first, as chain-link edges.
    assert_eq!(r.counts.chain_links, 8);
    assert_eq!(count_edges(&r, rfslam::edges::EdgeGroup::ChainLink), 8);
    assert_eq!(count_edges(&r, rfslam::edges::EdgeGroup::TrackLink), 0);
    for (k, c) in r.chain.iter().enumerate() {
        assert_eq!((c.from, c.to), (k, k + 1));
        assert!(c.gap >= 5.0 && c.gap < 8.0 && (c.sigma - (1.0 + 0.5 * c.gap)).abs() < 1e-12);
    }
    let (a, p) = (r.accuracy.clone().unwrap(), plain.accuracy.unwrap());
    eprintln!(
        "one phone in 9 pieces: chained RMSE {:.2}, not chained {:.2}, raw PDR {:.2}",
        a.estimate.rmse, p.estimate.rmse, p.odometry.rmse
    );
    // Measured: 3.54 m against 4.53 m not chained (raw PDR 4.56 m).
    assert!(
        a.estimate.rmse < 0.85 * p.estimate.rmse,
        "{} vs {}",
        a.estimate.rmse,
        p.estimate.rmse
    );
    // The links are in loops.csv (position variance) and drawn with the walks.
    let out = common::scratch("pipeline_chain").join("out");
    let ds = one_phone_in_pieces(2, Some("phone"));
    write_outputs(&r, &ds, &out, &Default::default()).unwrap();
    let loops = std::fs::read_to_string(out.join("loops.csv")).unwrap();
    let rows: Vec<&str> = loops
        .lines()
        .filter(|l| l.starts_with("chain_link,"))
        .collect();
    assert_eq!(rows.len(), 8);
    let c = r.chain[0];
    assert!(
        rows[0].starts_with("chain_link,walk0,")
            && rows[0].contains(",walk1,")
            && rows[0].ends_with(&format!(",,{},", c.sigma * c.sigma)),
        "{}",
        rows[0]
    );
    let svg = std::fs::read_to_string(out.join("plots/all_users.svg")).unwrap();
    assert!(svg.contains("chain links (one phone's consecutive walks)"));
    // Without their phone the walks are not chained, and the run says why.
    let r = run(&one_phone_in_pieces(2, None), &opts).unwrap();
    assert_eq!(r.counts.chain_links, 0);
    assert!(r
        .warnings
        .iter()
        .any(|w| w.contains("chain.enabled: no two walks of one phone")));
    // Chains are for anchored starts only.
    opts.config.start.protocol = StartProtocol::Unknown;
    let r = run(&one_phone_in_pieces(2, Some("phone")), &opts).unwrap();
    assert_eq!(r.counts.chain_links, 0);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("ignored under unknown")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn tango_frames_facing_different_ways_are_turned_into_one_by_wifi() {
    // The demo's building (seed 1) with three users' Tango-like frames turned, as VIO sessions start in
    // their own yaw. The paper's graph cannot gate loops across such frames (measured: 34 m mean error
    // against 1.05 m); `[frames]` turns them back from WiFi alone.
    let ds = simulate(&SimConfig::default());
    let turns = [0.0, 1.2, -2.0, 3.0];
    let mut turned = ds.clone();
    for (u, &a) in turned.users.iter_mut().zip(&turns) {
        let (s, c) = f64::sin_cos(a);
        for p in &mut u.odometry {
            let q = p.pose;
            p.pose = rfslam_graph::variables::Pose2::new(
                c * q.x - s * q.y,
                s * q.x + c * q.y,
                rfslam_graph::variables::wrap_angle(q.theta + a),
            );
        }
    }
    let plain = with(MotionSource::Tango, "rust");
    let mut aligned = plain.clone();
    aligned.config.frames.enabled = true;
    let mean = |r: &rfslam::pipeline::PipelineResult| r.accuracy.as_ref().unwrap().estimate.mean;

    let broken = run(&turned, &plain).unwrap();
    assert!(mean(&broken) > 10.0, "{}", mean(&broken));
    assert!(
        broken
            .warnings
            .iter()
            .any(|w| w.contains("[frames] enabled = true")),
        "{:?}",
        broken.warnings
    );

    let as_given = run(&ds, &aligned).unwrap();
    let fixed = run(&turned, &aligned).unwrap();
    let (f0, f1) = (
        as_given.frames.as_ref().unwrap(),
        fixed.frames.as_ref().unwrap(),
    );
    assert_eq!((f1.reference, f1.aligned()), (Some(0), 4));
    for (k, turn) in turns.iter().enumerate().skip(1) {
        let (y0, y1) = (f0.yaws[k].unwrap(), f1.yaws[k].unwrap());
        // The frames as simulated face the same way, up to each user's early Tango drift.
        assert!(y0.abs() < 0.1, "user {k}: {y0}");
        let e = rfslam_graph::variables::wrap_angle(y1 - (y0 - turn));
        assert!(e.abs() < 0.01, "user {k}: turned back by {y1}, {e} off");
    }
    // Measured: 1.05 m either way; the raw odometry with its frames aligned, 6.06 m (6.81 as simulated).
    assert!((mean(&fixed) - mean(&as_given)).abs() < 0.02);
    assert!(mean(&fixed) < 1.2, "{}", mean(&fixed));
    let acc = fixed.accuracy.as_ref().unwrap();
    assert!(acc.odometry_frames_aligned && acc.odometry.mean < 7.0);
    assert_eq!(acc.odometry_label(), "raw odometry, frames aligned by WiFi");
    // A track whose WiFi matches nobody's keeps its frame, and the run names it.
    let mut deaf = turned.clone();
    deafen(&mut deaf, 3);
    let r = run(&deaf, &aligned).unwrap();
    let f = r.frames.as_ref().unwrap();
    assert_eq!((f.aligned(), f.yaws[3]), (3, None));
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("1 of 4 Tango-style tracks") && w.ends_with("user4")),
        "{:?}",
        r.warnings
    );
    // A single track: nothing to turn it into, and the run says so.
    let mut one = ds.clone();
    one.users.truncate(1);
    let r = run(&one, &aligned).unwrap();
    assert_eq!(r.frames.unwrap().aligned(), 0);
    assert!(r.warnings.iter().any(|w| w.contains("a single track")));
    // Step-counter tracks share the compass's north: nothing to turn.
    let mut step = aligned.clone();
    step.config.motion.source = MotionSource::Step;
    let r = run(&ds, &step).unwrap();
    assert_eq!(r.frames.unwrap().aligned(), 0);
    assert!(r
        .warnings
        .iter()
        .any(|w| w.contains("no Tango-style track")));
}

/// Every `k`th user's waypoints, taken away (and returned, for the evaluation).
fn strip_waypoints(ds: &mut Dataset, k: usize) -> Vec<(usize, rfslam::dataset::UserLog)> {
    (0..ds.users.len())
        .filter(|u| u % k == k - 1)
        .map(|u| {
            let log = ds.users[u].clone();
            ds.users[u].ground_truth.clear();
            (u, log)
        })
        .collect()
}

/// The localised walks' errors at their (stripped) waypoints, and the same walks' raw PDR anchored at
/// their first waypoint.
fn localised_errors(
    r: &rfslam::pipeline::PipelineResult,
    stripped: &[(usize, rfslam::dataset::UserLog)],
    cfg: &Config,
) -> (rfslam::evaluate::ErrorStats, rfslam::evaluate::ErrorStats) {
    use rfslam::localize::errors_at_ground_truth;
    let (mut loc, mut pdr) = (Vec::new(), Vec::new());
    let mut anchored = cfg.clone();
    anchored.start.protocol = StartProtocol::Anchored;
    for w in &r.localized {
        let (_, log) = stripped.iter().find(|(u, _)| *u == w.user).unwrap();
        loc.extend(errors_at_ground_truth(&w.track, &w.placed.poses, log));
        let a = rfslam::motion::walk_track(log, &anchored.motion, true, None).unwrap();
        let raw: Vec<_> = a.nodes.iter().map(|n| n.pose).collect();
        pdr.extend(errors_at_ground_truth(&a, &raw, log));
    }
    (
        rfslam::evaluate::ErrorStats::from_errors(&loc),
        rfslam::evaluate::ErrorStats::from_errors(&pdr),
    )
}

#[test]
fn walks_without_a_waypoint_are_localised_on_the_anchored_walks_map() {
    for floor in ["F4", "B1"] {
        let Some(dir) =
            common::shared_or_skip(&format!("ilc20/site1/{floor}"), "walks_without_a_waypoint")
        else {
            return;
        };
        let mut ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
        let stripped = strip_waypoints(&mut ds, 4);
        for config in ["anchored.toml", "anchored_axes_refit_chain_offset.toml"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join("configs")
                .join(config);
            let mut cfg = Config::load(&path).unwrap();
            // `auto` resolves it: most walks have their waypoint.
            cfg.start.protocol = StartProtocol::Auto;
            let r = run(
                &ds,
                &PipelineOptions {
                    config: cfg.clone(),
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(r.protocol, StartProtocol::Anchored);
            let (loc, pdr) = localised_errors(&r, &stripped, &cfg);
            eprintln!(
                "ILC {floor}, {config}: {} of {} walks without a waypoint localised on the map of {}: median {:.2} m (mean {:.2}, RMSE {:.2}); their raw PDR anchored at the waypoint they lost: median {:.2} (mean {:.2})",
                r.localized.len(), stripped.len(), r.tracks.len(), loc.median, loc.mean, loc.rmse, pdr.median, pdr.mean
            );
            // With `[chain]`, a walk recorded right before or after an anchored one is held by that
            // link (measured: 26 of 27 walks on F4, 29 of 37 on B1).
            let tied = r.localized.iter().filter(|w| w.ties > 0).count();
            if cfg.chain.is_enabled() {
                assert!(3 * tied > 2 * r.localized.len(), "{floor}: {tied} tied");
            } else {
                assert_eq!(tied, 0);
            }
            // Measured (every 4th walk stripped): F4 27 of 27, median 4.17 and 3.60 m; B1 37 of 39 (two
            // have fewer than two scans with motion), 4.35 and 4.12 m (without the similarity field:
            // 4.88, 3.76, 4.27 and 4.38 m). Their raw PDR started where they really began: 2.58 and
            // 2.48 m. Not below it, as with the leave-one-out.
            assert!(
                r.localized.len() + 2 >= stripped.len(),
                "{floor}, {config}: {} of {}",
                r.localized.len(),
                stripped.len()
            );
            assert!(loc.median < 5.4, "{floor}, {config}: median {}", loc.median);
            assert!(loc.count > 100);
        }
    }
}

#[test]
fn walks_without_a_waypoint_are_localised_on_a_simulated_crowds_map() {
    let mut ds = simulate(&SimConfig {
        users: 40,
        duration: 60.0,
        seed: 9,
        start_anywhere: true,
        ..Default::default()
    });
    let stripped = strip_waypoints(&mut ds, 4);
    let mut opts = short_walks(StartProtocol::Auto);
    let r = run(&ds, &opts).unwrap();
    assert_eq!(r.protocol, StartProtocol::Anchored);
    let (loc, pdr) = localised_errors(&r, &stripped, &opts.config);
    eprintln!(
        "simulated crowd: {} of {} walks without a waypoint localised on the map of {}: median {:.2} m (mean {:.2}); their raw PDR anchored at the waypoint they lost: median {:.2} (mean {:.2})",
        r.localized.len(), stripped.len(), r.tracks.len(), loc.median, loc.mean, pdr.median, pdr.mean
    );
    // Measured: 10 of 10, median 2.15 m (mean 2.66; 2.21 and 2.88 without the similarity field) on the
    // map of the other 30, where the same walks' raw PDR started at their true start is 3.54 m off
    // (mean 4.59).
    assert_eq!(r.localized.len(), stripped.len());
    assert_eq!(r.counts.localized_walks, stripped.len());
    assert!(
        loc.median < 2.5 && loc.median < pdr.median,
        "{loc:?} {pdr:?}"
    );
    // A walk that fits another place almost as well is named in a warning.
    for w in &r.localized {
        let named = r
            .warnings
            .iter()
            .any(|x| x.contains("almost as well") && x.contains(&w.track.user));
        assert_eq!(named, w.placed.fit.margin < rfslam::localize::UNSURE_MARGIN);
    }
    // Outputs: their trajectories beside the others' (no truth column), and report.json lists them.
    let out = common::scratch("localised_walks");
    write_outputs(&r, &ds, &out, &Default::default()).unwrap();
    for w in &r.localized {
        let csv = std::fs::read_to_string(out.join(format!("trajectories/{}.csv", w.track.user)))
            .unwrap();
        assert_eq!(csv.lines().count(), w.track.nodes.len() + 1);
        assert!(csv.lines().skip(1).all(|l| l.ends_with(",,")));
        let svg =
            std::fs::read_to_string(out.join(format!("plots/user_{}.svg", w.track.user))).unwrap();
        assert!(svg.contains("localised on the map") && svg.contains("anchored walks (the map)"));
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let listed = report["localized"].as_array().unwrap();
    assert_eq!(listed.len(), stripped.len());
    assert!(listed.iter().all(|w| (w["fit_margin"].is_null()
        || w["fit_margin"].as_f64().unwrap() >= 0.0)
        && w["chain_ties"] == 0));
    assert_eq!(report["parameters"]["start"]["unanchored"], "localize");
    std::fs::remove_dir_all(&out).unwrap();
    // With no waypoint at all there is no map to localise on: a clear error.
    let mut bare = ds.clone();
    for u in &mut bare.users {
        u.ground_truth.clear();
    }
    let mut anchored = opts.clone();
    anchored.config.start.protocol = StartProtocol::Anchored;
    let Err(e) = run(&bare, &anchored) else {
        panic!("anchored with no waypoint ran")
    };
    let e = e.to_string();
    assert!(
        e.contains("none of the 40 walk(s) has a ground-truth waypoint"),
        "{e}"
    );
    // Left out instead, each with a warning naming it.
    opts.config.start.unanchored = rfslam::config::Unanchored::LeaveOut;
    let left = run(&ds, &opts).unwrap();
    assert!(left.localized.is_empty());
    assert_eq!(left.tracks.len(), r.tracks.len());
    for (_, log) in &stripped {
        assert!(
            left.warnings
                .iter()
                .any(|w| w.contains(&log.name) && w.contains("no ground-truth waypoint")),
            "{}: {:?}",
            log.name,
            left.warnings
        );
    }
}

/// `rfslam eval` measures a run as the run measured itself: an anchored run in the ground truth's frame
/// as it is (the run's own figures), unless asked to align.
#[test]
fn eval_follows_the_runs_protocol() {
    let dir = common::scratch("pipeline_eval_anchored");
    let data = dir.join("crowd");
    common::simulate(
        &data,
        &[
            "--users",
            "12",
            "--duration",
            "60",
            "--seed",
            "3",
            "--start-anywhere",
            "--pdr",
            "step",
        ],
    );
    let out = dir.join("out");
    let o = Command::new(common::rfslam_bin())
        .arg("run")
        .arg(&data)
        .args(["--backend", "rust", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["parameters"]["start"]["protocol"], "anchored");
    let eval = |flag: Option<&str>| {
        let o = Command::new(common::rfslam_bin())
            .arg("eval")
            .arg(&data)
            .arg("--estimate")
            .arg(&out)
            .args(flag)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        (
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let row = |v: &serde_json::Value| {
        format!(
            "| C-SLAM-RF | {:.2} +/- {:.2} |",
            v["mean"].as_f64().unwrap(),
            v["std"].as_f64().unwrap()
        )
    };
    let own = row(&report["accuracy"]["estimate"]);
    let (text, note) = eval(None);
    assert!(
        text.contains(&own) && text.contains("with no alignment"),
        "{own}\n{text}"
    );
    assert!(
        note.contains("start protocol anchored, no alignment"),
        "{note}"
    );
    let (aligned, _) = eval(Some("--align"));
    assert!(
        aligned.contains("after one rigid SE(2) alignment"),
        "{aligned}"
    );
    let (same, _) = eval(Some("--no-align"));
    assert_eq!(same, text);
}

/// `solver.marginals`: every node's position covariance beside its estimate (trajectories, radio map,
/// report), positive definite, growing away from the gauge, and the same from both backends.
#[test]
fn marginals_are_written_beside_the_estimate() {
    let dir = common::scratch("pipeline_marginals");
    let data = dir.join("data");
    common::simulate(&data, &["--users", "2", "--duration", "200", "--seed", "5"]);
    let config = dir.join("marginals.toml");
    std::fs::write(&config, "[solver]\nmarginals = true\n").unwrap();
    let run = |backend: &str| {
        let out = dir.join(format!("out_{backend}"));
        let o = Command::new(common::rfslam_bin())
            .arg("run")
            .arg(&data)
            .args(["--motion", "tango", "--backend", backend, "--config"])
            .arg(&config)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("marginals: position 1-sigma"));
        out
    };
    let read = |out: &std::path::Path| -> Vec<[f64; 3]> {
        let text = std::fs::read_to_string(out.join("trajectories/user1.csv")).unwrap();
        let mut lines = text.lines();
        assert!(lines
            .next()
            .unwrap()
            .ends_with(",truth_x,truth_y,cov_xx,cov_xy,cov_yy"));
        lines
            .map(|l| {
                let v: Vec<f64> = l
                    .split(',')
                    .rev()
                    .take(3)
                    .map(|x| x.parse().unwrap())
                    .collect();
                [v[2], v[1], v[0]]
            })
            .collect()
    };
    let rust = run("rust");
    let cov = read(&rust);
    // The gauge (user1's first node) is held fixed; every other node is uncertain, and more so later on.
    assert_eq!(cov[0], [0.0; 3]);
    for c in &cov[1..] {
        assert!(
            c[0] > 0.0 && c[2] > 0.0 && c[0] * c[2] > c[1] * c[1],
            "{c:?}"
        );
    }
    assert!(cov[cov.len() - 1][0] + cov[cov.len() - 1][2] > cov[1][0] + cov[1][2]);
    let map: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rust.join("radio_map.json")).unwrap())
            .unwrap();
    let first = &map["fingerprints"][1]["cov"];
    assert_eq!(first.as_array().map(|a| a.len()), Some(3));
    let csv = std::fs::read_to_string(rust.join("radio_map.csv")).unwrap();
    assert!(csv.starts_with("user,t,x,y,bssid,rss_dbm,cov_xx,cov_xy,cov_yy\n"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(rust.join("report.json")).unwrap()).unwrap();
    assert!(report["marginals"]["median_sigma"].as_f64().unwrap() > 0.0);
    let svg = std::fs::read_to_string(rust.join("plots/user_user1.svg")).unwrap();
    assert!(svg.contains("95 % ellipses"));
    if cfg!(feature = "ceres") {
        let ceres = read(&run("ceres"));
        for (a, b) in cov.iter().zip(&ceres) {
            for k in 0..3 {
                assert!(
                    (a[k] - b[k]).abs() <= 1e-6 * (1e-9 + b[0].abs() + b[2].abs()),
                    "{a:?} {b:?}"
                );
            }
        }
    }
    // Off by default: the paper's outputs, no covariance columns.
    let plain = dir.join("plain");
    let o = Command::new(common::rfslam_bin())
        .arg("run")
        .arg(&data)
        .args(["--motion", "tango", "--backend", "rust", "--out"])
        .arg(&plain)
        .output()
        .unwrap();
    assert!(o.status.success());
    let text = std::fs::read_to_string(plain.join("trajectories/user1.csv")).unwrap();
    assert!(text.lines().next().unwrap().ends_with(",truth_x,truth_y"));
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
