//! The `rfslam` command line: the subcommands, each in the file named after its family (`solve`,
//! `runs`, `localize`, `data`, `demo`), and the arguments and helpers they share.
mod data;
mod demo;
mod localize;
mod runs;
mod solve;

use clap::{Args, Parser, Subcommand};
use data::{ConvertArgs, PdrArgs, SimulateArgs};
use demo::{DemoArgs, SolverDemoArgs};
use localize::LocalizeArgs;
use rfslam::error::{Error, Result};
use rfslam_graph::backends;
use rfslam_graph::optimizers::{
    FillOrdering, InitialGuess, LinearSolver, Minimizer, SolverOptions,
};
use rfslam_graph::robust::RobustPolicy;
use runs::{BatchArgs, ConfigArgs, EvalArgs, RunArgs, SummarizeArgs, SweepArgs};
use solve::{CompareArgs, SolveArgs};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "rfslam",
    version,
    about = "Collaborative SLAM from WiFi fingerprints and pedestrian motion"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Optimise a pose graph (g2o or TORO) and print a Ceres-like summary.
    Solve(SolveArgs),
    /// The paper's experiment on a simulated building: both odometry kinds through the whole pipeline,
    /// the accuracy table, and every output and plot written into OUT.
    Demo(DemoArgs),
    /// Generate a Manhattan-world pose graph with ground truth, solve it with every backend, and write
    /// the graphs, JSON reports, a summary table and an SVG plot into OUT.
    SolverDemo(SolverDemoArgs),
    /// Run the C-SLAM-RF pipeline on a dataset (rfslam folder, ILC floor or walk file) and write every
    /// output into OUT.
    Run(RunArgs),
    /// Run the pipeline on many datasets (buildings, floors), each into OUT/NAME/ as `run` would, and write
    /// a summary table; a dataset that fails is recorded and the others go on (exit 3). Each dataset's
    /// folder appears whole when done: a killed batch loses only those in flight, and --resume keeps
    /// the others. --list and --shard split a batch across array jobs (Slurm, Kubernetes).
    Batch(BatchArgs),
    /// Rebuild a batch folder's summary.md, summary.csv and summary.svg from the run folders in it,
    /// whoever wrote them; name the failed and (with --list) the missing ones (exit 3 if any).
    Summarize(SummarizeArgs),
    /// Print the configuration (defaults, or a file merged over them) with the meaning of every key.
    Config(ConfigArgs),
    /// Measure a run's trajectories (OUT/trajectories/*.csv) against the dataset's ground truth.
    Eval(EvalArgs),
    /// Run the pipeline over a grid of parameter settings and write a CSV, a markdown table in the paper's
    /// layout and an SVG plot.
    Sweep(SweepArgs),
    /// Write a simulated dataset (rfslam's format, with ground truth).
    Simulate(SimulateArgs),
    /// Read a dataset (rfslam folder, ILC floor or walk file) and write it in rfslam's format.
    Convert(ConvertArgs),
    /// Dead-reckon every walk of a dataset with the step counter and measure it at the ground-truth
    /// waypoints (start on the first waypoint, heading from the compass).
    Pdr(PdrArgs),
    /// Place a new walk on an existing radio map (its PDR fitted whole to its fingerprints' matches and to
    /// how alike the map looks around each node, then bent by the matches in a small pose graph), or
    /// measure that leave-one-walk-out on a floor.
    Localize(LocalizeArgs),
    /// Solve several graphs with several backends, each run in its own process, and print one table
    /// (dataset, backend, final chi2, iterations, solve time, peak memory).
    Compare(CompareArgs),
}

#[derive(Args)]
struct SolverArgs {
    /// Solver backend (the first one this build has by default).
    #[arg(long, default_value = backends::available()[0], value_parser = backend_names())]
    backend: String,
    /// Minimiser: dogleg (Ceres's DOGLEG trust region: the Gauss-Newton step whenever it fits, so
    /// Gauss-Newton near the optimum), lm (Levenberg-Marquardt, Ceres's default, step for step on both
    /// backends) or gn (Gauss-Newton with a backtracking line search; rust backend only, as Ceres has
    /// no Gauss-Newton). The default differs from Ceres's so that a plain solve converges on every
    /// standard graph.
    #[arg(long, default_value = SolverOptions::default().minimizer.name())]
    minimizer: Minimizer,
    /// Initial guess: auto (LAGO, unless an edge has a robust loss or the graph's own poses have a lower
    /// chi2), lago (headings then positions by two linear solves, Carlone et al.), odometry (the file's
    /// own poses, as Ceres starts). Shared by both backends.
    #[arg(long, default_value = SolverOptions::default().init.name())]
    init: InitialGuess,
    /// Maximum iterations (Ceres's default is 50; from LAGO's start few are needed).
    #[arg(long, default_value_t = SolverOptions::default().max_iterations)]
    max_iterations: usize,
    /// Threads for evaluation and factorisation.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Linear solver: sparse_normal_cholesky, dense_normal_cholesky (both backends); dense_qr, cgnr (ceres).
    #[arg(long, default_value = SolverOptions::default().linear_solver.name())]
    linear_solver: LinearSolver,
    /// Fill-reducing ordering of the sparse Cholesky: auto (nested_dissection when its factor has under
    /// 0.6 of amd's nonzeros), amd, nested_dissection (METIS).
    #[arg(long, default_value = SolverOptions::default().ordering.name())]
    ordering: FillOrdering,
    /// Relative cost-change tolerance.
    #[arg(long, default_value_t = 1e-6)]
    function_tolerance: f64,
    /// Gradient max-norm tolerance.
    #[arg(long, default_value_t = 1e-10)]
    gradient_tolerance: f64,
    /// Relative step-size tolerance.
    #[arg(long, default_value_t = 1e-8)]
    parameter_tolerance: f64,
    /// Robust loss, repeatable: `huber:1.0`, `cauchy:2`, `dcs:1` (dynamic covariance scaling),
    /// `gnc:tls[:C2]` or `gnc:gm[:C2]` (graduated non-convexity, truncated least squares or
    /// Geman-McClure) or `none` on every loop edge; `KIND=LOSS` for every edge of a kind (odometry,
    /// loop, prior); `GROUP=LOSS` for one edge group (as named in an --edges sidecar, e.g.
    /// fingerprint_loop). A group's own loss wins over its kind's. For wrong loops use `loop=dcs:1` or
    /// `loop=gnc:tls` (docs/SOLVER.md); `rfslam solve --edges-out FILE` writes each edge's final weight.
    #[arg(long)]
    robust: Vec<String>,
    /// Under DCS or GNC alone, do not try plain least squares first (its optimum is kept when no edge's
    /// weight there is below 0.1): the solve ends at the robust loss's own minimum (docs/SOLVER.md).
    #[arg(long)]
    no_plain_first: bool,
}

impl SolverArgs {
    fn options(&self) -> Result<SolverOptions> {
        let mut robust = RobustPolicy::none();
        for r in &self.robust {
            robust
                .apply_arg(r)
                .map_err(|e| Error::Options(format!("--robust {r}: {e}")))?;
        }
        let o = SolverOptions {
            max_iterations: self.max_iterations,
            minimizer: self.minimizer,
            init: self.init,
            ordering: self.ordering,
            threads: self.threads,
            function_tolerance: self.function_tolerance,
            gradient_tolerance: self.gradient_tolerance,
            parameter_tolerance: self.parameter_tolerance,
            linear_solver: self.linear_solver,
            robust,
            plain_first: !self.no_plain_first,
            ..SolverOptions::default()
        };
        o.validate()?;
        Ok(o)
    }
}

/// The configuration of a pipeline run: a file, and overrides for the most used keys.
#[derive(Args)]
struct PipelineArgs {
    /// Configuration file (TOML); see `rfslam config --print`.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Solver backend (overrides the configuration).
    #[arg(long, value_parser = backend_names())]
    backend: Option<String>,
    /// Motion source (overrides the configuration).
    #[arg(long, value_enum)]
    motion: Option<rfslam::config::MotionSource>,
    /// Floor plan (overrides `floor_plan.path`): a GeoJSON file, or `auto` for an ILC floor's own
    /// geojson_map.json. Without one the run is map-free.
    #[arg(long, value_name = "PATH|auto")]
    floor_plan: Option<String>,
}

impl PipelineArgs {
    fn config(&self) -> Result<rfslam::config::Config> {
        let mut config = load_config(self.config.as_deref())?;
        if let Some(b) = &self.backend {
            config.solver.backend = b.clone();
        }
        if let Some(m) = self.motion {
            config.motion.source = m;
        }
        if let Some(p) = &self.floor_plan {
            config.floor_plan.path = Some(p.clone());
            config.validate()?;
        }
        rfslam_graph::backends::by_name(&config.solver.backend)?;
        Ok(config)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve(a) => solve::run_solve(a),
        Command::Compare(a) => solve::run_compare(a),
        Command::Demo(a) => demo::run_demo(a),
        Command::SolverDemo(a) => demo::run_solver_demo(a),
        Command::Convert(a) => data::run_convert(a),
        Command::Run(a) => runs::run_pipeline(a),
        Command::Batch(a) => return finish(runs::run_batch(a)),
        Command::Summarize(a) => return finish(runs::run_summarize(a)),
        Command::Config(a) => runs::run_config(a),
        Command::Eval(a) => runs::run_eval(a),
        Command::Simulate(a) => data::run_simulate(a),
        Command::Sweep(a) => runs::run_sweep(a),
        Command::Pdr(a) => data::run_pdr(a),
        Command::Localize(a) => localize::run_localize(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rfslam: error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A command's exit: its own code, or 1 with the error on stderr.
fn finish(r: Result<ExitCode>) -> ExitCode {
    r.unwrap_or_else(|e| {
        eprintln!("rfslam: error: {e}");
        ExitCode::FAILURE
    })
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

fn open_dataset(input: &Path, keep_cached: bool) -> Result<rfslam::dataset::Dataset> {
    let ds =
        rfslam::dataset::Dataset::open(input, &rfslam::dataset::ilc::IlcOptions { keep_cached })?;
    let shown = 20;
    for w in ds.warnings.iter().take(shown) {
        eprintln!("rfslam: warning: {w}");
    }
    if ds.warnings.len() > shown {
        eprintln!(
            "rfslam: warning: ... and {} more warnings",
            ds.warnings.len() - shown
        );
    }
    Ok(ds)
}

fn load_config(path: Option<&Path>) -> Result<rfslam::config::Config> {
    match path {
        Some(p) => rfslam::config::Config::load(p),
        None => Ok(rfslam::config::Config::default()),
    }
}

/// The backends this build has, as `--backend` accepts them.
fn backend_names() -> clap::builder::PossibleValuesParser {
    clap::builder::PossibleValuesParser::new(backends::available())
}
