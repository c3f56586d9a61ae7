//! `rfslam run`, `batch`, `config`, `eval` and `sweep`: the pipeline on datasets.
use clap::Args;
use rfslam::error::{Error, Result};
use std::io::IsTerminal;
use std::path::PathBuf;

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
}

#[derive(Args)]
pub(super) struct BatchArgs {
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
pub(super) struct ConfigArgs {
    /// Print the configuration as commented TOML.
    #[arg(long)]
    print: bool,
    /// A configuration file to check and print merged over the defaults.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Print it as a run under this start protocol uses it, the keys left unset filled in (common,
    /// anchored or unknown; a run under `auto` prints the protocol it chose).
    #[arg(long, value_parser = ["common", "anchored", "unknown"])]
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

pub(super) fn run_batch(a: BatchArgs) -> Result<()> {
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

pub(super) fn run_pipeline(a: RunArgs) -> Result<()> {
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
    rfslam::run_folder::write_run(&r, &ds, &a.out)?;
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
    let logs: Vec<&rfslam::dataset::UserLog> = logs.iter().map(|&i| &ds.users[i]).collect();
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
    let Some(acc) = rfslam::evaluate::accuracy(&tracks, &estimate, &logs, align) else {
        return Err(Error::Invalid(format!(
            "{}: no ground truth at the estimate's times",
            a.dataset.display()
        )));
    };
    let relative =
        rfslam::evaluate::relative::relative_errors(&tracks, &estimate, &logs, &acc, &a.rpe_delta);
    if a.json {
        let all = serde_json::json!({ "absolute": acc, "relative": relative });
        println!(
            "{}",
            serde_json::to_string_pretty(&all).map_err(|e| Error::Invalid(e.to_string()))?
        );
    } else {
        print!("{}", acc.table());
        println!("\nrelative pose error over travelled distances (evo's RPE, world frame):");
        print!("{}", rfslam::evaluate::relative::table(&relative));
    }
    Ok(())
}

pub(super) fn run_sweep(a: SweepArgs) -> Result<()> {
    use rfslam::experiments::sweep::{self, Param};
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
