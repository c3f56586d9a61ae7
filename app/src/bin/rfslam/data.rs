//! `rfslam simulate`, `convert` and `pdr`: datasets made, converted and dead-reckoned.
use clap::{Args, ValueEnum};
use rfslam::error::{Error, Result};
use std::path::PathBuf;

use super::{open_dataset, same_file};

#[derive(Args)]
pub(super) struct SimulateArgs {
    /// Output folder (must not exist or be empty).
    #[arg(long)]
    out: PathBuf,
    /// A simulation config (TOML with the fields of docs/SIMULATOR.md's model, and optionally `preset =
    /// "paper"` or `"real"`; missing fields keep the preset's values). The options below override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Named settings the config's fields are laid over: paper (calibrated to the paper's building) or
    /// real (its radio as hard as real phone WiFi, docs/SIMULATOR.md) [default: the config's, or paper].
    #[arg(long)]
    preset: Option<String>,
    /// Write the scan cache's re-reports into the scans (as `rfslam convert --keep-cached` keeps them;
    /// only with a cache, as the real preset has).
    #[arg(long)]
    keep_cached: bool,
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
    #[arg(long, value_enum, default_value_t = WrittenMotion::Both)]
    pdr: WrittenMotion,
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
pub(super) struct ConvertArgs {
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
pub(super) struct PdrArgs {
    /// Input dataset with ground truth.
    input: PathBuf,
    /// Step length model.
    #[arg(long, value_enum, default_value_t = StepModel::Fixed)]
    step_model: StepModel,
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

pub(super) fn run_simulate(a: SimulateArgs) -> Result<()> {
    let preset = a
        .preset
        .as_deref()
        .map(str::parse::<rfslam::simulate::Preset>)
        .transpose()
        .map_err(|m| Error::Options(format!("--preset: {m}")))?;
    let base = match &a.config {
        Some(path) => rfslam::simulate::SimConfig::load_over(path, preset)?,
        None => preset.unwrap_or(rfslam::simulate::Preset::Paper).config(),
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
        keep_cached: a.keep_cached || base.keep_cached,
        ..base
    };
    cfg.validate().map_err(|m| {
        Error::Options(format!(
            "simulation: {}",
            rfslam::dataset::limits::short_numbers(&m)
        ))
    })?;
    let (tango, step) = match a.pdr {
        WrittenMotion::Both => (true, true),
        WrittenMotion::Tango => (true, false),
        WrittenMotion::Step => (false, true),
    };
    let (mut ds, truth) = rfslam::simulate::simulate_with_truth(&cfg);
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
        "# rfslam simulate{}{}, motion written: {}\n{}",
        a.preset
            .as_ref()
            .map(|p| format!(" --preset {p}"))
            .unwrap_or_default(),
        a.config
            .as_ref()
            .map(|p| format!(" --config {}", p.display()))
            .unwrap_or_default(),
        a.pdr.to_possible_value().expect("named").get_name(),
        cfg.to_toml()
    );
    rfslam::dataset::format::write_dataset_with(&ds, &a.out, &[("simulation.toml", made)])?;
    println!(
        "simulated {} users, {} scans -> {}",
        ds.users.len(),
        ds.num_scans(),
        a.out.display()
    );
    let logged = truth.fresh_entries + truth.cached_entries;
    if truth.cached_entries > 0 {
        println!(
            "scan cache: {:.1} % of the {logged} entries a phone would log are re-reports ({})",
            100.0 * truth.cached_entries as f64 / logged as f64,
            if cfg.keep_cached {
                "written into the scans"
            } else {
                "left out, as rfslam's ILC reader drops them; --keep-cached writes them"
            }
        );
    }
    Ok(())
}

pub(super) fn run_convert(a: ConvertArgs) -> Result<()> {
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

pub(super) fn run_pdr(a: PdrArgs) -> Result<()> {
    use rfslam::stages::motion::{Pdr, StepLength};
    let step_length = match a.step_model {
        StepModel::Fixed => StepLength::Fixed {
            metres: a.step_length,
        },
        StepModel::Weinberg => StepLength::Weinberg {
            k: a.weinberg_k,
            min: 0.3,
            max: 1.2,
        },
    };
    let flag = match a.step_model {
        StepModel::Fixed => "--step-length",
        StepModel::Weinberg => "--weinberg-k",
    };
    (step_length.validate()).map_err(|e| Error::Options(format!("{flag}: {e}")))?;
    let ds = open_dataset(&a.input, false)?;
    let mut pdr = Pdr {
        step_length,
        ..Default::default()
    };
    if a.building_axes {
        let m = rfslam::config::MotionConfig::default();
        match rfslam::stages::evaluate::learn_building_axes(
            &ds,
            &pdr,
            m.axis_gate,
            m.axis_min_strength,
        ) {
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
    let ev = rfslam::stages::evaluate::pdr_at_waypoints(&ds, &pdr);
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
        rfslam::io::output::write_file_atomically(path, text.as_bytes())?;
    }
    Ok(())
}

/// Which motion `rfslam simulate` writes.
#[derive(Clone, Copy, clap::ValueEnum)]
pub(super) enum WrittenMotion {
    /// odometry.csv.
    Tango,
    /// accelerometer.csv and heading.csv.
    Step,
    /// Both.
    Both,
}

/// The step length model of `rfslam pdr`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub(super) enum StepModel {
    /// --step-length metres every step.
    Fixed,
    /// Weinberg's K (a_max - a_min)^(1/4), with --weinberg-k.
    Weinberg,
}
