//! `rfslam demo`: the paper's experiment on a simulated building (nobody has its data): four users with
//! Tango-like odometry and with step-counter PDR, the whole pipeline with the paper's parameters for
//! both, and the accuracy table of the paper (C-SLAM-RF against raw odometry). Everything is written into
//! one folder: the dataset, each run's outputs and plots, and `summary.md`.
use crate::config::{Config, MotionSource};
use crate::error::Result;
use crate::io::output::write_dir_atomically;
use crate::pipeline::{run as run_pipeline, PipelineOptions};
use crate::run_folder::write_run as write_outputs;
use crate::simulate::{simulate, SimConfig};
use crate::stages::evaluate::ErrorStats;
use std::fmt::Write as _;
use std::path::Path;

/// One odometry kind's result.
#[derive(Clone, Debug)]
pub struct DemoRun {
    /// The odometry kind: Tango-like or the step counter.
    pub source: MotionSource,
    /// Errors of the estimate at the ground-truth samples, m.
    pub estimate: ErrorStats,
    /// Errors of the raw odometry at the same samples, m.
    pub odometry: ErrorStats,
    /// Fingerprint loops kept.
    pub fingerprint_loops: usize,
    /// Turning loops kept.
    pub turning_loops: usize,
    /// The pipeline's time, s.
    pub seconds: f64,
    /// The estimate aligned with one scale as well, and that scale (`Accuracy::estimate_scaled`).
    pub scaled: Option<crate::stages::evaluate::ScaledAccuracy>,
}

impl DemoRun {
    /// Error reduction of the mean, percent.
    pub fn reduction(&self) -> f64 {
        100.0 * (1.0 - self.estimate.mean / self.odometry.mean)
    }
}

/// Simulates, runs both odometry kinds, writes everything into `out` (which must not exist or be empty)
/// and returns the results with the summary table.
pub fn run(out: &Path, sim: &SimConfig, backend: &str) -> Result<(Vec<DemoRun>, String)> {
    let ds = simulate(sim);
    let mut runs = Vec::new();
    let mut table = String::new();
    write_dir_atomically(out, |dir| {
        let made = format!("# rfslam demo\n{}", sim.to_toml());
        crate::dataset::format::write_dataset_with(
            &ds,
            &dir.join("dataset"),
            &[("simulation.toml", made)],
        )?;
        for (source, name) in [(MotionSource::Tango, "tango"), (MotionSource::Step, "step")] {
            let mut config = Config::default();
            config.motion.source = source;
            config.solver.backend = backend.into();
            let r = run_pipeline(
                &ds,
                &PipelineOptions {
                    config: config.clone(),
                    ..Default::default()
                },
            )?;
            write_outputs(&r, &ds, &dir.join(name), &Default::default())?;
            let a = r
                .evaluation
                .accuracy
                .as_ref()
                .expect("the simulation has ground truth");
            runs.push(DemoRun {
                source,
                estimate: a.estimate,
                odometry: a.odometry,
                fingerprint_loops: r.counts.fingerprint_loops,
                turning_loops: r.counts.turning_loops,
                seconds: r.times.total,
                scaled: a.estimate_scaled.clone(),
            });
        }
        table = summary(sim, &ds, &runs);
        std::fs::write(dir.join("summary.md"), &table)
            .map_err(|e| crate::error::Error::io(dir.join("summary.md"), e))
    })?;
    Ok((runs, table))
}

/// How the summary names an odometry kind.
fn kind_name(source: MotionSource) -> &'static str {
    match source {
        MotionSource::Tango => "Tango-like",
        _ => "step counter",
    }
}

fn summary(sim: &SimConfig, ds: &crate::dataset::Dataset, runs: &[DemoRun]) -> String {
    let mut s = format!(
        "rfslam demo: simulated building {} m x {} m, {} users, {} scans, {} access points (seed {})\n\n",
        sim.width,
        sim.height,
        ds.users.len(),
        ds.num_scans(),
        sim.access_points,
        sim.seed
    );
    s += "| odometry | estimate | mean +/- std (m) | max / median (m) | RMSE (m) | loops (fingerprint / turning) | error reduction |\n";
    s += "|---|---|---|---|---|---|---|\n";
    for r in runs {
        let kind = kind_name(r.source);
        let (e, o) = (&r.estimate, &r.odometry);
        let _ = writeln!(
            s,
            "| {kind} | C-SLAM-RF | {:.2} +/- {:.2} | {:.2} / {:.2} | {:.2} | {} / {} | {:.1} % |",
            e.mean,
            e.std,
            e.max,
            e.median,
            e.rmse,
            r.fingerprint_loops,
            r.turning_loops,
            r.reduction()
        );
        let _ = writeln!(
            s,
            "| {kind} | raw odometry | {:.2} +/- {:.2} | {:.2} / {:.2} | {:.2} | | |",
            o.mean, o.std, o.max, o.median, o.rmse
        );
    }
    let scaled: Vec<String> = runs
        .iter()
        .filter_map(|r| {
            let sc = r.scaled.as_ref()?;
            Some(format!(
                "{} {:.2} m (the map scaled by {:.3})",
                kind_name(r.source),
                sc.errors.mean,
                sc.scale
            ))
        })
        .collect();
    if !scaled.is_empty() {
        let _ = writeln!(
            s,
            "\nAligned with one scale as well (a diagnostic: from a common start nothing observes the map's scale): {}.",
            scaled.join(", ")
        );
    }
    s += "\nPaper (real data, 4 users), fingerprint loops: Tango 0.77 +/- 0.46 vs odometry 8.03 +/- 7.80 (90.4 %); step counter 5.19 +/- 3.48 vs 15.39 +/- 7.89 (66.3 %). With its turning loops (w = 40, theta_f = 0.5): 0.60 and 4.76 m.\n";
    s += "\nPictures: `tango/plots/` and `step/plots/`: `all_users.svg` (the estimate over the floor plan with its loops), `loops.svg` (each loop between its ends' true places, coloured by how far apart they were), `errors.svg` (the distribution of the position errors beside the raw odometry's), `variance_model.svg` (the learned var(d|s)) and one plot per user.\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn demo_writes_everything_and_beats_odometry() {
        let out = std::env::temp_dir().join(format!("rfslam-demo-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&out);
        // What `rfslam demo` runs.
        let sim = SimConfig::default();
        let (runs, table) = run(&out, &sim, "rust").unwrap();
        eprintln!("{table}");
        for f in [
            "dataset/user1/wifi.csv",
            "dataset/simulation.toml",
            "dataset/walls.csv",
            "tango/report.json",
            "step/report.json",
            "tango/plots/all_users.svg",
            "step/plots/errors.svg",
            "summary.md",
        ] {
            assert!(out.join(f).is_file(), "{f} missing");
        }
        assert_eq!(runs.len(), 2);
        // Measured 84.8 % and 72.9 % (docs/SIMULATOR.md); the paper reports 90.4 % and 66.3 %.
        assert!(runs[0].reduction() > 80.0, "{}", runs[0].reduction());
        assert!(runs[1].reduction() > 68.0, "{}", runs[1].reduction());
        // The scale diagnostic: measured 0.67 m with the map scaled by 0.983 (Tango-like, seed 1), below
        // the rigidly aligned 1.04 m.
        let scaled = runs[0].scaled.as_ref().unwrap();
        assert!(scaled.errors.mean < runs[0].estimate.mean, "{scaled:?}");
        assert!((scaled.scale - 0.983).abs() < 0.005, "{}", scaled.scale);
        assert!(
            table.contains("Tango-like 0.67 m (the map scaled by 0.983)"),
            "{table}"
        );
        assert!(
            run(&out, &sim, "rust").is_err(),
            "the folder is not overwritten"
        );
        std::fs::remove_dir_all(&out).unwrap();
    }
}
