//! `rfslam run`, `batch`, `config`, `eval` and `sweep`: the pipeline on datasets.
use clap::Args;
use rfslam::error::{Error, Result};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use super::{load_config, open_dataset, PipelineArgs};

#[derive(Args)]
pub(super) struct RunArgs {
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
    #[command(flatten)]
    output: OutputArgs,
    /// Without a terminal: the solver's iterations in the log too.
    #[arg(long, short)]
    verbose: bool,
}

#[derive(Args)]
pub(super) struct BatchArgs {
    /// The datasets (rfslam folders, ILC floors or walk files), e.g. `ilc20/*/*`; or give --list.
    #[arg(required_unless_present = "list", conflicts_with = "list")]
    datasets: Vec<PathBuf>,
    /// A list file: one dataset a line, `PATH` or `NAME<TAB>PATH` (relative paths from the list's
    /// folder; `#` comments).
    #[arg(long)]
    list: Option<PathBuf>,
    /// Run only the K-th (from 0) of N interleaved parts of the list: `K/N`, or `auto` from Slurm's
    /// SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (less SLURM_ARRAY_TASK_MIN) or a Kubernetes Indexed
    /// Job's JOB_COMPLETION_INDEX with --shard-count. A shard writes no summary: `rfslam summarize OUT`
    /// when all are done.
    #[arg(long)]
    shard: Option<String>,
    /// The number of parts under a Kubernetes Indexed Job (its completions).
    #[arg(long)]
    shard_count: Option<usize>,
    /// Output folder: one folder per dataset, each written whole; summary.md, .csv and .svg.
    #[arg(long)]
    out: PathBuf,
    /// Keep the datasets done with the same input, options and rfslam version; rerun the others.
    #[arg(long)]
    resume: bool,
    #[command(flatten)]
    pipeline: PipelineArgs,
    /// One variance model (model.json of another run) for every dataset instead of training on each.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Datasets run at once (each run is parallel inside as well).
    #[arg(long, default_value_t = 1, value_parser = at_least_one)]
    jobs: usize,
    #[command(flatten)]
    output: OutputArgs,
    /// Without a terminal: the solver's iterations in the log too.
    #[arg(long, short)]
    verbose: bool,
}

#[derive(Args)]
pub(super) struct SummarizeArgs {
    /// A batch's output folder, whoever wrote into it.
    out: PathBuf,
    /// The batch's list: its datasets with no results are listed as missing.
    #[arg(long)]
    list: Option<PathBuf>,
}

#[derive(Args)]
pub(super) struct OutputArgs {
    /// Radio map files to write: both (radio_map.csv and radio_map.json, which `rfslam localize`
    /// reads), csv, csv.gz, json or none.
    #[arg(long, value_enum, default_value_t = rfslam::run_folder::RadioMapFormat::Both)]
    radio_map: rfslam::run_folder::RadioMapFormat,
}

impl OutputArgs {
    fn options(&self) -> rfslam::run_folder::WriteOptions {
        rfslam::run_folder::WriteOptions {
            radio_map: self.radio_map,
        }
    }
}

#[derive(Args)]
pub(super) struct ConfigArgs {
    /// Print the configuration as commented TOML.
    #[arg(long)]
    print: bool,
    /// A configuration file to check and print merged over the defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print it as a run under this start protocol uses it, the keys left unset filled in (common,
    /// anchored, unknown or seeded; a run under `auto` prints the protocol it chose).
    #[arg(long, value_parser = ["common", "anchored", "unknown", "seeded"])]
    protocol: Option<String>,
}

#[derive(Args)]
pub(super) struct EvalArgs {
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
    /// Travelled distances of the relative pose error, m (evo's RPE with --delta_unit m).
    #[arg(long, default_value = "5,10,20", value_delimiter = ',')]
    rpe_delta: Vec<f64>,
    /// Print the whole result as JSON (absolute error with every sample, relative error) instead of
    /// tables.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
pub(super) struct SweepArgs {
    /// The dataset (with ground truth).
    dataset: PathBuf,
    /// Parameter to vary (theta_r, theta_s, r, w, theta_f); repeat with --values for a grid.
    #[arg(long, required = true, value_enum)]
    param: Vec<rfslam::commands::experiments::sweep::Param>,
    /// Comma-separated values, one --values per --param.
    #[arg(long, required = true, allow_hyphen_values = true)]
    values: Vec<String>,
    /// Output folder (must not exist or be empty).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    pipeline: PipelineArgs,
}

pub(super) fn run_batch(a: BatchArgs) -> Result<ExitCode> {
    use rfslam::commands::batch::{self, Shard};
    let all = match &a.list {
        Some(l) => batch::read_list(l)?,
        None => batch::entries(&a.datasets),
    };
    let shard = match &a.shard {
        Some(spec) => Shard::parse(spec, a.shard_count, |k| std::env::var(k).ok())?,
        None => Shard::ALL,
    };
    let mine = shard.select(&all);
    let opts = batch::BatchOptions {
        config: a.pipeline.config()?,
        model: a
            .model
            .as_deref()
            .map(rfslam::stages::model::VarianceModel::load)
            .transpose()?,
        jobs: a.jobs,
        resume: a.resume,
        progress: std::io::stderr().is_terminal(),
        verbose: a.verbose,
        write: a.output.options(),
    };
    if shard != Shard::ALL {
        eprintln!(
            "rfslam: shard {} of {}: {} of the {} datasets",
            shard.index,
            shard.count,
            mine.len(),
            all.len()
        );
    }
    let started = std::time::Instant::now();
    let outcome = if mine.is_empty() {
        batch::Outcome::default()
    } else {
        batch::run_batch(&mine, &opts, &a.out)?
    };
    eprintln!(
        "rfslam: batch: {} run, {} skipped in {:.2} s with --jobs {}; peak memory {}",
        outcome.done.len(),
        outcome.skipped.len(),
        started.elapsed().as_secs_f64(),
        a.jobs,
        rfslam::pipeline::provenance::peak_memory().map_or("unknown".into(), |b| format!(
            "{:.1} MiB",
            b as f64 / 1048576.0
        ))
    );
    if !outcome.busy.is_empty() {
        eprintln!(
            "rfslam: left to the other process running them: {}",
            outcome.busy.join(" ")
        );
    }
    if shard == Shard::ALL {
        let rows = batch::collect(&a.out, Some(&all))?;
        batch::summary::write(&a.out, &rows)?;
        print!("{}", batch::summary::markdown(&rows));
        println!(
            "wrote {}/ (one folder per dataset, summary.md, summary.csv, summary.svg)",
            a.out.display()
        );
    } else {
        println!(
            "shard {} of {}: {} run, {} skipped (done), {} failed; when every shard is done: rfslam summarize {}{}",
            shard.index,
            shard.count,
            outcome.done.len(),
            outcome.skipped.len(),
            outcome.failed.len(),
            a.out.display(),
            a.list.as_ref().map_or(String::new(), |l| format!(" --list {}", l.display()))
        );
    }
    if outcome.failed.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        let names: Vec<&str> = outcome.failed.iter().map(|f| f.0.as_str()).collect();
        eprintln!(
            "rfslam: {} of {} datasets failed: {} (OUT/NAME.failed.json holds each error)",
            names.len(),
            mine.len(),
            names.join(" ")
        );
        Ok(ExitCode::from(3))
    }
}

pub(super) fn run_summarize(a: SummarizeArgs) -> Result<ExitCode> {
    use rfslam::commands::batch;
    if !a.out.is_dir() {
        return Err(Error::Invalid(format!(
            "{} is not a folder",
            a.out.display()
        )));
    }
    let list = a.list.as_deref().map(batch::read_list).transpose()?;
    let rows = batch::collect(&a.out, list.as_deref())?;
    batch::summary::write(&a.out, &rows)?;
    print!("{}", batch::summary::markdown(&rows));
    let not_done = batch::summary::not_done(&rows);
    if not_done.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        for (name, why) in &not_done {
            eprintln!("rfslam: {name}: {why}");
        }
        Ok(ExitCode::from(3))
    }
}

pub(super) fn run_pipeline(a: RunArgs) -> Result<()> {
    let config = a.pipeline.config()?;
    rfslam::io::output::check_output_dir(&a.out)?;
    let model = a
        .model
        .as_deref()
        .map(rfslam::stages::model::VarianceModel::load)
        .transpose()?;
    let read = std::time::Instant::now();
    let ds = open_dataset(&a.dataset, false)?;
    let read = read.elapsed().as_secs_f64();
    let opts = rfslam::pipeline::PipelineOptions {
        config: config.clone(),
        model,
        progress: rfslam::pipeline::progress::Progress::for_stderr(&ds.name, a.verbose),
        input_fingerprint: None,
        ..Default::default()
    };
    let r = rfslam::pipeline::run(&ds, &opts)?;
    for w in &r.warnings {
        eprintln!("rfslam: warning: {w}");
    }
    let write = std::time::Instant::now();
    rfslam::run_folder::write_run(&r, &ds, &a.out, &a.output.options())?;
    let write = write.elapsed().as_secs_f64();
    print!("{}", r.full_report(&ds.name, Some([read, write])));
    println!("wrote {}", a.out.display());
    Ok(())
}

pub(super) fn run_config(a: ConfigArgs) -> Result<()> {
    use rfslam::config::StartProtocol;
    let mut c = load_config(a.config.as_deref())?;
    if let Some(p) = a.protocol.as_deref() {
        let p = match p {
            "anchored" => StartProtocol::Anchored,
            "unknown" => StartProtocol::Unknown,
            "seeded" => StartProtocol::Seeded,
            _ => StartProtocol::Common,
        };
        c = c.for_protocol(p);
        c.validate()?;
    }
    if a.print || a.config.is_none() || a.protocol.is_some() {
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

pub(super) fn run_eval(a: EvalArgs) -> Result<()> {
    let ds = open_dataset(&a.dataset, false)?;
    let (tracks, estimate, logs) = rfslam::run_folder::read_run(&a.estimate, &ds)?;
    // A user with ground truth but no trajectory is left out of every figure: say so.
    let absent: Vec<&str> = (ds.users.iter().enumerate())
        .filter(|(u, log)| !logs.contains(u) && !log.ground_truth.is_empty())
        .map(|(_, log)| log.name.as_str())
        .collect();
    if !absent.is_empty() {
        eprintln!(
            "rfslam: warning: {} user(s) with ground truth have no trajectory in {} (left out by the run, or removed), so the figures leave them out: {}",
            absent.len(),
            a.estimate.join("trajectories").display(),
            absent.join(" ")
        );
    }
    let logs = ds.logs_of(&logs);
    let protocol = rfslam::run_folder::run_protocol(&a.estimate)?;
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
    if let Some(d) = a.rpe_delta.iter().find(|d| !(d.is_finite() && **d > 0.0)) {
        return Err(Error::Options(format!(
            "--rpe-delta {d}: a distance must be positive"
        )));
    }
    let Some(acc) = rfslam::stages::evaluate::accuracy(&tracks, &estimate, &logs, align) else {
        return Err(Error::Invalid(format!(
            "{}: no ground truth at the estimate's times",
            a.dataset.display()
        )));
    };
    let relative = rfslam::stages::evaluate::relative::relative_errors(
        &tracks,
        &estimate,
        &logs,
        &acc,
        &a.rpe_delta,
    );
    if a.json {
        let all = serde_json::json!({ "absolute": acc, "relative": relative });
        println!(
            "{}",
            serde_json::to_string_pretty(&all).map_err(|e| Error::Invalid(e.to_string()))?
        );
    } else {
        print!("{}", acc.table());
        println!("\nrelative pose error over travelled distances (evo's RPE, world frame):");
        print!("{}", rfslam::stages::evaluate::relative::table(&relative));
    }
    Ok(())
}

pub(super) fn run_sweep(a: SweepArgs) -> Result<()> {
    use rfslam::commands::experiments::sweep;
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
        grid.push((*p, values));
    }
    let config = a.pipeline.config()?;
    rfslam::io::output::check_output_dir(&a.out)?;
    let ds = open_dataset(&a.dataset, false)?;
    let rows = sweep::sweep(&ds, &config, &grid, std::io::stderr().is_terminal())?;
    let table = sweep::markdown(&rows);
    rfslam::io::output::write_dir_atomically(&a.out, |dir| {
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

/// `--jobs`: 0 would run nothing at once, so it is an error rather than read as 1.
fn at_least_one(v: &str) -> std::result::Result<usize, String> {
    match v.parse::<usize>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}
