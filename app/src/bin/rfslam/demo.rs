//! `rfslam demo` and `rfslam solver-demo`: the bundled default inputs.
use clap::Args;
use rfslam::error::{Error, Result};

use std::path::PathBuf;

#[derive(Args)]
pub(super) struct DemoArgs {
    /// Output folder (must not exist or be empty).
    #[arg(long, default_value = "rfslam-demo")]
    out: PathBuf,
    /// Random seed [default: 1, or the simulation config's].
    #[arg(long)]
    seed: Option<u64>,
    /// A simulation config (as `rfslam simulate --config`): the demo on another building or noise level.
    #[arg(long)]
    sim_config: Option<PathBuf>,
    /// Solver backend.
    #[arg(long, default_value = rfslam_graph::backends::available()[0], value_parser = super::backend_names())]
    backend: String,
}

#[derive(Args)]
pub(super) struct SolverDemoArgs {
    /// Output folder (must not exist or be empty).
    #[arg(long, default_value = "rfslam-solver-demo")]
    out: PathBuf,
    /// Number of poses.
    #[arg(long, default_value_t = 3500)]
    poses: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

pub(super) fn run_demo(a: DemoArgs) -> Result<()> {
    rfslam_graph::backends::by_name(&a.backend)?;
    let base = match &a.sim_config {
        Some(path) => rfslam::simulate::SimConfig::load(path)?,
        None => rfslam::simulate::SimConfig::default(),
    };
    let sim = rfslam::simulate::SimConfig {
        seed: a.seed.unwrap_or(base.seed),
        ..base
    };
    let (_, table) = rfslam::commands::demo::run(&a.out, &sim, &a.backend)?;
    print!("{table}");
    println!(
        "\nwrote {}/ (dataset/, tango/ and step/ with trajectories, radio map, graph.g2o, loops.csv, report.json, plots/; summary.md)",
        a.out.display()
    );
    Ok(())
}

pub(super) fn run_solver_demo(a: SolverDemoArgs) -> Result<()> {
    if a.poses < 2 {
        return Err(Error::Invalid("--poses must be at least 2".into()));
    }
    let r = rfslam::commands::solver_demo::run(&a.out, a.poses, a.seed)?;
    print!("{}", r.table);
    println!(
        "\nwrote {}/ (input.g2o, optimised_*.g2o, report_*.json, summary.md, trajectories.svg)",
        r.out.display()
    );
    Ok(())
}
