//! The `rfslam` command line.
use clap::{Args, Parser, Subcommand};
use rfslam::error::{Error, Result};
use rfslam::optimizers::{self, FillOrdering, LinearSolver, SolverOptions};
use rfslam::report::SolveReport;
use rfslam::robust::RobustPolicy;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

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
    /// a summary table; a dataset that fails is reported and the others go on.
    Batch(BatchArgs),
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
    /// Place a new walk on an existing radio map (its PDR fitted whole to its fingerprints' matches, then
    /// bent by them in a small pose graph), or measure that leave-one-walk-out on a floor.
    Localize(LocalizeArgs),
    /// Solve several graphs with several backends, each run in its own process, and print one table
    /// (dataset, backend, final chi2, iterations, solve time, peak memory).
    Compare(CompareArgs),
}

#[derive(Args)]
struct SolverArgs {
    /// Solver backend: ceres or rust.
    #[arg(long, default_value = "ceres")]
    backend: String,
    /// Maximum iterations (Ceres default 50).
    #[arg(long, default_value_t = 50)]
    max_iterations: usize,
    /// Threads for evaluation and factorisation.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Linear solver: sparse_normal_cholesky, dense_normal_cholesky (both backends); dense_qr, cgnr (ceres).
    #[arg(long, default_value = "sparse_normal_cholesky")]
    linear_solver: String,
    /// Fill-reducing ordering of the sparse Cholesky: auto (nested_dissection when its factor has under
    /// 0.6 of amd's nonzeros), amd, nested_dissection (METIS).
    #[arg(long, default_value = "auto")]
    ordering: String,
    /// Relative cost-change tolerance.
    #[arg(long, default_value_t = 1e-6)]
    function_tolerance: f64,
    /// Gradient max-norm tolerance.
    #[arg(long, default_value_t = 1e-10)]
    gradient_tolerance: f64,
    /// Relative step-size tolerance.
    #[arg(long, default_value_t = 1e-8)]
    parameter_tolerance: f64,
    /// Robust loss, repeatable: `huber:1.0` or `none` (every loop-like edge kind) or `KIND=LOSS:SCALE` with
    /// KIND one of odometry, fingerprint_loop, turning_loop, track_link, prior, loop (`KIND=none` removes it).
    #[arg(long)]
    robust: Vec<String>,
}

impl SolverArgs {
    fn options(&self) -> Result<SolverOptions> {
        let mut robust = RobustPolicy::none();
        for r in &self.robust {
            robust
                .apply_arg(r)
                .map_err(|e| Error::Options(format!("--robust {r}: {e}")))?;
        }
        let linear_solver = LinearSolver::from_name(&self.linear_solver).ok_or_else(|| {
            Error::Options(format!("unknown --linear-solver {:?}", self.linear_solver))
        })?;
        let ordering = FillOrdering::from_name(&self.ordering)
            .ok_or_else(|| Error::Options(format!("unknown --ordering {:?}", self.ordering)))?;
        let o = SolverOptions {
            max_iterations: self.max_iterations,
            ordering,
            threads: self.threads,
            function_tolerance: self.function_tolerance,
            gradient_tolerance: self.gradient_tolerance,
            parameter_tolerance: self.parameter_tolerance,
            linear_solver,
            robust,
            ..SolverOptions::default()
        };
        o.validate()?;
        Ok(o)
    }
}

#[derive(Args)]
struct SolveArgs {
    /// The graph: g2o (VERTEX_SE2/EDGE_SE2/FIX) or TORO (VERTEX2/EDGE2).
    file: PathBuf,
    #[command(flatten)]
    solver: SolverArgs,
    /// Write the optimised graph as g2o.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write a JSON report (summary, timings, peak memory).
    #[arg(long)]
    report_json: Option<PathBuf>,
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

/// The configuration of a pipeline run: a file, and overrides for the most used keys.
#[derive(Args)]
struct PipelineArgs {
    /// Configuration file (TOML); see `rfslam config --print`.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Solver backend (overrides the configuration).
    #[arg(long)]
    backend: Option<String>,
    /// Motion source (overrides the configuration): auto, tango or step.
    #[arg(long)]
    motion: Option<String>,
}

impl PipelineArgs {
    fn config(&self) -> Result<rfslam::config::Config> {
        let mut config = load_config(self.config.as_deref())?;
        if let Some(b) = &self.backend {
            config.solver.backend = b.clone();
        }
        if let Some(m) = &self.motion {
            config.motion.source = motion_source(m)?;
        }
        optimizers::backend_by_name(&config.solver.backend)?;
        Ok(config)
    }
}

#[derive(Args)]
struct LocalizeArgs {
    /// The walk(s) to place (ILC walk file or rfslam dataset); with --leave-one-out, a floor.
    input: PathBuf,
    /// The radio map (`radio_map.json` of `rfslam run`).
    #[arg(
        long,
        required_unless_present = "leave_one_out",
        conflicts_with = "leave_one_out"
    )]
    map: Option<PathBuf>,
    /// Each walk of the floor in turn: left out of a pipeline run (with --config) whose estimate is
    /// the map, then placed on it; prints the errors beside the anchored raw PDR of the same walks.
    #[arg(long)]
    leave_one_out: bool,
    /// With --leave-one-out: put the map's fingerprints at the other walks' ground truth instead of
    /// the pipeline's estimate (evaluation only: what the WiFi matching allows on a perfect map).
    #[arg(long, requires = "leave_one_out")]
    truth_map: bool,
    /// Write the placed walks here (CSV: user, t, x, y, theta); with --leave-one-out, a folder (which
    /// must not exist or be empty) for `leave_one_out.csv` (per walk), `errors.svg` and `summary.md`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Draw the placed walks over the map's fingerprints (and their ground truth, when they have some)
    /// into this SVG file, which must not exist.
    #[arg(long, conflicts_with = "leave_one_out")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    pipeline: PipelineArgs,
}

#[derive(Args)]
struct RunArgs {
    /// The dataset.
    dataset: PathBuf,
    /// Output folder (must not exist or be empty).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    pipeline: PipelineArgs,
    /// A variance model trained elsewhere (model.json of another run) instead of training here.
    #[arg(long)]
    model: Option<PathBuf>,
}

#[derive(Args)]
struct BatchArgs {
    /// The datasets (rfslam folders, ILC floors or walk files), e.g. `ilc20/*/*`.
    #[arg(required = true)]
    datasets: Vec<PathBuf>,
    /// Output folder (must not exist or be empty): one folder per dataset, summary.md, .csv and .svg.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    pipeline: PipelineArgs,
    /// One variance model (model.json of another run) for every dataset instead of training on each.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Datasets run at once (each run is parallel inside as well).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
}

#[derive(Args)]
struct ConfigArgs {
    /// Print the configuration as commented TOML.
    #[arg(long)]
    print: bool,
    /// A configuration file to check and print merged over the defaults.
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Args)]
struct EvalArgs {
    /// The dataset with ground truth.
    dataset: PathBuf,
    /// The output folder of `rfslam run`.
    #[arg(long)]
    estimate: PathBuf,
    /// Measure in the ground truth's frame as is instead of after one rigid alignment of all users
    /// (default: as the run measured itself, by its protocol in report.json: no alignment under
    /// `anchored`, one alignment otherwise).
    #[arg(long, conflicts_with = "align")]
    no_align: bool,
    /// Measure after one rigid alignment of all users, whatever the run's protocol.
    #[arg(long)]
    align: bool,
}

#[derive(Args)]
struct SweepArgs {
    /// The dataset (with ground truth).
    dataset: PathBuf,
    /// Parameter to vary (theta_r, theta_s, r, w, theta_f); repeat with --values for a grid.
    #[arg(long, required = true)]
    param: Vec<String>,
    /// Comma-separated values, one --values per --param.
    #[arg(long, required = true, allow_hyphen_values = true)]
    values: Vec<String>,
    /// Output folder (must not exist or be empty).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    pipeline: PipelineArgs,
}

#[derive(Args)]
struct SimulateArgs {
    /// Output folder (must not exist or be empty).
    #[arg(long)]
    out: PathBuf,
    /// A simulation config (TOML with the fields of docs/SIMULATOR.md's model; missing fields keep the
    /// calibrated defaults). The options below override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Random seed [config default: 1].
    #[arg(long)]
    seed: Option<u64>,
    /// Number of walkers [config default: 4].
    #[arg(long)]
    users: Option<usize>,
    /// Walking time per user, seconds [config default: 600].
    #[arg(long)]
    duration: Option<f64>,
    /// Which motion to write: tango (odometry.csv), step (accelerometer.csv and heading.csv) or both.
    #[arg(long, default_value = "both")]
    pdr: String,
    /// Seconds between Tango-like poses [config default: 5, as the paper's Tango logged].
    #[arg(long)]
    tango_interval: Option<f64>,
    /// Mobile hotspots: phones sharing WiFi, carried along walks of their own [config default: 5].
    #[arg(long)]
    hotspots: Option<usize>,
    /// Attenuation per wall, dB; 0 simulates no walls [config default: the calibrated 8].
    #[arg(long, allow_negative_numbers = true)]
    wall_loss_db: Option<f64>,
    /// Path-loss exponent [config default: the calibrated 3.5].
    #[arg(long, allow_negative_numbers = true)]
    path_loss_exponent: Option<f64>,
    /// Start each user at a random intersection instead of the common start (for `start.protocol =
    /// "unknown"`).
    #[arg(long)]
    start_anywhere: bool,
    /// Start every Tango-like frame but the first user's in a random yaw, as VIO sessions do (for
    /// `[frames] enabled = true`).
    #[arg(long)]
    turn_tango_frames: bool,
    /// RSS at 1 m, dBm [config default: the calibrated -28].
    #[arg(long, allow_negative_numbers = true)]
    tx_power: Option<f64>,
}

#[derive(Args)]
struct ConvertArgs {
    /// Input dataset.
    input: PathBuf,
    /// Output folder (must not exist or be empty).
    #[arg(long)]
    out: PathBuf,
    /// ILC: keep WiFi entries re-reported from the phone's cache.
    #[arg(long)]
    keep_cached: bool,
}

#[derive(Args)]
struct PdrArgs {
    /// Input dataset with ground truth.
    input: PathBuf,
    /// Step length model: fixed or weinberg.
    #[arg(long, default_value = "fixed")]
    step_model: String,
    /// Fixed step length, metres.
    #[arg(long, default_value_t = 0.7)]
    step_length: f64,
    /// Weinberg's K.
    #[arg(long, default_value_t = 0.45)]
    weinberg_k: f64,
    /// Snap headings to the floor's walking directions, learned from all walks' steps (as
    /// `[motion] building_axes`, with its default gate).
    #[arg(long)]
    building_axes: bool,
    /// Write the per-walk evaluation as JSON.
    #[arg(long)]
    report_json: Option<PathBuf>,
}

#[derive(Args)]
struct DemoArgs {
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
    #[arg(long, default_value = if cfg!(feature = "ceres") { "ceres" } else { "rust" })]
    backend: String,
}

#[derive(Args)]
struct SolverDemoArgs {
    /// Output folder (must not exist or be empty).
    #[arg(long, default_value = "rfslam-solver-demo")]
    out: PathBuf,
    /// Number of poses.
    #[arg(long, default_value_t = 3500)]
    poses: usize,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

#[derive(Args)]
struct CompareArgs {
    /// Graph files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// Backends to compare, comma separated.
    #[arg(long, default_value = "ceres,rust", value_delimiter = ',')]
    backends: Vec<String>,
    /// Runs per file and backend; the table shows the median solve time.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    #[arg(long, default_value_t = 50)]
    max_iterations: usize,
    /// Also write the table as CSV.
    #[arg(long)]
    csv: Option<PathBuf>,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Solve(a) => run_solve(a),
        Command::Compare(a) => run_compare(a),
        Command::Demo(a) => run_demo(a),
        Command::SolverDemo(a) => run_solver_demo(a),
        Command::Convert(a) => run_convert(a),
        Command::Run(a) => run_pipeline(a),
        Command::Batch(a) => run_batch(a),
        Command::Config(a) => run_config(a),
        Command::Eval(a) => run_eval(a),
        Command::Simulate(a) => run_simulate(a),
        Command::Sweep(a) => run_sweep(a),
        Command::Pdr(a) => run_pdr(a),
        Command::Localize(a) => run_localize(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rfslam: error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

fn run_solve(a: SolveArgs) -> Result<()> {
    let start = Instant::now();
    let options = a.solver.options()?;
    let backend = optimizers::backend_by_name(&a.solver.backend)?;
    for out in [&a.out, &a.report_json].into_iter().flatten() {
        if same_file(out, &a.file) {
            return Err(Error::Invalid(format!(
                "refusing to overwrite the input {}",
                a.file.display()
            )));
        }
    }
    let loaded = rfslam::io::read_graph(&a.file)?;
    let load_seconds = start.elapsed().as_secs_f64();
    for w in &loaded.warnings {
        eprintln!("rfslam: warning: {w}");
    }
    let mut sol = optimizers::solve(&loaded.graph, backend.as_ref(), &options)?;
    for w in &sol.summary.warnings {
        eprintln!("rfslam: warning: {w}");
    }
    if let Some(out) = &a.out {
        let mut g = loaded.graph.clone();
        g.set_poses(&sol.poses);
        // Keep the gauge the solve used, so solving the written graph again changes nothing.
        for id in &sol.summary.gauge_fixed {
            g.set_fixed(*id, true)
                .expect("gauge ids are vertices of the graph");
        }
        rfslam::io::write_g2o(&g, out)?;
    }
    let marginals_seconds = match &a.marginals {
        Some(path) => {
            let m = optimizers::marginals(&loaded.graph, &sol.poses, backend.as_ref(), &options)?;
            let mut text = String::from("id,xx,xy,xt,yy,yt,tt\n");
            for (v, c) in loaded.graph.vertices().iter().zip(&m.covariances) {
                text += &match c {
                    Some(c) => format!(
                        "{},{},{},{},{},{},{}\n",
                        v.id,
                        c[(0, 0)],
                        c[(0, 1)],
                        c[(0, 2)],
                        c[(1, 1)],
                        c[(1, 2)],
                        c[(2, 2)]
                    ),
                    None => format!("{},,,,,,\n", v.id),
                };
            }
            rfslam::output::write_file_atomically(path, text.as_bytes())?;
            Some(m.seconds)
        }
        None => None,
    };
    sol.summary.timings.total_seconds = start.elapsed().as_secs_f64();
    if !a.quiet {
        if a.iterations {
            println!("{}", sol.summary.iteration_table());
        }
        if a.native_report && !sol.summary.native_report.is_empty() {
            println!("{}", sol.summary.native_report);
        }
        print!("{}", sol.summary.full_report());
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
        let report = SolveReport::new(&a.file, sol.summary.clone(), load_seconds, total);
        let text = serde_json::to_string_pretty(&report).expect("report serialises");
        rfslam::output::write_file_atomically(path, text.as_bytes())?;
    }
    Ok(())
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

fn run_batch(a: BatchArgs) -> Result<()> {
    if a.jobs == 0 {
        return Err(Error::Options("--jobs must be at least 1".into()));
    }
    let opts = rfslam::batch::BatchOptions {
        config: a.pipeline.config()?,
        model: a
            .model
            .as_deref()
            .map(rfslam::model::VarianceModel::load)
            .transpose()?,
        jobs: a.jobs,
        progress: std::io::stderr().is_terminal(),
    };
    let rows = rfslam::batch::run_batch(&a.datasets, &opts, &a.out)?;
    print!("{}", rfslam::batch::markdown(&rows));
    let failed: Vec<&str> = rows
        .iter()
        .filter(|r| r.outcome.is_err())
        .map(|r| r.name.as_str())
        .collect();
    println!(
        "wrote {}/ (one folder per dataset, summary.md, summary.csv, summary.svg)",
        a.out.display()
    );
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Error::Invalid(format!(
            "{} of {} datasets failed: {} (see the summary)",
            failed.len(),
            rows.len(),
            failed.join(" ")
        )))
    }
}

fn run_pipeline(a: RunArgs) -> Result<()> {
    let config = a.pipeline.config()?;
    rfslam::output::check_output_dir(&a.out)?;
    let model = a
        .model
        .as_deref()
        .map(rfslam::model::VarianceModel::load)
        .transpose()?;
    let read = std::time::Instant::now();
    let ds = open_dataset(&a.dataset, false)?;
    let read = read.elapsed().as_secs_f64();
    let opts = rfslam::pipeline::PipelineOptions {
        config: config.clone(),
        model,
        progress: std::io::stderr().is_terminal(),
    };
    let r = rfslam::pipeline::run(&ds, &opts)?;
    for w in &r.warnings {
        eprintln!("rfslam: warning: {w}");
    }
    let write = std::time::Instant::now();
    rfslam::pipeline::outputs::write_outputs(&r, &ds, &config, &a.out)?;
    let write = write.elapsed().as_secs_f64();
    print!(
        "{}",
        r.full_report(
            &ds.name,
            config.fingerprint.rss_threshold,
            Some([read, write])
        )
    );
    println!("wrote {}", a.out.display());
    Ok(())
}

fn run_localize(a: LocalizeArgs) -> Result<()> {
    let config = a.pipeline.config()?;
    let mut ds = open_dataset(&a.input, false)?;
    if a.leave_one_out {
        if let Some(out) = &a.out {
            rfslam::output::check_output_dir(out)?;
        }
        let positions = if a.truth_map {
            rfslam::localize::MapPositions::GroundTruth
        } else {
            rfslam::localize::MapPositions::Estimate
        };
        let r = rfslam::localize::leave_one_out(
            &ds,
            &config,
            positions,
            std::io::stderr().is_terminal(),
        )?;
        for f in &r.failed {
            eprintln!("rfslam: warning: not localised: {f}");
        }
        let summary = r.summary(&ds.name, positions);
        print!("{summary}");
        if let Some(out) = &a.out {
            let title = format!(
                "{}: leave-one-walk-out, {} walks{}",
                ds.name,
                r.walks,
                if a.truth_map {
                    ", map at the ground truth"
                } else {
                    ""
                }
            );
            rfslam::output::write_dir_atomically(out, |dir| {
                let w = |name: &str, text: &str| {
                    let p = dir.join(name);
                    std::fs::write(&p, text).map_err(|e| Error::io(&p, e))
                };
                w("leave_one_out.csv", &r.csv())?;
                w("errors.svg", &r.error_plot(&title).render())?;
                w("summary.md", &summary)
            })?;
            println!("wrote {}", out.display());
        }
        return Ok(());
    }
    if let Some(out) = [&a.out, &a.plot].into_iter().flatten().find(|o| o.exists()) {
        return Err(Error::Invalid(format!(
            "{} exists: rfslam does not overwrite it",
            out.display()
        )));
    }
    let map_path = a.map.expect("clap requires it");
    let map = rfslam::localize::RadioMap::load(&map_path, &mut ds.bssids, &config)?;
    if config.localize.map_uncertainty && !map.has_covariances() {
        eprintln!(
            "rfslam: warning: localize.map_uncertainty is on but {} has no position covariances (write it with solver.marginals = true): the plain kernel is used",
            map_path.display()
        );
    }
    let mut csv = String::from("user,t,x,y,theta\n");
    // Each walk from its own PDR started at the origin (the config's start protocol is the map's); all
    // at once, reported in the input's order.
    use rayon::prelude::*;
    let placed: Vec<_> = (0..ds.users.len())
        .into_par_iter()
        .map(|u| rfslam::localize::localize_user(u, &ds.users[u], &map, &config))
        .collect();
    let mut drawn = Vec::new();
    for (log, placed) in ds.users.iter().zip(placed) {
        let w = match placed {
            Ok(Some(w)) => w,
            Ok(None) => {
                eprintln!(
                    "rfslam: warning: {}: fewer than two scans with motion",
                    log.name
                );
                continue;
            }
            Err(e) => {
                // Most errors name the walk already.
                let e = e.to_string();
                if e.contains(&log.name) {
                    eprintln!("rfslam: warning: {e}");
                } else {
                    eprintln!("rfslam: warning: {}: {e}", log.name);
                }
                continue;
            }
        };
        let (track, l) = (&w.track, &w.placed);
        for (n, p) in track.nodes.iter().zip(&l.poses) {
            csv += &format!("{},{},{},{},{}\n", log.name, n.t, p.x, p.y, p.theta);
        }
        let errors = rfslam::localize::errors_at_ground_truth(track, &l.poses, log);
        let e = rfslam::evaluate::ErrorStats::from_errors(&errors);
        if e.count > 0 {
            println!(
                "{}: {} of {} nodes matched the map (PDR turned {:+.3} rad by the fit, margin {:.1} over any place {} m away); error at {} waypoints: mean {:.2}, median {:.2}, max {:.2} m",
                log.name, l.matched, l.poses.len(), l.fit.rotation, l.fit.margin, rfslam::localize::AMBIGUITY_DISTANCE, e.count, e.mean, e.median, e.max
            );
        } else {
            println!(
                "{}: {} of {} nodes matched the map (PDR turned {:+.3} rad by the fit, margin {:.1} over any place {} m away)",
                log.name,
                l.matched,
                l.poses.len(),
                l.fit.rotation,
                l.fit.margin,
                rfslam::localize::AMBIGUITY_DISTANCE
            );
        }
        drawn.push((log, w));
    }
    if let Some(out) = &a.out {
        rfslam::output::write_file_atomically(out, csv.as_bytes())?;
        println!("wrote {}", out.display());
    }
    if let Some(path) = &a.plot {
        let walks: Vec<_> = drawn.iter().map(|(log, w)| (*log, w)).collect();
        let svg = rfslam::localize::placement_plot(&map, &walks).render();
        rfslam::output::write_file_atomically(path, svg.as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn run_config(a: ConfigArgs) -> Result<()> {
    let c = load_config(a.config.as_deref())?;
    if a.print || a.config.is_none() {
        print!("{}", c.to_commented_toml());
    } else {
        println!(
            "{}: valid",
            a.config
                .as_ref()
                .map(|p| p.display().to_string())
                .unwrap_or_default()
        );
    }
    Ok(())
}

fn run_eval(a: EvalArgs) -> Result<()> {
    let ds = open_dataset(&a.dataset, false)?;
    let (tracks, estimate, logs) = rfslam::evaluate::read_run(&a.estimate, &ds)?;
    let logs: Vec<&rfslam::dataset::UserLog> = logs.iter().map(|&i| &ds.users[i]).collect();
    let protocol = rfslam::evaluate::run_protocol(&a.estimate)?;
    let align = if a.no_align || a.align {
        a.align
    } else {
        protocol != Some(rfslam::config::StartProtocol::Anchored)
    };
    if let Some(p) = protocol.filter(|_| !(a.no_align || a.align)) {
        eprintln!(
            "measured as the run measured itself: start protocol {}, {} (--align / --no-align to choose)",
            serde_json::to_value(p)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            if align { "one rigid alignment" } else { "no alignment" }
        );
    }
    match rfslam::evaluate::accuracy(&tracks, &estimate, &logs, align) {
        Some(acc) => {
            print!("{}", acc.table());
            Ok(())
        }
        None => Err(Error::Invalid(format!(
            "{}: no ground truth at the estimate's times",
            a.dataset.display()
        ))),
    }
}

fn motion_source(m: &str) -> Result<rfslam::config::MotionSource> {
    use rfslam::config::MotionSource;
    Ok(match m {
        "auto" => MotionSource::Auto,
        "tango" => MotionSource::Tango,
        "step" => MotionSource::Step,
        other => {
            return Err(Error::Options(format!(
                "unknown --motion {other:?} (auto, tango or step)"
            )))
        }
    })
}

fn run_sweep(a: SweepArgs) -> Result<()> {
    use rfslam::sweep::{self, Param};
    if a.param.len() != a.values.len() {
        return Err(Error::Options("give one --values per --param".into()));
    }
    let mut grid = Vec::new();
    for (p, v) in a.param.iter().zip(&a.values) {
        let values = v
            .split(',')
            .map(|x| {
                x.trim()
                    .parse::<f64>()
                    .map_err(|_| Error::Options(format!("--values {v:?}: {x:?} is not a number")))
            })
            .collect::<Result<Vec<f64>>>()?;
        grid.push((Param::from_name(p)?, values));
    }
    let config = a.pipeline.config()?;
    rfslam::output::check_output_dir(&a.out)?;
    let ds = open_dataset(&a.dataset, false)?;
    let rows = sweep::sweep(&ds, &config, &grid, std::io::stderr().is_terminal())?;
    let table = sweep::markdown(&rows);
    rfslam::output::write_dir_atomically(&a.out, |dir| {
        for (name, text) in [
            ("sweep.csv", sweep::csv(&rows)),
            ("sweep.md", table.clone()),
            ("sweep.svg", sweep::plot(&rows)),
        ] {
            std::fs::write(dir.join(name), text).map_err(|e| Error::io(dir.join(name), e))?;
        }
        Ok(())
    })?;
    print!("{table}");
    Ok(())
}

fn run_simulate(a: SimulateArgs) -> Result<()> {
    let base = match &a.config {
        Some(path) => rfslam::simulate::SimConfig::load(path)?,
        None => rfslam::simulate::SimConfig::default(),
    };
    let cfg = rfslam::simulate::SimConfig {
        seed: a.seed.unwrap_or(base.seed),
        users: a.users.unwrap_or(base.users),
        duration: a.duration.unwrap_or(base.duration),
        tango_interval: a.tango_interval.unwrap_or(base.tango_interval),
        mobile_hotspots: a.hotspots.unwrap_or(base.mobile_hotspots),
        wall_loss_db: a.wall_loss_db.unwrap_or(base.wall_loss_db),
        path_loss_exponent: a.path_loss_exponent.unwrap_or(base.path_loss_exponent),
        tx_power: a.tx_power.unwrap_or(base.tx_power),
        start_anywhere: a.start_anywhere || base.start_anywhere,
        tango_frames_turned: a.turn_tango_frames || base.tango_frames_turned,
        ..base
    };
    cfg.validate()
        .map_err(|m| Error::Options(format!("simulation: {m}")))?;
    let (tango, step) = match a.pdr.as_str() {
        "both" => (true, true),
        "tango" => (true, false),
        "step" => (false, true),
        other => {
            return Err(Error::Options(format!(
                "--pdr must be tango, step or both, got {other:?}"
            )))
        }
    };
    let mut ds = rfslam::simulate::simulate(&cfg);
    for u in &mut ds.users {
        if !tango {
            u.odometry.clear();
        }
        if !step {
            u.accelerometer.clear();
            u.heading.clear();
        }
    }
    // The config used, so the dataset says how it was made.
    let made = format!(
        "# rfslam simulate{}, motion written: {}\n{}",
        a.config
            .as_ref()
            .map(|p| format!(" --config {}", p.display()))
            .unwrap_or_default(),
        a.pdr,
        cfg.to_toml()
    );
    rfslam::dataset::format::write_dataset_with(&ds, &a.out, &[("simulation.toml", made)])?;
    println!(
        "simulated {} users, {} scans -> {}",
        ds.users.len(),
        ds.num_scans(),
        a.out.display()
    );
    Ok(())
}

fn run_convert(a: ConvertArgs) -> Result<()> {
    if same_file(&a.out, &a.input) {
        return Err(Error::Invalid(format!(
            "refusing to overwrite the input {}",
            a.input.display()
        )));
    }
    let ds = open_dataset(&a.input, a.keep_cached)?;
    rfslam::dataset::format::write_dataset(&ds, &a.out)?;
    let readings: usize = ds
        .users
        .iter()
        .flat_map(|u| &u.scans)
        .map(|s| s.readings.len())
        .sum();
    println!(
        "{}: {} users, {} scans ({:.1} APs per scan), {} BSSIDs -> {}",
        ds.name,
        ds.users.len(),
        ds.num_scans(),
        readings as f64 / ds.num_scans().max(1) as f64,
        ds.bssids.len(),
        a.out.display()
    );
    if !ds.skipped_records.is_empty() {
        let s: Vec<String> = ds
            .skipped_records
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        println!("skipped record types: {}", s.join(", "));
    }
    Ok(())
}

fn run_pdr(a: PdrArgs) -> Result<()> {
    use rfslam::motion::{Pdr, StepLength};
    let step_length = match a.step_model.as_str() {
        "fixed" => StepLength::Fixed {
            metres: a.step_length,
        },
        "weinberg" => StepLength::Weinberg {
            k: a.weinberg_k,
            min: 0.3,
            max: 1.2,
        },
        other => {
            return Err(Error::Options(format!(
                "unknown --step-model {other:?} (fixed or weinberg)"
            )))
        }
    };
    let ds = open_dataset(&a.input, false)?;
    let mut pdr = Pdr {
        step_length,
        ..Default::default()
    };
    if a.building_axes {
        let m = rfslam::config::MotionConfig::default();
        match rfslam::evaluate::learn_building_axes(&ds, &pdr, m.axis_gate, m.axis_min_strength) {
            Ok(axes) => {
                println!(
                    "building axes: walking directions {:.1} deg + k x 90 (strength {:.2}); headings within {:.1} deg snapped",
                    axes.theta.to_degrees(),
                    axes.strength,
                    axes.gate.to_degrees()
                );
                pdr.axes = Some(axes);
            }
            Err(why) => eprintln!("rfslam: warning: --building-axes: {why}"),
        }
    }
    let ev = rfslam::evaluate::pdr_at_waypoints(&ds, &pdr);
    let e = &ev.errors;
    println!(
        "{}: {} walks dead-reckoned, {} skipped",
        ds.name,
        ev.walks.len(),
        ev.skipped.len()
    );
    println!("protocol: {}", ev.protocol);
    println!("| waypoints | mean | std | median | p90 | max | RMSE |");
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
        e.count, e.mean, e.std, e.median, e.p90, e.max, e.rmse
    );
    println!(
        "PDR distance / waypoint polyline: median {:.3} (quartiles {:.3} - {:.3})",
        ev.distance_ratio_median, ev.distance_ratio_q1, ev.distance_ratio_q3
    );
    if let Some(path) = &a.report_json {
        let text = serde_json::to_string_pretty(&ev).expect("serialises");
        rfslam::output::write_file_atomically(path, text.as_bytes())?;
    }
    Ok(())
}

fn run_demo(a: DemoArgs) -> Result<()> {
    optimizers::backend_by_name(&a.backend)?;
    let base = match &a.sim_config {
        Some(path) => rfslam::simulate::SimConfig::load(path)?,
        None => rfslam::simulate::SimConfig::default(),
    };
    let sim = rfslam::simulate::SimConfig {
        seed: a.seed.unwrap_or(base.seed),
        ..base
    };
    let (_, table) = rfslam::demo::run(&a.out, &sim, &a.backend)?;
    print!("{table}");
    println!(
        "\nwrote {}/ (dataset/, tango/ and step/ with trajectories, radio map, graph.g2o, loops.csv, report.json, plots/; summary.md)",
        a.out.display()
    );
    Ok(())
}

fn run_solver_demo(a: SolverDemoArgs) -> Result<()> {
    if a.poses < 2 {
        return Err(Error::Invalid("--poses must be at least 2".into()));
    }
    let r = rfslam::solver_demo::run(&a.out, a.poses, a.seed)?;
    print!("{}", r.table);
    println!(
        "\nwrote {}/ (input.g2o, optimised_*.g2o, report_*.json, summary.md, trajectories.svg)",
        r.out.display()
    );
    Ok(())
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

fn run_compare(a: CompareArgs) -> Result<()> {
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
                let text = std::fs::read_to_string(&report).map_err(|e| Error::io(&report, e))?;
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
        let mut text = String::from(
            "dataset,backend,final_chi2,iterations,median_solve_seconds,peak_rss_mib\n",
        );
        for r in &rows {
            text += &format!(
                "{},{},{},{},{},{}\n",
                r.dataset, r.backend, r.final_chi2, r.iterations, r.median_solve, r.peak_mib
            );
        }
        rfslam::output::write_file_atomically(csv, text.as_bytes())?;
    }
    Ok(())
}
