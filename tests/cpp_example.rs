//! The C++ header is usable without Rust: compile the example against Debian's Ceres, run it on a
//! generated graph, and check it reaches the same optimum as rfslam's Ceres backend.
#![cfg(feature = "ceres")]
mod common;

use rfslam::optimizers::{self, SolverOptions};
use rfslam::synth::GridWorld;
use std::process::Command;

#[test]
fn cpp_example_compiles_runs_and_matches_the_bridge() {
    let dir = common::scratch("cpp_example");
    let root = env!("CARGO_MANIFEST_DIR");
    let exe = dir.join("pose_graph_example");
    let cxx = std::env::var("CXX").unwrap_or_else(|_| "c++".into());
    let out = Command::new(&cxx)
        .args(["-std=c++17", "-O2", "-I"])
        .arg(format!("{root}/cpp"))
        .args(["-I", "/usr/include/eigen3"])
        .arg(format!("{root}/cpp/examples/pose_graph_example.cc"))
        .args(["-lceres", "-lglog", "-o"])
        .arg(&exe)
        .output()
        .expect("a C++ compiler is installed");
    assert!(
        out.status.success(),
        "compiling the example failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let g = GridWorld {
        poses: 300,
        seed: 11,
        correlation: 0.6,
        ..Default::default()
    }
    .generate()
    .graph;
    let file = dir.join("grid.g2o");
    rfslam::io::write_g2o(&g, &file).unwrap();
    let run = Command::new(&exe).arg(&file).output().unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(
        run.status.success(),
        "example failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let value = |key: &str| -> f64 {
        stdout
            .lines()
            .find_map(|l| l.strip_prefix(key)?.trim().parse().ok())
            .unwrap_or_else(|| panic!("no {key} in:\n{stdout}"))
    };
    let ours =
        optimizers::solve(&g, &rfslam::ceres::CeresBackend, &SolverOptions::default()).unwrap();
    assert!(
        (value("initial_chi2 ") - ours.summary.initial_chi2).abs()
            <= 1e-9 * ours.summary.initial_chi2
    );
    assert!(
        (value("final_chi2 ") - ours.summary.final_chi2).abs() <= 1e-9 * ours.summary.final_chi2
    );
    assert_eq!(value("iterations ") as usize, ours.summary.iterations);
}
