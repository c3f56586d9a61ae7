//! `rfslam sweep`: the pipeline over a grid of parameter settings (the paper's Tables of theta_r,
//! theta_s, r, w and theta_f), with one row per setting: accuracy (mean +/- std, max / median), number of
//! constraints, MACs per fingerprint and loop-detection time. Settings run in parallel.
use crate::config::Config;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::pipeline::{run, PipelineOptions};
use crate::plot::{Series, XyPlot};
use rayon::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;

/// A sweepable parameter, by the paper's name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Param {
    /// theta_r: the RSS threshold, dBm (`fingerprint.rss_threshold`).
    ThetaR,
    /// theta_s: the loop candidates' similarity threshold (`loops.similarity_threshold`).
    ThetaS,
    /// r: the variance model's bin width (`model.bin_size`).
    R,
    /// w: the turning window, poses (`turning.window`).
    W,
    /// theta_f: the ICP fitness threshold, m^2 (`turning.fitness_threshold`).
    ThetaF,
}

impl Param {
    fn apply(self, c: &mut Config, v: f64) -> Result<()> {
        match self {
            Param::ThetaR => c.fingerprint.rss_threshold = Some(v),
            Param::ThetaS => c.loops.paper.similarity_threshold = v,
            Param::R => c.model.bin_size = v,
            Param::W => {
                if v < 0.0 || v.fract() != 0.0 {
                    return Err(Error::Options(format!(
                        "w must be a whole number of poses, got {v}"
                    )));
                }
                c.turning.window = v as usize
            }
            Param::ThetaF => c.turning.fitness_threshold = v,
        }
        c.validate()
            .map_err(|e| Error::Options(format!("{} = {v}: {e}", self.name())))
    }
}

/// One setting's result.
#[derive(Clone, Debug, Serialize)]
pub struct SweepRow {
    /// The setting: each swept parameter's value.
    pub setting: Vec<(Param, f64)>,
    /// Mean error of the estimate at the ground-truth samples, m.
    pub mean: f64,
    /// Standard deviation of those errors, m.
    pub std: f64,
    /// Largest of those errors, m.
    pub max: f64,
    /// Median of those errors, m.
    pub median: f64,
    /// Fingerprint loops kept.
    pub fingerprint_loops: usize,
    /// Turning loops kept.
    pub turning_loops: usize,
    /// Turns detected, all tracks'.
    pub turns: usize,
    /// Mean number of access points (MACs) in a node's fingerprint.
    pub macs_per_fingerprint: f64,
    /// Time finding the loop candidates, s.
    pub loop_detection_seconds: f64,
    /// Time of the turning matching, s.
    pub turning_seconds: f64,
    /// Mean error of the raw odometry at the same samples, m.
    pub odometry_mean: f64,
    /// The estimate's mean error aligned with one scale as well, and that scale (a diagnostic,
    /// `Accuracy::estimate_scaled`; none without an alignment).
    pub scaled_mean: Option<f64>,
    /// The similarity transform's scale.
    pub scale: Option<f64>,
}

/// Runs every combination of the values (the first parameter varies slowest); `progress`: count the
/// settings done on a terminal.
pub fn sweep(
    ds: &Dataset,
    base: &Config,
    grid: &[(Param, Vec<f64>)],
    progress: bool,
) -> Result<Vec<SweepRow>> {
    if grid.is_empty() || grid.iter().any(|(_, v)| v.is_empty()) {
        return Err(Error::Options(
            "sweep needs at least one parameter with values".into(),
        ));
    }
    let mut settings: Vec<Vec<(Param, f64)>> = vec![Vec::new()];
    for (p, values) in grid {
        settings = settings
            .into_iter()
            .flat_map(|s| {
                values
                    .iter()
                    .map(move |&v| [s.clone(), vec![(*p, v)]].concat())
            })
            .collect();
    }
    let configs: Vec<Config> = settings
        .iter()
        .map(|s| {
            let mut c = base.clone();
            for &(p, v) in s {
                p.apply(&mut c, v)?;
            }
            Ok(c)
        })
        .collect::<Result<_>>()?;
    let counter = crate::pipeline::progress::Counter::start(progress, "sweep", settings.len());
    let rows = settings
        .par_iter()
        .zip(configs.par_iter())
        .map(|(s, c)| {
            let r = run(
                ds,
                &PipelineOptions {
                    config: c.clone(),
                    ..Default::default()
                },
            )?;
            let a = r.evaluation.accuracy.as_ref().ok_or_else(|| {
                Error::Invalid("the dataset has no ground truth to sweep against".into())
            })?;
            Ok(SweepRow {
                setting: s.clone(),
                mean: a.estimate.mean,
                std: a.estimate.std,
                max: a.estimate.max,
                median: a.estimate.median,
                fingerprint_loops: r.counts.fingerprint_loops,
                turning_loops: r.counts.turning_loops,
                turns: r.counts.turns_detected,
                macs_per_fingerprint: r.counts.mean_aps_per_fingerprint,
                loop_detection_seconds: r.times.loop_detection,
                turning_seconds: r.times.turning_matching,
                odometry_mean: a.odometry.mean,
                scaled_mean: a.estimate_scaled.as_ref().map(|x| x.errors.mean),
                scale: a.estimate_scaled.as_ref().map(|x| x.scale),
            })
        })
        .inspect(|_| counter.tick())
        .collect();
    counter.finish();
    rows
}

fn label(s: &[(Param, f64)]) -> String {
    s.iter()
        .map(|(p, v)| format!("{} = {v}", p.name()))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The paper's table layout, in markdown.
pub fn markdown(rows: &[SweepRow]) -> String {
    let mut s = String::from("| setting | mean +/- std (m) | max / median (m) | constraints (fingerprint / turning) | turns | MACs per fingerprint | loop detection (s) | turning matching (s) |\n|---|---|---|---|---|---|---|---|\n");
    for r in rows {
        let _ = writeln!(
            s,
            "| {} | {:.2} +/- {:.2} | {:.2} / {:.2} | {} / {} | {} | {:.2} | {:.3} | {:.3} |",
            label(&r.setting),
            r.mean,
            r.std,
            r.max,
            r.median,
            r.fingerprint_loops,
            r.turning_loops,
            r.turns,
            r.macs_per_fingerprint,
            r.loop_detection_seconds,
            r.turning_seconds
        );
    }
    if let Some(r) = rows.first() {
        let _ = writeln!(s, "| raw odometry | {:.2} | | | | | | |", r.odometry_mean);
    }
    s
}

/// The figures of `sweep.csv` after the swept parameters, one column each.
pub const SWEEP_FIELDS: [&str; 13] = [
    "mean",
    "std",
    "max",
    "median",
    "fingerprint_loops",
    "turning_loops",
    "turns",
    "macs_per_fingerprint",
    "loop_detection_seconds",
    "turning_seconds",
    "odometry_mean",
    "scaled_mean",
    "scale",
];

/// One row per setting: the swept parameters' values, then `SWEEP_FIELDS`.
pub fn csv(rows: &[SweepRow]) -> String {
    let params: Vec<&str> = rows
        .first()
        .map(|r| r.setting.iter().map(|(p, _)| p.name()).collect())
        .unwrap_or_default();
    let header: Vec<&str> = params.into_iter().chain(SWEEP_FIELDS).collect();
    let opt = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
    let records = rows.iter().map(|r| {
        let figures = [
            r.mean.to_string(),
            r.std.to_string(),
            r.max.to_string(),
            r.median.to_string(),
            r.fingerprint_loops.to_string(),
            r.turning_loops.to_string(),
            r.turns.to_string(),
            r.macs_per_fingerprint.to_string(),
            r.loop_detection_seconds.to_string(),
            r.turning_seconds.to_string(),
            r.odometry_mean.to_string(),
            opt(r.scaled_mean),
            opt(r.scale),
        ];
        let setting = r.setting.iter().map(|(_, v)| v.to_string());
        setting.chain(figures).collect()
    });
    crate::io::output::csv_table(&header, records)
}

/// Mean error against the first parameter, one line per value of the others.
pub fn plot(rows: &[SweepRow]) -> String {
    let Some(first) = rows.first() else {
        return XyPlot::default().render();
    };
    let p0 = first.setting[0].0;
    let mut lines: Vec<(String, Vec<[f64; 2]>)> = Vec::new();
    for r in rows {
        let key = label(&r.setting[1..]);
        let pt = [r.setting[0].1, r.mean];
        match lines.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(pt),
            None => lines.push((key, vec![pt])),
        }
    }
    let mut plot = XyPlot {
        title: format!("mean position error against {}", p0.name()),
        x_label: p0.name().into(),
        y_label: "mean error (m)".into(),
        ..Default::default()
    };
    for (k, (key, mut pts)) in lines.into_iter().enumerate() {
        pts.sort_by(|a, b| a[0].total_cmp(&b[0]));
        let name = if key.is_empty() {
            "C-SLAM-RF".to_string()
        } else {
            key
        };
        plot.lines.push(Series::new(
            &name,
            crate::plot::PALETTE[k % crate::plot::PALETTE.len()],
            pts,
        ));
    }
    plot.render()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulate::{simulate, SimConfig};

    #[test]
    fn grid_of_two_parameters() {
        let ds = simulate(&SimConfig {
            users: 2,
            duration: 200.0,
            ..Default::default()
        });
        let mut base = Config::default();
        base.solver.backend = "rust".into();
        base.motion.source = crate::config::MotionSource::Tango;
        let rows = sweep(
            &ds,
            &base,
            &[
                (Param::ThetaR, vec![-80.0, -60.0]),
                (Param::ThetaS, vec![0.7, 0.9]),
            ],
            false,
        )
        .unwrap();
        assert_eq!(rows.len(), 4);
        assert_eq!(
            rows[1].setting,
            vec![(Param::ThetaR, -80.0), (Param::ThetaS, 0.9)]
        );
        // A stricter RSS threshold keeps fewer APs; a stricter similarity fewer loops.
        assert!(rows[0].macs_per_fingerprint > rows[2].macs_per_fingerprint);
        assert!(rows[0].fingerprint_loops > rows[1].fingerprint_loops);
        assert!(markdown(&rows).contains("| theta_r = -80, theta_s = 0.9 |"));
        assert_eq!(csv(&rows).lines().count(), 5);
        // Every row carries the scale diagnostic (a common start: aligned), and the CSV its columns.
        assert!(rows
            .iter()
            .all(|r| r.scaled_mean.is_some_and(|m| m > 0.0) && r.scale.is_some_and(|s| s > 0.0)));
        assert!(csv(&rows)
            .lines()
            .next()
            .unwrap()
            .ends_with(",odometry_mean,scaled_mean,scale"));
        assert!(plot(&rows).contains("theta_s = 0.7"));
        assert!(sweep(&ds, &base, &[(Param::W, vec![2.5])], false).is_err());
        assert!(Param::from_name("theta_x").is_none());
    }
}

rfslam_graph::names!(Param, "sweep parameter" { ThetaR => "theta_r", ThetaS => "theta_s", R => "r", W => "w", ThetaF => "theta_f" });
crate::value_enum!(Param);
