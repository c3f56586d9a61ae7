//! Machine-readable reports of a solve (`rfslam solve --report-json`).
use rfslam_graph::optimizers::SolveSummary;
use serde::Serialize;
use std::path::Path;

/// The JSON report of one `rfslam solve`.
#[derive(Clone, Debug, Serialize)]
pub struct SolveReport {
    /// The graph file solved.
    pub file: String,
    /// The backend that solved it.
    pub backend: String,
    /// Number of vertices (poses).
    pub vertices: usize,
    /// Number of edges.
    pub edges: usize,
    /// `sum e^T Omega e` at the graph's own poses, without robust losses.
    pub initial_chi2: f64,
    /// `sum e^T Omega e` at the solution, without robust losses.
    pub final_chi2: f64,
    /// Minimiser iterations, successful and unsuccessful steps.
    pub iterations: usize,
    /// Why it stopped, as Ceres prints it (`CONVERGENCE`, `NO_CONVERGENCE`); empty before a solve.
    pub termination: String,
    /// The minimiser's own words on why it stopped.
    pub message: String,
    /// Solving time (the ordering, the initial guess and the backend's own total), s.
    pub solve_seconds: f64,
    /// Reading the file plus solving plus writing outputs.
    pub total_seconds: f64,
    /// Reading the graph file (and its edge groups), s.
    pub load_seconds: f64,
    /// Peak resident memory of the process (Linux `VmHWM`), when known.
    pub peak_rss_bytes: Option<u64>,
    /// The solve's whole summary.
    pub summary: SolveSummary,
}

impl SolveReport {
    /// The report of solving `file`, read in `load_seconds`, all done in `total_seconds`.
    pub fn new(file: &Path, summary: SolveSummary, load_seconds: f64, total_seconds: f64) -> Self {
        SolveReport {
            file: file.display().to_string(),
            backend: summary.backend.clone(),
            vertices: summary.vertices,
            edges: summary.edges,
            initial_chi2: summary.initial_chi2,
            final_chi2: summary.final_chi2,
            iterations: summary.iterations,
            termination: summary
                .termination
                .map(|t| t.name().to_string())
                .unwrap_or_default(),
            message: summary.message.clone(),
            solve_seconds: summary.timings.solve_seconds,
            total_seconds,
            load_seconds,
            peak_rss_bytes: peak_rss_bytes(),
            summary,
        }
    }
}

/// Peak resident set size of this process, from `/proc/self/status` (`None` elsewhere).
pub fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}
