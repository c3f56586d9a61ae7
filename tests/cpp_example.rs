//! The C++ header is usable without Rust: compile the example against Debian's Ceres, run it on a
//! generated graph, and check it reaches the same optimum as rfslam's Ceres backend.
#![cfg(feature = "ceres")]
mod common;

use rfslam_graph::optimizers::{self, InitialGuess, Minimizer, SolverOptions};
use rfslam_graph::synth::GridWorld;
use std::process::Command;

fn compile(name: &str, dir: &std::path::Path) -> std::path::PathBuf {
    common::compile_cpp_example(name, dir)
}

/// The value after `key` on a line of `stdout`.
fn value(stdout: &str, key: &str) -> f64 {
    stdout
        .lines()
        .find_map(|l| l.strip_prefix(key)?.trim().parse().ok())
        .unwrap_or_else(|| panic!("no {key} in:\n{stdout}"))
}

/// Runs a compiled program on a generated grid graph; returns its output and our Ceres solution.
fn run_on_grid(
    exe: &std::path::Path,
    dir: &std::path::Path,
    seed: u64,
    correlation: f64,
) -> (String, rfslam_graph::Solution) {
    let g = GridWorld {
        poses: 300,
        seed,
        correlation,
        ..Default::default()
    }
    .generate()
    .graph;
    let file = dir.join("grid.g2o");
    rfslam_graph::io::write_g2o(&g, &file).unwrap();
    let run = Command::new(exe).arg(&file).output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        run.status.success(),
        "{} failed:\n{stdout}\n{}",
        exe.display(),
        String::from_utf8_lossy(&run.stderr)
    );
    // The C++ programs run Ceres's own choices: Levenberg–Marquardt from the given poses.
    let as_ceres = SolverOptions {
        minimizer: Minimizer::LevenbergMarquardt,
        init: InitialGuess::Odometry,
        ..Default::default()
    };
    let ours = optimizers::solve(&g, &rfslam_graph::ceres::CeresBackend, &as_ceres).unwrap();
    (stdout, ours)
}

#[test]
fn scalar_block_baseline_reaches_the_same_optimum() {
    let dir = common::scratch("cpp_baseline");
    let exe = compile("scalar_blocks_baseline", &dir);
    let (stdout, ours) = run_on_grid(&exe, &dir, 12, 0.5);
    let rel =
        (value(&stdout, "final_chi2 ") - ours.summary.final_chi2).abs() / ours.summary.final_chi2;
    assert!(
        rel < 1e-6,
        "baseline {stdout} vs ours {}",
        ours.summary.final_chi2
    );
}

#[test]
fn cpp_example_compiles_runs_and_matches_the_bridge() {
    let dir = common::scratch("cpp_example");
    let exe = compile("pose_graph_example", &dir);
    let (stdout, ours) = run_on_grid(&exe, &dir, 11, 0.6);
    let value = |key: &str| value(&stdout, key);
    assert!(
        (value("initial_chi2 ") - ours.summary.initial_chi2).abs()
            <= 1e-9 * ours.summary.initial_chi2
    );
    assert!(
        (value("final_chi2 ") - ours.summary.final_chi2).abs() <= 1e-9 * ours.summary.final_chi2
    );
    assert_eq!(value("iterations ") as usize, ours.summary.iterations);
}
