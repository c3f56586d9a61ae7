//! `rfslam solve` reads 3-D g2o files as it reads 2-D ones: the same summary, `--report-json`,
//! `--robust` and `--out` (and a clear error for the 2-D-only outputs).
mod common;

use std::path::Path;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn solves_a_3d_graph_and_writes_it_back() {
    let Some(dir) = common::shared_or_skip("posegraph3d", "solve3d") else {
        return;
    };
    let out = common::scratch("solve3d");
    let file = dir.join("smallGrid3D.g2o");
    let (solved, report) = (out.join("solved.g2o"), out.join("report.json"));
    let o = common::rfslam_ok(&[
        "solve",
        file.to_str().unwrap(),
        "--out",
        solved.to_str().unwrap(),
        "--report-json",
        report.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("Final chi2") && stdout.contains("CONVERGENCE"),
        "{stdout}"
    );
    assert!(
        stdout.contains("chordal"),
        "the initial guess is named: {stdout}"
    );
    let r = json(&report);
    let chi2 = r["final_chi2"].as_f64().unwrap();
    // g2o's optimum (../shared/data/README.md).
    assert!((chi2 - 458.153791).abs() / 458.153791 < 1e-5, "{chi2}");
    // The written graph is at the optimum: solving it again starts there.
    let again = out.join("again.json");
    common::rfslam_ok(&[
        "solve",
        solved.to_str().unwrap(),
        "-q",
        "--report-json",
        again.to_str().unwrap(),
    ]);
    let initial = json(&again)["initial_chi2"].as_f64().unwrap();
    assert!((initial - chi2).abs() / chi2 < 1e-12, "{initial} vs {chi2}");
    // A robust loss applies to the 3-D loops.
    let robust = out.join("robust.json");
    common::rfslam_ok(&[
        "solve",
        file.to_str().unwrap(),
        "-q",
        "--robust",
        "loop=cauchy:1",
        "--report-json",
        robust.to_str().unwrap(),
    ]);
    let r = json(&robust);
    let s = &r["summary"];
    assert!(s["robust"].to_string().contains("cauchy"), "{s}");
    assert_eq!(s["edge_weights"].as_array().map(Vec::len), Some(297), "{s}");
}

#[test]
fn two_d_only_outputs_and_bad_lines_are_clear_errors() {
    let out = common::scratch("solve3d_errors");
    let file = out.join("g.g2o");
    let info = "1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1";
    std::fs::write(
        &file,
        format!("VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\nEDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 {info}\n"),
    )
    .unwrap();
    let run = |args: &[&str]| {
        std::process::Command::new(common::rfslam_bin())
            .args(args)
            .output()
            .unwrap()
    };
    let o = run(&["solve", file.to_str().unwrap(), "--marginals", "m.csv"]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--marginals is for 2-D graphs"), "{err}");
    std::fs::write(
        &file,
        "VERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nEDGE_SE3:QUAT 0 1 1 0 0\n",
    )
    .unwrap();
    let o = run(&["solve", file.to_str().unwrap()]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("g.g2o") && err.contains(":2") && err.contains("needs 30 values"),
        "{err}"
    );
}
