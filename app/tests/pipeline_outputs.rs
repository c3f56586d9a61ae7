//! What a run writes (every output, never over the user's files), what a batch writes, `rfslam eval` on a
//! run folder, and the marginal covariances beside the estimate.
mod common;

use std::process::Command;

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
    // A trajectory out of time order, or with no rows, is an error naming its file, not a user left out.
    let bent = dir.join("bent");
    common::copy_dir(&out, &bent);
    let user1 = bent.join("trajectories").join("user1.csv");
    let text = std::fs::read_to_string(&user1).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[1..].reverse();
    for (rows, expect) in [
        (lines.join("\n"), "user1.csv:3: t "),
        (lines[0].to_string(), "user1.csv:1: a header and no rows"),
    ] {
        std::fs::write(&user1, rows + "\n").unwrap();
        let o = Command::new(common::rfslam_bin())
            .arg("eval")
            .arg(&data)
            .arg("--estimate")
            .arg(&bent)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(expect), "{err}");
    }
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
    let eval_output = |flag: Option<&str>| {
        Command::new(common::rfslam_bin())
            .arg("eval")
            .arg(&data)
            .arg("--estimate")
            .arg(&out)
            .args(flag)
            .output()
            .unwrap()
    };
    let eval = |flag: Option<&str>| {
        let o = eval_output(flag);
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
    // A user's trajectory removed is named; a value beyond any floor is an error with its line.
    let traj = out.join("trajectories");
    let mut files: Vec<_> = std::fs::read_dir(&traj)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    std::fs::remove_file(&files[0]).unwrap();
    let (_, note) = eval(None);
    assert!(
        note.contains("1 user(s) with ground truth have no trajectory"),
        "{note}"
    );
    let text = std::fs::read_to_string(&files[1]).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut cells: Vec<&str> = lines[2].split(',').collect();
    cells[1] = "1e308";
    lines[2] = cells.join(",");
    std::fs::write(&files[1], lines.join("\n") + "\n").unwrap();
    let o = eval_output(None);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains(":3: x: 1e308 is beyond 1e6 m"),
        "{e}"
    );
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
