//! rfslam-graph beside its Rust peers on the shared pose graphs, one table per dimension:
//!
//! ```text
//! cargo run --release -p rfslam-peers -- ../shared/data/posegraph/*.g2o [/tmp/crowd-out/graph_initial.g2o]
//! cargo run --release -p rfslam-peers -- ../shared/data/posegraph3d/*.g2o
//! ```
//!
//! A 3-D file (`EDGE_SE3:QUAT`) goes to every peer's SE(3) solve; a peer without one is left out.
//!
//! Every solver gets the same graph as rfslam reads it (CSAIL's initial guess composed from its
//! odometry; the gauge vertex held fixed, or pinned by a stiff prior where a peer cannot fix one), is
//! timed around its optimise call alone, and is judged by g2o's objective recomputed by
//! `PoseGraph::chi2_at` at its result: it reached the optimum when that is within 1e-5 (relative) of the
//! reference in `../shared/data/README.md`, or for a graph not listed there of the lowest chi2 any
//! solver reached in the run (MITb: the README's 770.664 is the minimum from its odometry; a lower one is
//! reached from LAGO, and the lower of the two is the optimum). Solvers and graphs are interleaved, each
//! repetition visiting every pair once; the table shows the median time of the repetitions (5 unless
//! `--repeat N`). A solver whose run on a graph took over `--budget S` seconds (120) is not repeated
//! there: its one time is shown.
mod apex;
mod factrs_peer;
mod rfslam_peer;
mod tiny;

use rfslam_graph::io::GraphFormat;
use rfslam_graph::{Pose2, Pose3, PoseGraph, PoseGraph3};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// A solver's result on one graph.
pub struct Outcome<P = Pose2> {
    pub poses: Vec<P>,
    /// Iterations, where the solver tells.
    pub iterations: Option<usize>,
    /// The optimise call alone, s.
    pub seconds: f64,
}

/// A solver under test: builds its problem from the graph (not timed), then optimises (timed).
pub trait Peer {
    fn name(&self) -> String;
    fn solve(&self, graph: &PoseGraph) -> Result<Outcome, String>;
    /// The same in 3-D; `None` for a peer without SE(3).
    fn solve3(&self, graph: &PoseGraph3) -> Option<Result<Outcome<Pose3>, String>> {
        let _ = graph;
        None
    }
}

/// Times `f` alone.
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let out = f();
    (out, t.elapsed().as_secs_f64())
}

fn reference_chi2(file: &Path) -> Option<f64> {
    let readme = std::fs::read_to_string(file.parent()?.join("../README.md")).ok()?;
    let name = file.file_name()?.to_str()?;
    readme
        .lines()
        .filter(|l| l.starts_with('|') && l.contains(name))
        .find_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            // The first number of the last cell (torus3D's carries a remark after it).
            (cells.get(1) == Some(&name))
                .then(|| {
                    cells
                        .get(cells.len().checked_sub(2)?)?
                        .split_whitespace()
                        .next()?
                        .parse()
                        .ok()
                })
                .flatten()
        })
}

struct Cell {
    times: Vec<f64>,
    chi2: f64,
    iterations: Option<usize>,
    error: Option<String>,
}

fn main() {
    let mut files: Vec<PathBuf> = Vec::new();
    let mut repeat = 5usize;
    let mut budget = 120.0f64;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--budget" => {
                budget = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|&b: &f64| b > 0.0)
                    .unwrap_or_else(|| fail("--budget needs a positive number of seconds"))
            }
            "--repeat" => {
                repeat = args
                    .next()
                    .and_then(|v| v.parse().ok())
                    .filter(|&r| r > 0)
                    .unwrap_or_else(|| fail("--repeat needs a positive count"))
            }
            _ => files.push(a.into()),
        }
    }
    if files.is_empty() {
        fail("usage: rfslam-peers GRAPH.g2o... [--repeat N] [--budget SECONDS]");
    }
    let peers: Vec<Box<dyn Peer>> = vec![
        Box::new(rfslam_peer::Rfslam::rust_defaults()),
        Box::new(rfslam_peer::Rfslam::rust_lm_odometry()),
        #[cfg(feature = "ceres")]
        Box::new(rfslam_peer::Rfslam::ceres_defaults()),
        Box::new(factrs_peer::Factrs::gauss_newton()),
        Box::new(factrs_peer::Factrs::levenberg_marquardt()),
        Box::new(apex::Apex::gauss_newton()),
        Box::new(apex::Apex::levenberg_marquardt()),
        Box::new(tiny::Tiny),
    ];
    let (planar, spatial): (Vec<PathBuf>, Vec<PathBuf>) = files.into_iter().partition(|f| {
        rfslam_graph::io::sniff_format(f).unwrap_or_else(|e| fail(&format!("{}: {e}", f.display())))
            != GraphFormat::G2o3
    });
    if !planar.is_empty() {
        let graphs = load(&planar, |f| {
            rfslam_graph::io::read_graph(f).map(|l| l.graph)
        });
        table(&graphs, &peers, repeat, budget, |p, g| Some(p.solve(g)));
    }
    if !spatial.is_empty() {
        let graphs = load(&spatial, |f| {
            rfslam_graph::io::read_graph3(f).map(|l| l.graph)
        });
        table(&graphs, &peers, repeat, budget, |p, g| p.solve3(g));
    }
}

/// Each file's name, graph with its gauge fixed, and README reference.
fn load<P: rfslam_graph::residuals::Residual>(
    files: &[PathBuf],
    read: impl Fn(&Path) -> rfslam_graph::Result<PoseGraph<P>>,
) -> Vec<(String, PoseGraph<P>, Option<f64>)> {
    files
        .iter()
        .map(|f| {
            let mut g = read(f).unwrap_or_else(|e| fail(&format!("{}: {e}", f.display())));
            g.fix_gauge();
            let name = f
                .file_stem()
                .map_or("?".into(), |s| s.to_string_lossy().into_owned());
            (name, g, reference_chi2(f))
        })
        .collect()
}

/// Runs every peer that can on every graph, interleaved, and prints the table.
fn table<P: rfslam_graph::residuals::Residual>(
    graphs: &[(String, PoseGraph<P>, Option<f64>)],
    peers: &[Box<dyn Peer>],
    repeat: usize,
    budget: f64,
    solve: impl Fn(&dyn Peer, &PoseGraph<P>) -> Option<Result<Outcome<P>, String>>,
) {
    let mut cells: Vec<Vec<Cell>> = graphs
        .iter()
        .map(|_| {
            peers
                .iter()
                .map(|_| Cell {
                    times: Vec::new(),
                    chi2: f64::NAN,
                    iterations: None,
                    error: None,
                })
                .collect()
        })
        .collect();
    for rep in 0..repeat {
        for (gi, (gname, graph, _)) in graphs.iter().enumerate() {
            for (pi, peer) in peers.iter().enumerate() {
                let cell = &mut cells[gi][pi];
                if cell.error.is_some() || cell.times.iter().any(|&t| t > budget) {
                    continue;
                }
                let result = catch_unwind(AssertUnwindSafe(|| solve(peer.as_ref(), graph)))
                    .unwrap_or_else(|_| Some(Err("panicked".into())));
                let Some(result) = result else {
                    cell.error = Some("no SE(3)".into());
                    continue;
                };
                match result {
                    Ok(out) if out.poses.len() == graph.vertices().len() => {
                        cell.times.push(out.seconds);
                        cell.chi2 = graph.chi2_at(&out.poses);
                        cell.iterations = out.iterations;
                    }
                    Ok(_) => cell.error = Some("returned the wrong number of poses".into()),
                    Err(e) => cell.error = Some(e),
                }
                eprintln!(
                    "rep {rep} {gname} {}: {}",
                    peer.name(),
                    cell.error.as_deref().map_or_else(
                        || format!(
                            "chi2 {:.6} in {:.4} s",
                            cell.chi2,
                            cell.times.last().unwrap()
                        ),
                        |e| format!("failed: {e}")
                    )
                );
            }
        }
    }
    println!("| graph | solver | solve time (s, median of {repeat}) | iterations | final chi2 | reached the optimum (rel 1e-5) |");
    println!("|---|---|---|---|---|---|");
    for (gi, (gname, _, reference)) in graphs.iter().enumerate() {
        let best = cells[gi]
            .iter()
            .filter(|c| c.error.is_none())
            .map(|c| c.chi2)
            .fold(f64::INFINITY, f64::min);
        let (target, what) = match reference {
            Some(r) if best < r * (1.0 - 1e-5) => {
                (best, format!("README {r}; lower found {best:.6}"))
            }
            Some(r) => (*r, format!("README {r}")),
            None => (best, format!("best found {best:.6}")),
        };
        for (pi, peer) in peers.iter().enumerate() {
            let c = &mut cells[gi][pi];
            if let Some(e) = &c.error {
                if e == "no SE(3)" {
                    continue;
                }
                println!("| {gname} | {} | failed: {e} | | | |", peer.name());
                continue;
            }
            c.times.sort_by(f64::total_cmp);
            let median = c.times[c.times.len() / 2];
            let runs = if c.times.len() < repeat {
                format!(" ({} run)", c.times.len())
            } else {
                String::new()
            };
            let rel = (c.chi2 - target).abs() / target;
            println!(
                "| {gname} | {} | {median:.4}{runs} | {} | {:.6} | {} ({what}, rel {rel:.1e}) |",
                peer.name(),
                c.iterations.map_or("-".into(), |i| i.to_string()),
                c.chi2,
                if rel <= 1e-5 { "yes" } else { "no" },
            );
        }
    }
}

fn fail(msg: &str) -> ! {
    eprintln!("rfslam-peers: {msg}");
    std::process::exit(2)
}
