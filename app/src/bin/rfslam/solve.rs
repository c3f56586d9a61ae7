//! `rfslam solve` and `rfslam compare`: pose graphs from files, on any backend.
use clap::Args;
use rfslam::commands::solve_report::SolveReport;
use rfslam::error::{Error, Result};
use rfslam_graph::optimizers::{self};
use std::path::PathBuf;
use std::time::Instant;

use super::{same_file, SolverArgs};

#[derive(Args)]
pub(super) struct SolveArgs {
    /// The graph: g2o in 2-D (VERTEX_SE2/EDGE_SE2/EDGE_PRIOR_SE2/FIX) or 3-D
    /// (VERTEX_SE3:QUAT/EDGE_SE3:QUAT/EDGE_SE3_PRIOR/FIX), or TORO (VERTEX2/EDGE2).
    file: PathBuf,
    /// The edge sidecar written beside the graph (`graph_edges.csv` of `rfslam run`): every edge's group
    /// and each group's robust loss, applied before --robust.
    #[arg(long)]
    edges: Option<PathBuf>,
    #[command(flatten)]
    solver: SolverArgs,
    /// Write the optimised graph as g2o.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a JSON report (summary, timings, peak memory; with a robust loss every edge's final
    /// weight as `edge_weights`).
    #[arg(long)]
    report_json: Option<PathBuf>,
    /// Write the edge sidecar (`graph_edges.csv`'s format) with a `weight` column: every edge's final
    /// weight (below 0.1: rejected; DCS's d^2, GNC's weight).
    #[arg(long)]
    edges_out: Option<PathBuf>,
    /// Write each vertex's marginal covariance at the solution as CSV (id, then the upper triangle of
    /// its x, y, theta covariance; empty for a fixed vertex), computed by the same backend.
    #[arg(long)]
    marginals: Option<PathBuf>,
    /// Print the per-iteration table.
    #[arg(long)]
    iterations: bool,
    /// Also print the backend's own report (Ceres's FullReport()).
    #[arg(long)]
    native_report: bool,
    /// Print only warnings and errors.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Args)]
pub(super) struct CompareArgs {
    /// Graph files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Backends to compare, comma separated.
    #[arg(long, default_value = "ceres,rust", value_delimiter = ',')]
    backends: Vec<String>,
    /// Runs per file and backend; the table shows the median solve time.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Maximum iterations of each solve.
    #[arg(long, default_value_t = rfslam_graph::SolverOptions::default().max_iterations)]
    max_iterations: usize,
    /// The minimiser of each solve (as `solve --minimizer`; default: solve's).
    #[arg(long)]
    minimizer: Option<String>,
    /// The initial guess of each solve (as `solve --init`; default: solve's).
    #[arg(long)]
    init: Option<String>,
    /// Also write the table as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
}

/// A `--robust` group that no edge of the graph is in would set no loss: an error, not a silent no-op.
fn known_groups(
    policy: &rfslam_graph::robust::RobustPolicy,
    groups: &[rfslam_graph::graph::Group],
    file: &std::path::Path,
) -> Result<()> {
    let names: Vec<&str> = groups.iter().map(|g| g.name.as_str()).collect();
    match policy.unknown_groups(&names).first() {
        Some(g) => Err(Error::Options(format!(
            "--robust {g}=...: no edge of {} is in a group or of a kind called {g:?} (its groups: {}; kinds: {})",
            file.display(),
            names.join(", "),
            (rfslam_graph::graph::EdgeKind::ALL.iter())
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", ")
        ))),
        None => Ok(()),
    }
}

pub(super) fn run_solve(a: SolveArgs) -> Result<()> {
    let start = Instant::now();
    let mut options = a.solver.options()?;
    let backend = rfslam_graph::backends::by_name(&a.solver.backend)?;
    for out in [&a.out, &a.report_json, &a.edges_out].into_iter().flatten() {
        if same_file(out, &a.file) {
            return Err(Error::Invalid(format!(
                "refusing to overwrite the input {}",
                a.file.display()
            )));
        }
    }
    if rfslam_graph::io::sniff_format(&a.file)? == rfslam_graph::io::GraphFormat::G2o3 {
        return run_solve3(a, options, backend.as_ref(), start);
    }
    let mut loaded = rfslam_graph::io::read_graph(&a.file)?;
    if let Some(edges) = &a.edges {
        let mut policy = rfslam_graph::io::edges::read_edges_csv(edges, &mut loaded.graph)?;
        for r in &a.solver.robust {
            policy
                .apply_arg(r)
                .map_err(|e| Error::Options(format!("--robust {r}: {e}")))?;
        }
        options.robust = policy;
    }
    let load_seconds = start.elapsed().as_secs_f64();
    for w in &loaded.warnings {
        eprintln!("rfslam: warning: {w}");
    }
    known_groups(&options.robust, loaded.graph.groups(), &a.file)?;
    let mut sol = optimizers::solve(&loaded.graph, backend.as_ref(), &options)?;
    for w in &sol.summary.warnings {
        eprintln!("rfslam: warning: {w}");
    }
    hint_iterations(&sol.summary);
    if let Some(out) = &a.out {
        rfslam_graph::io::write_g2o(&solved(&loaded.graph, &sol), out)?;
    }
    if let Some(path) = &a.edges_out {
        rfslam_graph::io::edges::write_weighted_edges_csv(
            &loaded.graph,
            &options.robust,
            &sol.summary.edge_weights,
            path,
        )?;
    }
    let marginals_seconds = match &a.marginals {
        Some(path) => {
            let m = optimizers::marginals(&loaded.graph, &sol.poses, backend.as_ref(), &options)?;
            let rows = loaded
                .graph
                .vertices()
                .iter()
                .zip(&m.covariances)
                .map(|(v, c)| {
                    let entries = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)];
                    let cells =
                        entries.map(|ij| c.as_ref().map_or(String::new(), |c| c[ij].to_string()));
                    std::iter::once(v.id.to_string()).chain(cells).collect()
                });
            let text =
                rfslam::io::output::csv_table(&["id", "xx", "xy", "xt", "yy", "yt", "tt"], rows);
            rfslam::io::output::write_file_atomically(path, text.as_bytes())?;
            Some(m.seconds)
        }
        None => None,
    };
    sol.summary.timings.total_seconds = start.elapsed().as_secs_f64();
    print_and_report(&a, &sol.summary, load_seconds, marginals_seconds, start)
}

/// The graph at the solution, with the gauge the solve used held fixed, so solving the written graph
/// again changes nothing.
fn solved<P: rfslam_graph::Pose>(
    graph: &rfslam_graph::PoseGraph<P>,
    sol: &optimizers::Solution<P>,
) -> rfslam_graph::PoseGraph<P> {
    let mut g = graph.clone();
    g.set_poses(&sol.poses);
    for id in &sol.summary.gauge_fixed {
        g.set_fixed(*id, true)
            .expect("gauge ids are vertices of the graph");
    }
    g
}

fn hint_iterations(summary: &optimizers::SolveSummary) {
    if summary.termination == Some(optimizers::Termination::NoConvergence) {
        eprintln!("rfslam: hint: --max-iterations N allows more iterations");
    }
}

/// The summary on the terminal and the JSON report, alike in 2-D and 3-D.
fn print_and_report(
    a: &SolveArgs,
    summary: &optimizers::SolveSummary,
    load_seconds: f64,
    marginals_seconds: Option<f64>,
    start: Instant,
) -> Result<()> {
    if !a.quiet {
        if a.iterations {
            println!("{}", summary.iteration_table());
        }
        if a.native_report && !summary.native_report.is_empty() {
            println!("{}", summary.native_report);
        }
        print!("{}", summary.full_report());
        println!(
            "Load (read {}):{:>w$.6}",
            a.file.display(),
            load_seconds,
            w = 10
        );
        if let Some(t) = marginals_seconds {
            println!("Marginal covariances:{t:>w$.6}", w = 21);
        }
    }
    if let Some(path) = &a.report_json {
        let total = start.elapsed().as_secs_f64();
        let report = SolveReport::new(&a.file, summary.clone(), load_seconds, total);
        let text = serde_json::to_string_pretty(&report).expect("report serialises");
        rfslam::io::output::write_file_atomically(path, text.as_bytes())?;
    }
    Ok(())
}

/// `rfslam solve` on a 3-D graph: the same summary, `--robust`, `--out` and `--report-json`.
fn run_solve3(
    a: SolveArgs,
    options: rfslam_graph::SolverOptions,
    backend: &dyn rfslam_graph::Backend,
    start: Instant,
) -> Result<()> {
    for (given, flag) in [
        (a.edges.is_some(), "--edges"),
        (a.edges_out.is_some(), "--edges-out"),
        (a.marginals.is_some(), "--marginals"),
    ] {
        if given {
            return Err(Error::Options(format!(
                "{flag} is for 2-D graphs; {} is a 3-D graph",
                a.file.display()
            )));
        }
    }
    let loaded = rfslam_graph::io::read_graph3(&a.file)?;
    known_groups(&options.robust, loaded.graph.groups(), &a.file)?;
    let load_seconds = start.elapsed().as_secs_f64();
    for w in &loaded.warnings {
        eprintln!("rfslam: warning: {w}");
    }
    let mut sol = optimizers::solve3(&loaded.graph, backend, &options)?;
    for w in &sol.summary.warnings {
        eprintln!("rfslam: warning: {w}");
    }
    hint_iterations(&sol.summary);
    if let Some(out) = &a.out {
        rfslam_graph::io::write_g2o3(&solved(&loaded.graph, &sol), out)?;
    }
    sol.summary.timings.total_seconds = start.elapsed().as_secs_f64();
    print_and_report(&a, &sol.summary, load_seconds, None, start)
}

/// One row of `rfslam compare`.
struct Row {
    dataset: String,
    backend: String,
    final_chi2: f64,
    iterations: usize,
    median_solve: f64,
    peak_mib: f64,
}

pub(super) fn run_compare(a: CompareArgs) -> Result<()> {
    let exe = std::env::current_exe()
        .map_err(|e| Error::Invalid(format!("cannot find the rfslam binary: {e}")))?;
    let dir = std::env::temp_dir().join(format!("rfslam-compare-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
    let mut rows = Vec::new();
    for file in &a.files {
        for backend in &a.backends {
            let mut times = Vec::new();
            let mut last: Option<serde_json::Value> = None;
            let mut peak: u64 = 0;
            for run in 0..a.repeat.max(1) {
                let report = dir.join(format!("{backend}-{run}.json"));
                let status = std::process::Command::new(&exe)
                    .arg("solve")
                    .arg(file)
                    .args(["--backend", backend, "--quiet"])
                    .args(["--max-iterations", &a.max_iterations.to_string()])
                    .args(a.minimizer.iter().flat_map(|m| ["--minimizer", m.as_str()]))
                    .args(a.init.iter().flat_map(|i| ["--init", i.as_str()]))
                    .arg("--report-json")
                    .arg(&report)
                    .status()
                    .map_err(|e| Error::Invalid(format!("cannot run {}: {e}", exe.display())))?;
                if !status.success() {
                    return Err(Error::Invalid(format!(
                        "solving {} with {backend} failed",
                        file.display()
                    )));
                }
                let text = rfslam::error::read_text(&report)?;
                let v: serde_json::Value = serde_json::from_str(&text)
                    .map_err(|e| Error::Invalid(format!("{}: {e}", report.display())))?;
                times.push(v["solve_seconds"].as_f64().unwrap_or(f64::NAN));
                peak = peak.max(v["peak_rss_bytes"].as_u64().unwrap_or(0));
                last = Some(v);
            }
            times.sort_by(f64::total_cmp);
            let v = last.expect("at least one run");
            rows.push(Row {
                dataset: file
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                backend: backend.clone(),
                final_chi2: v["final_chi2"].as_f64().unwrap_or(f64::NAN),
                iterations: v["iterations"].as_u64().unwrap_or(0) as usize,
                median_solve: times[times.len() / 2],
                peak_mib: peak as f64 / (1024.0 * 1024.0),
            });
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    println!("| dataset | backend | final chi2 | iterations | solve time (s, median of {}) | peak memory (MiB) |", a.repeat.max(1));
    println!("|---|---|---|---|---|---|");
    for r in &rows {
        println!(
            "| {} | {} | {:.6} | {} | {:.4} | {:.1} |",
            r.dataset, r.backend, r.final_chi2, r.iterations, r.median_solve, r.peak_mib
        );
    }
    if let Some(csv) = &a.csv {
        let header = [
            "dataset",
            "backend",
            "final_chi2",
            "iterations",
            "median_solve_seconds",
            "peak_rss_mib",
        ];
        let records = rows.iter().map(|r| {
            vec![
                r.dataset.clone(),
                r.backend.clone(),
                r.final_chi2.to_string(),
                r.iterations.to_string(),
                r.median_solve.to_string(),
                r.peak_mib.to_string(),
            ]
        });
        let text = rfslam::io::output::csv_table(&header, records);
        rfslam::io::output::write_file_atomically(csv, text.as_bytes())?;
    }
    Ok(())
}
