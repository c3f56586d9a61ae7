//! `rfslam solver-demo`: a self-contained run on data rfslam generates itself. A robot-style Manhattan walk with
//! loop closures (the M3500 family) is solved by every backend in this build; the result is compared with
//! the ground truth and drawn.
use crate::commands::solve_report::SolveReport;
use crate::error::{Error, Result};
use crate::io::output::write_dir_atomically;
use crate::plot::{Segments, Series, TrajectoryPlot};
use rfslam_graph::optimizers::{self, SolverOptions};
use rfslam_graph::synth::GridWorld;
use rfslam_graph::variables::Pose2;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One backend's line of the demo table.
#[derive(Clone, Debug)]
pub struct DemoRow {
    /// The backend's name.
    pub backend: String,
    /// `sum e^T Omega e` at the odometry's poses.
    pub initial_chi2: f64,
    /// `sum e^T Omega e` at the solution.
    pub final_chi2: f64,
    /// Minimiser iterations.
    pub iterations: usize,
    /// The solve's time, s.
    pub solve_seconds: f64,
    /// Position RMSE against the ground truth, metres.
    pub rmse: f64,
}

/// What the solver demo did.
#[derive(Clone, Debug)]
pub struct DemoResult {
    /// The folder it wrote into.
    pub out: PathBuf,
    /// Position RMSE of the odometry (the initial guess) against the ground truth, m.
    pub odometry_rmse: f64,
    /// A line per backend.
    pub rows: Vec<DemoRow>,
    /// The table as markdown (also written as `summary.md`).
    pub table: String,
}

fn rmse(a: &[Pose2], b: &[Pose2]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (p.x - q.x).powi(2) + (p.y - q.y).powi(2))
        .sum();
    (s / a.len().max(1) as f64).sqrt()
}

fn xy(p: &[Pose2]) -> Vec<[f64; 2]> {
    p.iter().map(|p| [p.x, p.y]).collect()
}

/// Runs the demo into `out` with `poses` poses.
pub fn run(out: &Path, poses: usize, seed: u64) -> Result<DemoResult> {
    let world = GridWorld {
        poses,
        seed,
        ..Default::default()
    };
    let generated = world.generate();
    let graph = &generated.graph;
    let odometry = graph.poses();
    let odometry_rmse = rmse(&odometry, &generated.truth);
    let options = SolverOptions {
        max_iterations: 200,
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut solutions = Vec::new();
    for name in rfslam_graph::backends::available() {
        let backend = rfslam_graph::backends::by_name(name)?;
        let sol = optimizers::solve(graph, backend.as_ref(), &options)?;
        rows.push(DemoRow {
            backend: name.into(),
            initial_chi2: sol.summary.initial_chi2,
            final_chi2: sol.summary.final_chi2,
            iterations: sol.summary.iterations,
            solve_seconds: sol.summary.timings.solve_seconds,
            rmse: rmse(&sol.poses, &generated.truth),
        });
        solutions.push((name, sol));
    }
    let mut table = format!(
        "rfslam demo: Manhattan walk of {} poses, {} edges ({} loop closures), seed {}\n\n",
        graph.vertices().len(),
        graph.edges().len(),
        graph.edges().len() + 1 - graph.vertices().len(),
        seed
    );
    table += "| estimate | initial chi2 | final chi2 | iterations | solve time (s) | position RMSE (m) |\n";
    table += "|---|---|---|---|---|---|\n";
    let _ = writeln!(table, "| odometry | | | | | {odometry_rmse:.3} |");
    for r in &rows {
        let _ = writeln!(
            table,
            "| {} | {:.1} | {:.4} | {} | {:.4} | {:.3} |",
            r.backend, r.initial_chi2, r.final_chi2, r.iterations, r.solve_seconds, r.rmse
        );
    }
    write_dir_atomically(out, |dir| {
        rfslam_graph::io::write_g2o(graph, &dir.join("input.g2o"))?;
        let mut plot =
            TrajectoryPlot::new(&format!("rfslam demo: {} poses", graph.vertices().len()));
        plot.series
            .push(Series::new("ground truth", "#222222", xy(&generated.truth)));
        plot.series
            .push(Series::new("odometry (initial guess)", "#d62728", xy(&odometry)).dashed());
        let colors = ["#1f77b4", "#2ca02c"];
        for (k, (name, sol)) in solutions.iter().enumerate() {
            let mut g = graph.clone();
            g.set_poses(&sol.poses);
            rfslam_graph::io::write_g2o(&g, &dir.join(format!("optimised_{name}.g2o")))?;
            let report = SolveReport::new(
                &dir.join("input.g2o"),
                sol.summary.clone(),
                0.0,
                sol.summary.timings.total_seconds,
            );
            let json = serde_json::to_string_pretty(&report).expect("report serialises");
            let path = dir.join(format!("report_{name}.json"));
            std::fs::write(&path, json).map_err(|e| Error::io(&path, e))?;
            let mut series = Series::new(
                &format!("estimate ({name} backend)"),
                colors[k % 2],
                xy(&sol.poses),
            );
            if k > 0 {
                // Backends agree: draw later ones dashed so the first stays visible underneath.
                series = series.dashed();
            }
            plot.series.push(series);
        }
        let loops: Vec<([f64; 2], [f64; 2])> = graph
            .edges()
            .iter()
            .filter(|e| e.kind == rfslam_graph::graph::EdgeKind::Loop)
            .filter_map(|e| {
                let (a, b) = (generated.truth[e.from?], generated.truth[e.to]);
                Some(([a.x, a.y], [b.x, b.y]))
            })
            .take(2000)
            .collect();
        plot.segments.push(Segments::new(
            "loop closures (on ground truth)",
            "#9467bd",
            loops,
        ));
        let path = dir.join("trajectories.svg");
        std::fs::write(&path, plot.render()).map_err(|e| Error::io(&path, e))?;
        let path = dir.join("summary.md");
        std::fs::write(&path, &table).map_err(|e| Error::io(&path, e))
    })?;
    Ok(DemoResult {
        out: out.to_path_buf(),
        odometry_rmse,
        rows,
        table,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_writes_everything_and_beats_odometry() {
        let out = std::env::temp_dir().join(format!("rfslam-demo-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        let r = run(&out, 1000, 3).unwrap();
        for f in [
            "input.g2o",
            "optimised_rust.g2o",
            "report_rust.json",
            "trajectories.svg",
            "summary.md",
        ] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        eprintln!("{}", r.table);
        for row in &r.rows {
            assert!(
                row.rmse < 0.25 * r.odometry_rmse,
                "{}: {} vs odometry {}",
                row.backend,
                row.rmse,
                r.odometry_rmse
            );
        }
        // A second run into the same folder is refused: nothing is overwritten.
        assert!(run(&out, 50, 3)
            .unwrap_err()
            .to_string()
            .contains("not empty"));
        std::fs::remove_dir_all(&out).unwrap();
    }
}
