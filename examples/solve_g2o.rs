//! Solve a g2o (or TORO) file with one of rfslam-graph's backends and print Ceres's kind of summary.
//!
//!   cargo run --release --example solve_g2o -- ../shared/data/posegraph/M3500.g2o [rust|ceres]
use rfslam_graph::{backends, io, optimizers, SolverOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: solve_g2o FILE.g2o [rust|ceres]")?;
    let backend = backends::by_name(&args.next().unwrap_or_else(|| "rust".into()))?;
    let loaded = io::read_graph(path.as_ref())?;
    for w in &loaded.warnings {
        eprintln!("warning: {w}");
    }
    let options = SolverOptions {
        max_iterations: 200,
        ..Default::default()
    };
    let solution = optimizers::solve(&loaded.graph, backend.as_ref(), &options)?;
    print!("{}", solution.summary.full_report());
    Ok(())
}
