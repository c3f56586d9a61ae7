//! The C++ header is usable without Rust: compile the example against Debian's Ceres, run it on a
//! generated graph, and check it reaches the same optimum as rfslam's Ceres backend; and the
//! walkable-area residual (`walkable_area.h`) pulls a drifting walk back into its corridor.
#![cfg(feature = "ceres")]
mod common;

use rfslam_graph::optimizers::{self, InitialGuess, Minimizer, SolverOptions};
use rfslam_graph::synth::GridWorld;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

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

/// The g2o example, compiled once for the tests that run it.
fn example() -> &'static Path {
    static EXE: OnceLock<PathBuf> = OnceLock::new();
    EXE.get_or_init(|| compile("pose_graph_example", &common::scratch("cpp_example")))
}

#[test]
fn cpp_example_compiles_runs_and_matches_the_bridge() {
    let exe = example();
    let dir = exe.parent().unwrap();
    let (stdout, ours) = run_on_grid(exe, dir, 11, 0.6);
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

/// A corridor 20 m by 2 m as rfslam writes a walkable-area distance field (0.25 m cells, 1 m around).
fn corridor_field() -> String {
    let (ox, oy, c, nx, ny) = (-1.0, -1.0, 0.25, 88, 16);
    let mut out = format!("# a corridor\nrfslam-walkable-distance 1\n{ox} {oy} {c} {nx} {ny}\n");
    for j in 0..ny {
        let y = oy + (j as f64 + 0.5) * c;
        let row: Vec<String> = (0..nx)
            .map(|i| {
                let x = ox + (i as f64 + 0.5) * c;
                let inside = (0.0..=20.0).contains(&x) && (0.0..=2.0).contains(&y);
                let (qx, qy) = (x.clamp(0.125, 19.875), y.clamp(0.125, 1.875));
                let d = if inside { 0.0 } else { (x - qx).hypot(y - qy) };
                format!("{d:.2}")
            })
            .collect();
        out.push_str(&row.join(" "));
        out.push('\n');
    }
    out
}

#[test]
fn the_walkable_area_residual_pulls_a_drifting_walk_into_its_corridor() {
    let exe = example();
    let dir = common::scratch("cpp_walkable");
    let field = dir.join("walkable_distance.txt");
    std::fs::write(&field, corridor_field()).unwrap();
    // A walk along the corridor whose odometry drifts 0.15 m up per metre; its edges agree with the
    // drift, so only the residual can bring it back.
    let step = 0.99f64.hypot(0.15);
    let heading = 0.15f64.atan2(0.99);
    let mut g2o = String::new();
    for k in 0..20 {
        let (x, y) = (0.99 * k as f64, 1.0 + 0.15 * k as f64);
        g2o += &format!("VERTEX_SE2 {k} {x} {y} {heading}\n");
    }
    for k in 0..19 {
        g2o += &format!("EDGE_SE2 {k} {} {step} 0 0 10 0 0 10 0 100\n", k + 1);
    }
    let graph = dir.join("drift.g2o");
    std::fs::write(&graph, g2o).unwrap();
    let run = Command::new(exe)
        .arg(&graph)
        .arg(&field)
        .arg("0.05")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        run.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // Measured: 7 of 20 vertices inside before, 18 after (the first is held, heading and all).
    assert_eq!(value(&stdout, "inside_before "), 0.35, "{stdout}");
    assert!(value(&stdout, "inside_after ") >= 0.9, "{stdout}");
    // A field with a short row is an error naming the file and line.
    let mut lines: Vec<String> = corridor_field().lines().map(String::from).collect();
    let short = lines[3].rsplit_once(' ').unwrap().0.to_string();
    lines[3] = short;
    std::fs::write(&field, lines.join("\n")).unwrap();
    let run = Command::new(exe).arg(&graph).arg(&field).output().unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success(), "{stderr}");
    assert!(
        stderr.contains("walkable_distance.txt:4: row 0 needs 88 distances"),
        "{stderr}"
    );
}
