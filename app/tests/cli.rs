//! `rfslam solve` end to end: outputs, the JSON report, and a clear error (file, line, reason) for every
//! kind of bad input, never a panic.
mod common;

use std::path::Path;
use std::process::{Command, Output};

fn solve(args: &[&str]) -> Output {
    Command::new(common::rfslam_bin())
        .arg("solve")
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write(dir: &Path, name: &str, text: &[u8]) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

const TRIANGLE: &str = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1.1 0 0\nVERTEX_SE2 2 1 1.2 1.5\n\
EDGE_SE2 0 1 1 0 0 100 0 0 100 0 1000\nEDGE_SE2 1 2 0 1 1.5707963 100 0 0 100 0 1000\n\
EDGE_SE2 2 0 -1 1 1.5707963 10 0 0 10 0 100\n";

#[test]
fn solves_writes_graph_and_report() {
    let dir = common::scratch("cli_solve");
    let input = write(&dir, "tri.g2o", TRIANGLE.as_bytes());
    let backends: &[&str] = if cfg!(feature = "ceres") {
        &["rust", "ceres"]
    } else {
        &["rust"]
    };
    for backend in backends {
        let out = dir.join(format!("{backend}.g2o"));
        let report = dir.join(format!("{backend}.json"));
        let cov = dir.join(format!("{backend}_cov.csv"));
        let o = solve(&[
            &input,
            "--backend",
            backend,
            "--out",
            out.to_str().unwrap(),
            "--report-json",
            report.to_str().unwrap(),
            "--marginals",
            cov.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let text = String::from_utf8_lossy(&o.stdout);
        assert!(
            text.contains("Final chi2") && text.contains("Termination:"),
            "{text}"
        );
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
        for key in [
            "backend",
            "vertices",
            "edges",
            "initial_chi2",
            "final_chi2",
            "iterations",
            "termination",
            "solve_seconds",
            "total_seconds",
        ] {
            assert!(!v[key].is_null(), "report lacks {key}: {v}");
        }
        assert_eq!(v["backend"], *backend);
        assert_eq!(v["vertices"], 3);
        assert_eq!(v["termination"], "CONVERGENCE");
        // The written graph holds the optimum: its chi2 is the reported final chi2, and it keeps the gauge.
        let back = rfslam_graph::io::read_graph(&out).unwrap().graph;
        let final_chi2 = v["final_chi2"].as_f64().unwrap();
        assert!((back.chi2() - final_chi2).abs() <= 1e-12 * final_chi2.max(1.0));
        assert!(final_chi2 < v["initial_chi2"].as_f64().unwrap());
        assert!(back.vertices()[0].fixed);
        // One row per vertex: the gauge empty, the others a positive variance on the diagonal.
        let text = std::fs::read_to_string(&cov).unwrap();
        let rows: Vec<&str> = text.lines().collect();
        assert_eq!(rows[0], "id,xx,xy,xt,yy,yt,tt");
        assert_eq!(rows[1], "0,,,,,,");
        for r in &rows[2..] {
            let v: Vec<f64> = r.split(',').map(|x| x.parse().unwrap()).collect();
            assert!(v[1] > 0.0 && v[4] > 0.0 && v[6] > 0.0, "{r}");
        }
        assert_eq!(rows.len(), 4);
    }
    // The input is never overwritten.
    let o = solve(&[&input, "--backend", "rust", "--out", &input]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("refusing to overwrite the input"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&input).unwrap(), TRIANGLE);
}

#[test]
fn reads_toro() {
    let dir = common::scratch("cli_toro");
    let input = write(
        &dir,
        "tri.graph",
        b"VERTEX2 0 0 0 0\nVERTEX2 1 1.1 0 0\nEDGE2 0 1 1 0 0 100 0 100 1000 0 0\n",
    );
    let report = dir.join("r.json");
    let o = solve(&[
        &input,
        "--backend",
        "rust",
        "--report-json",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert!(v["final_chi2"].as_f64().unwrap() < 1e-12);
}

#[test]
fn warns_about_disconnected_graphs_and_solves_them() {
    let dir = common::scratch("cli_components");
    let input = write(
        &dir,
        "two.g2o",
        b"VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 7 5 5 0\nVERTEX_SE2 8 6.5 5 0\n\
EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 7 8 1 0 0 1 0 0 1 0 1\n",
    );
    let o = solve(&[&input, "--backend", "rust"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("2 connected components") && e.contains("from vertex 7 (2 vertices)"),
        "{e}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("held fixed vertex 0, 7"));
}

#[test]
fn bad_input_gets_file_line_and_reason() {
    let dir = common::scratch("cli_bad");
    let v2 = "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\n";
    let cases: Vec<(&str, String, usize, &str)> = vec![
        (
            "columns.g2o",
            format!("{v2}EDGE_SE2 0 1 1 0 0 1 0 0 1 0\n"),
            3,
            "needs 11 values",
        ),
        (
            "number.g2o",
            format!("{v2}EDGE_SE2 0 1 1 zero 0 1 0 0 1 0 1\n"),
            3,
            "is not a number",
        ),
        (
            "nan.g2o",
            format!("{v2}EDGE_SE2 0 1 1 0 nan 1 0 0 1 0 1\n"),
            3,
            "NaN and infinity",
        ),
        (
            "inf.g2o",
            "VERTEX_SE2 0 0 -inf 0\n".into(),
            1,
            "NaN and infinity",
        ),
        (
            "huge.g2o",
            format!("{v2}EDGE_SE2 0 1 1e308 0 0 1 0 0 1 0 1\n"),
            3,
            "field 4 is 1e308, beyond +-1e15",
        ),
        (
            "spd.g2o",
            format!("{v2}EDGE_SE2 0 1 1 0 0 1 2 0 1 0 1\n"),
            3,
            "not positive definite",
        ),
        (
            "unknown.g2o",
            format!("{v2}EDGE_SE2 0 5 1 0 0 1 0 0 1 0 1\n"),
            3,
            "unknown vertex id 5",
        ),
        (
            "dup.g2o",
            format!("{v2}VERTEX_SE2 1 2 0 0\n"),
            3,
            "duplicate vertex id 1",
        ),
        (
            "toro.graph",
            "VERTEX2 0 0 0 0\nVERTEX2 1 1 0 0\nEDGE2 0 1 1 0 0 1 0 1 -1 0 0\n".into(),
            3,
            "not positive definite",
        ),
        ("empty.g2o", String::new(), 1, "empty file"),
        (
            "record.g2o",
            "VERTEX_SE3:EULER 0 0 0 0 0 0 0\n".into(),
            1,
            "unsupported record",
        ),
    ];
    for (name, text, line, reason) in cases {
        let path = write(&dir, name, text.as_bytes());
        let o = solve(&[&path, "--backend", "rust"]);
        let e = stderr(&o);
        assert!(!o.status.success(), "{name} was accepted");
        assert!(e.contains(&format!("{path}:{line}: ")), "{name}: {e}");
        assert!(e.contains(reason), "{name}: {e}");
        assert!(!e.contains("panicked"), "{name}: {e}");
    }
    // Not text at all.
    let path = write(&dir, "binary.g2o", &[0x56, 0x45, 0xff, 0xfe, 0x00, 0x0a]);
    let e = stderr(&solve(&[&path]));
    assert!(e.contains("binary.g2o:1: ") && e.contains("UTF-8"), "{e}");
    // A file that is not there.
    let e = stderr(&solve(&[dir.join("missing.g2o").to_str().unwrap()]));
    assert!(
        e.contains("missing.g2o") && e.contains("No such file"),
        "{e}"
    );
    // Bad options.
    let good = write(&dir, "good.g2o", TRIANGLE.as_bytes());
    let e = stderr(&solve(&[&good, "--backend", "magic"]));
    assert!(
        e.contains("invalid value 'magic' for '--backend") && e.contains("possible values: "),
        "{e}"
    );
    let e = stderr(&solve(&[&good, "--threads", "0"]));
    assert!(e.contains("threads must be"), "{e}");
    let e = stderr(&solve(&[&good, "--robust", "odometry=tukey:1"]));
    assert!(e.contains("unknown robust loss"), "{e}");
    // A group no edge is in would set no loss.
    let e = stderr(&solve(&[&good, "--robust", "LOOP=cauchy:1"]));
    assert!(
        e.contains("--robust LOOP=...: no edge of") && e.contains("its groups: odometry, loop"),
        "{e}"
    );
    let e = stderr(&solve(&[
        &good,
        "--backend",
        "rust",
        "--linear-solver",
        "dense_qr",
    ]));
    assert!(e.contains("rust backend supports"), "{e}");
}

/// With no flags, `rfslam solve` reaches MITb's optimum (it needs 373 Levenberg–Marquardt iterations
/// from the file's odometry, past Ceres's 50), and the summary says which minimiser and initial guess
/// ran and why it stopped. A minimiser the backend lacks, or an unknown one, is an error naming why.
#[test]
fn solve_converges_from_the_defaults_and_says_how() {
    let Some(dir) = common::shared_or_skip("posegraph", "solve_converges_from_the_defaults") else {
        return;
    };
    let mitb = dir.join("MITb.g2o");
    let o = solve(&[mitb.to_str().unwrap(), "--backend", "rust"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    for want in [
        "TRUST_REGION (DOGLEG, TRADITIONAL)",
        "lago (asked: auto)",
        "CONVERGENCE",
    ] {
        assert!(text.contains(want), "{want} missing from:\n{text}");
    }
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    let tri = write(
        &common::scratch("cli_minimizer"),
        "tri.g2o",
        TRIANGLE.as_bytes(),
    );
    let o = solve(&[&tri, "--minimizer", "newton"]);
    assert!(
        !o.status.success() && stderr(&o).contains("--minimizer"),
        "{}",
        stderr(&o)
    );
    if cfg!(feature = "ceres") {
        let o = solve(&[&tri, "--backend", "ceres", "--minimizer", "gn"]);
        assert!(
            !o.status.success() && stderr(&o).contains("dogleg"),
            "{}",
            stderr(&o)
        );
    }
    let o = solve(&[
        &tri,
        "--backend",
        "rust",
        "--minimizer",
        "gn",
        "--init",
        "odometry",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("GAUSS_NEWTON"));
}
