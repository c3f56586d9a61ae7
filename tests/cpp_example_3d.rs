//! The 3D C++ header without Rust: compile the examples against Debian's Ceres, solve the shared 3D
//! g2o benchmarks to g2o's optimum, and show planar WiFi loops correcting a drifting 3D trajectory.
#![cfg(feature = "ceres")]
mod common;

use rfslam_graph::optimizers::{self, InitialGuess, Minimizer, SolverOptions};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/posegraph3d");

fn compile(name: &str, dir: &std::path::Path) -> std::path::PathBuf {
    common::compile_cpp_example(name, dir)
}

/// The g2o example, compiled once for the tests that run it.
fn g2o_example() -> &'static Path {
    static EXE: OnceLock<PathBuf> = OnceLock::new();
    EXE.get_or_init(|| compile("pose_graph_3d_example", &common::scratch("cpp_example_3d")))
}

/// The value after `key` on a line of `stdout` (a trailing unit such as ` m` is ignored).
fn value(stdout: &str, key: &str) -> f64 {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix(key)?.split_whitespace().next()?.parse().ok())
        .unwrap_or_else(|| panic!("no {key} in:\n{stdout}"))
}

/// Runs `exe` on `args`; panics with its output unless it succeeds.
fn run_ok(exe: &Path, args: &[&Path]) -> String {
    let run = Command::new(exe).args(args).output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        run.status.success(),
        "{} failed:\n{stdout}\n{}",
        exe.display(),
        String::from_utf8_lossy(&run.stderr)
    );
    stdout
}

#[test]
fn g2o_3d_example_reaches_the_reference_optima() {
    let dir = Path::new(DATA);
    if !dir.is_dir() {
        println!("SKIPPED: ../shared/data/posegraph3d not found");
        return;
    }
    // (file, expected final chi2). g2o's optima from ../shared/data/README.md, except tinyGrid3D:
    // Ceres's LM from the file's vertices reaches a lower local minimum there (29.8420225; g2o's
    // 32.138968 is another one, which Ceres's DOGLEG reaches), so it must not exceed g2o's either.
    let cases = [
        ("tinyGrid3D", 29.8420225),
        ("smallGrid3D", 458.153791),
        ("parking-garage", 1.238684),
    ];
    for (name, expected) in cases {
        let stdout = run_ok(g2o_example(), &[&dir.join(format!("{name}.g2o"))]);
        let chi2 = value(&stdout, "Final chi2:");
        let rel = (chi2 - expected).abs() / expected;
        assert!(
            rel < 1e-5,
            "{name}: final chi2 {chi2} vs {expected}:\n{stdout}"
        );
        assert!(value(&stdout, "Initial chi2:") > chi2, "{name}:\n{stdout}");
        assert!(name != "tinyGrid3D" || chi2 < 32.138968, "{stdout}");
        // The same chi2 as rfslam's own solve run as the example runs Ceres (LM from the file's poses).
        let graph = rfslam_graph::io::read_graph3(&dir.join(format!("{name}.g2o")))
            .unwrap()
            .graph;
        let as_example = SolverOptions {
            minimizer: Minimizer::LevenbergMarquardt,
            init: InitialGuess::Odometry,
            function_tolerance: 1e-12,
            max_iterations: 200,
            ..Default::default()
        };
        let ours = optimizers::solve3(&graph, &rfslam_graph::ceres::CeresBackend, &as_example)
            .unwrap()
            .summary
            .final_chi2;
        assert!(
            (ours - chi2).abs() / chi2 < 1e-6,
            "{name}: rfslam {ours} vs the example's {chi2}"
        );
    }
}

#[test]
fn g2o_3d_example_names_the_line_of_a_malformed_edge() {
    let dir = common::scratch("cpp_example_3d_bad");
    let file = dir.join("bad.g2o");
    let info = "1 0 0 0 0 0 1 0 0 0 0 1 0 0 0 1 0 0 1 0 1";
    let text = format!(
        "# two poses\nVERTEX_SE3:QUAT 0 0 0 0 0 0 0 1\nVERTEX_SE3:QUAT 1 1 0 0 0 0 0 1\n\
         EDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 {info}\nEDGE_SE3:QUAT 0 1 1 0 0 0 0 0 1 1 0 0\n"
    );
    std::fs::write(&file, text).unwrap();
    let run = Command::new(g2o_example()).arg(&file).output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert_eq!(run.status.code(), Some(1), "stderr:\n{stderr}");
    let want = format!("{}:5:", file.display());
    assert!(
        stderr.lines().any(|l| l.starts_with(&want)),
        "no line starting {want} in:\n{stderr}"
    );
}

#[test]
fn planar_wifi_loops_correct_a_drifting_3d_trajectory() {
    let dir = common::scratch("cpp_planar_loops_3d");
    let stdout = run_ok(&compile("planar_loops_3d", &dir), &[]);
    let value = |key: &str| value(&stdout, key);
    let (gap0, gap1) = (value("Loop gap before:"), value("Loop gap after:"));
    let (rmse0, rmse1) = (value("Planar RMSE before:"), value("Planar RMSE after:"));
    // Measured: gap 11.220 -> 3.424 m, RMSE 13.539 -> 5.586 m (deterministic; margins for libm).
    assert!(gap0 > 10.0, "the drift is visible before:\n{stdout}");
    assert!(gap1 < 4.0 && gap1 < 0.35 * gap0, "{stdout}");
    assert!(rmse1 < 6.5 && rmse1 < 0.5 * rmse0, "{stdout}");
}
