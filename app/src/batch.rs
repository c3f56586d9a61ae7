//! Many datasets in one go (offline reprocessing of many buildings): each runs through the pipeline as
//! `rfslam run` would and gets its own output folder; one that fails is reported and the others go on. A
//! summary table lists every dataset's outcome in the order given.
use crate::config::Config;
use crate::dataset::{ilc::IlcOptions, Dataset};
use crate::error::{Error, Result};
use crate::evaluate::ErrorStats;
use crate::model::VarianceModel;
use crate::pipeline::{self, PipelineOptions};
use crate::run_folder::write_run as write_outputs;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// What every dataset is run with.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    pub config: Config,
    /// One variance model for every dataset instead of training on each.
    pub model: Option<VarianceModel>,
    /// Datasets run at once (each run is parallel inside too); at least 1.
    pub jobs: usize,
    /// Count the datasets done on a terminal.
    pub progress: bool,
}

/// The figures of a dataset that ran.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchFigures {
    pub users: usize,
    pub nodes: usize,
    pub fingerprint_loops: usize,
    pub turning_loops: usize,
    /// Links between one phone's consecutive walks (`[chain]`).
    pub chain_links: usize,
    /// Under anchored starts: walks with no waypoint localised on the anchored walks' map.
    pub localized: usize,
    /// Under unknown starts: walks placed and walks usable.
    pub placed: Option<(usize, usize)>,
    /// Against ground truth, when the dataset has it: the estimate and the raw odometry.
    pub accuracy: Option<(ErrorStats, ErrorStats)>,
    /// Seconds of the pipeline (reading and writing excluded).
    pub seconds: f64,
    pub warnings: usize,
}

/// One dataset's line of the summary.
#[derive(Clone, Debug)]
pub struct BatchRow {
    /// Its output folder's name inside the batch's.
    pub name: String,
    pub input: PathBuf,
    /// The figures, or why it failed.
    pub outcome: std::result::Result<BatchFigures, String>,
}

/// Output folder names: each input's last path component, with its parent's in front when two inputs
/// share it (`site1_F4`), and a number after when even that repeats.
pub fn names(inputs: &[PathBuf]) -> Vec<String> {
    let part = |p: &Path, n: usize| -> String {
        let comps: Vec<String> = p
            .components()
            .filter_map(|c| match c {
                std::path::Component::Normal(s) => Some(s.to_string_lossy().into_owned()),
                _ => None,
            })
            .collect();
        let start = comps.len().saturating_sub(n);
        let safe = crate::run_folder::safe(&comps[start..].join("_"));
        if safe.is_empty() || safe.starts_with('.') {
            format!("dataset{safe}")
        } else {
            safe
        }
    };
    let short: Vec<String> = inputs.iter().map(|p| part(p, 1)).collect();
    let mut names: Vec<String> = inputs
        .iter()
        .zip(&short)
        .map(|(p, s)| {
            if short.iter().filter(|t| *t == s).count() > 1 {
                part(p, 2)
            } else {
                s.clone()
            }
        })
        .collect();
    let mut seen = std::collections::BTreeMap::<String, usize>::new();
    for n in &mut names {
        let k = seen.entry(n.clone()).or_insert(0);
        *k += 1;
        if *k > 1 {
            n.push_str(&format!("-{k}"));
        }
    }
    names
}

/// Reads, runs and writes one dataset into `out`.
fn run_one(input: &Path, out: &Path, opts: &BatchOptions) -> Result<BatchFigures> {
    let ds = Dataset::open(input, &IlcOptions::default())?;
    let popts = PipelineOptions {
        config: opts.config.clone(),
        model: opts.model.clone(),
        progress: false,
    };
    let r = pipeline::run(&ds, &popts)?;
    write_outputs(&r, &ds, out)?;
    // What `rfslam run` prints to the terminal goes beside the outputs here.
    let warnings: Vec<&String> = ds.warnings.iter().chain(&r.warnings).collect();
    if !warnings.is_empty() {
        let path = out.join("warnings.txt");
        let text: String = warnings.iter().map(|w| format!("{w}\n")).collect();
        std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    }
    Ok(BatchFigures {
        users: r.counts.users,
        nodes: r.counts.nodes,
        fingerprint_loops: r.counts.fingerprint_loops,
        turning_loops: r.counts.turning_loops,
        chain_links: r.counts.chain_links,
        localized: r.counts.localized_walks,
        placed: r.placement.as_ref().map(|p| (p.placed(), p.offsets.len())),
        // The raw odometry as measured (with `motion.building_axes` the snapped one is not the baseline).
        accuracy: r.accuracy.as_ref().map(|a| {
            (
                a.estimate,
                a.odometry_measured_headings.unwrap_or(a.odometry),
            )
        }),
        seconds: r.times.total,
        warnings: warnings.len(),
    })
}

/// Runs every input into `out/<name>/` and writes `out/summary.md`, `summary.csv` and `summary.svg`; `out` must not
/// exist or be empty and appears whole at the end. Fails only when `out` cannot be written: a dataset's
/// failure (or a panic in its run) is its row's outcome.
pub fn run_batch(inputs: &[PathBuf], opts: &BatchOptions, out: &Path) -> Result<Vec<BatchRow>> {
    if inputs.is_empty() {
        return Err(Error::Invalid("batch: no dataset given".into()));
    }
    let names = names(inputs);
    let mut rows = Vec::new();
    crate::output::write_dir_atomically(out, |dir| {
        let next = AtomicUsize::new(0);
        let done: Mutex<Vec<Option<BatchRow>>> = Mutex::new(vec![None; inputs.len()]);
        let counter = pipeline::progress::Counter::start(opts.progress, "batch", inputs.len());
        std::thread::scope(|s| {
            for _ in 0..opts.jobs.clamp(1, inputs.len()) {
                s.spawn(|| loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= inputs.len() {
                        break;
                    }
                    let target = dir.join(&names[k]);
                    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                        run_one(&inputs[k], &target, opts)
                    }));
                    let outcome = match outcome {
                        Ok(Ok(f)) => Ok(f),
                        Ok(Err(e)) => Err(e.to_string()),
                        Err(_) => Err(format!(
                            "{}: internal error (a panic, please report it)",
                            inputs[k].display()
                        )),
                    };
                    counter.tick();
                    done.lock().expect("no panic holds the lock")[k] = Some(BatchRow {
                        name: names[k].clone(),
                        input: inputs[k].clone(),
                        outcome,
                    });
                });
            }
        });
        counter.finish();
        rows = done
            .into_inner()
            .expect("no panic holds the lock")
            .into_iter()
            .flatten()
            .collect();
        for (name, text) in [
            ("summary.md", markdown(&rows)),
            ("summary.csv", csv(&rows)),
            ("summary.svg", plot(&rows)),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
        }
        Ok(())
    })?;
    Ok(rows)
}

fn placed(f: &BatchFigures) -> String {
    f.placed
        .map(|(p, n)| format!("{p} of {n}"))
        .unwrap_or_default()
}

/// The summary as a markdown table.
pub fn markdown(rows: &[BatchRow]) -> String {
    let mut s = String::from(
        "| dataset | status | users | nodes | loops (fingerprint / turning) | chain links | walks localised | walks placed | C-SLAM-RF mean / median / RMSE (m) | raw odometry mean / median / RMSE (m) | seconds |\n|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        match &r.outcome {
            Ok(f) => {
                let acc =
                    |e: &ErrorStats| format!("{:.2} / {:.2} / {:.2}", e.mean, e.median, e.rmse);
                let (est, odo) = f
                    .accuracy
                    .as_ref()
                    .map(|(e, o)| (acc(e), acc(o)))
                    .unwrap_or_else(|| ("no ground truth".into(), String::new()));
                let _ = writeln!(
                    s,
                    "| {} | ok{} | {} | {} | {} / {} | {} | {} | {} | {} | {} | {:.2} |",
                    r.name,
                    if f.warnings > 0 {
                        format!(
                            " ({} warning{})",
                            f.warnings,
                            if f.warnings == 1 { "" } else { "s" }
                        )
                    } else {
                        String::new()
                    },
                    f.users,
                    f.nodes,
                    f.fingerprint_loops,
                    f.turning_loops,
                    f.chain_links,
                    f.localized,
                    placed(f),
                    est,
                    odo,
                    f.seconds
                );
            }
            Err(e) => {
                let _ = writeln!(
                    s,
                    "| {} | failed: {} | | | | | | | | | |",
                    r.name,
                    e.replace('|', "\\|")
                );
            }
        }
    }
    s
}

/// The datasets' mean errors beside their raw odometry's (those with ground truth).
pub fn plot(rows: &[BatchRow]) -> String {
    let measured: Vec<(&str, &ErrorStats, &ErrorStats)> = rows
        .iter()
        .filter_map(|r| {
            let (e, o) = r.outcome.as_ref().ok()?.accuracy.as_ref()?;
            Some((r.name.as_str(), e, o))
        })
        .collect();
    crate::plot::BarPlot {
        title: "mean position error per dataset".into(),
        x_label: "mean error (m)".into(),
        categories: measured.iter().map(|m| m.0.to_string()).collect(),
        series: vec![
            (
                "C-SLAM-RF".into(),
                "#1f77b4".into(),
                measured.iter().map(|m| m.1.mean).collect(),
            ),
            (
                "raw odometry".into(),
                "#7f7f7f".into(),
                measured.iter().map(|m| m.2.mean).collect(),
            ),
        ],
    }
    .render()
}

/// The summary CSV's columns.
const CSV_HEADER: [&str; 20] = [
    "dataset",
    "input",
    "status",
    "error",
    "users",
    "nodes",
    "fingerprint_loops",
    "turning_loops",
    "chain_links",
    "walks_localized",
    "walks_placed",
    "walks",
    "estimate_mean",
    "estimate_median",
    "estimate_rmse",
    "odometry_mean",
    "odometry_median",
    "odometry_rmse",
    "seconds",
    "warnings",
];

/// The summary as CSV, one row per dataset (empty fields where a figure does not apply).
pub fn csv(rows: &[BatchRow]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.write_record(CSV_HEADER);
    for r in rows {
        let input = r.input.display().to_string();
        let rec: Vec<String> = match &r.outcome {
            Ok(f) => {
                let (p, n) = f
                    .placed
                    .map(|(p, n)| (p.to_string(), n.to_string()))
                    .unwrap_or_default();
                let stats = |e: Option<&ErrorStats>| -> [String; 3] {
                    e.map(|e| [e.mean, e.median, e.rmse].map(|v| v.to_string()))
                        .unwrap_or_default()
                };
                let est = stats(f.accuracy.as_ref().map(|a| &a.0));
                let odo = stats(f.accuracy.as_ref().map(|a| &a.1));
                [
                    vec![r.name.clone(), input, "ok".into(), String::new()],
                    [
                        f.users,
                        f.nodes,
                        f.fingerprint_loops,
                        f.turning_loops,
                        f.chain_links,
                        f.localized,
                    ]
                    .map(|v| v.to_string())
                    .to_vec(),
                    vec![p, n],
                    est.to_vec(),
                    odo.to_vec(),
                    vec![f.seconds.to_string(), f.warnings.to_string()],
                ]
                .concat()
            }
            Err(e) => {
                let mut v = vec![r.name.clone(), input, "failed".into(), e.clone()];
                v.resize(CSV_HEADER.len(), String::new());
                v
            }
        };
        let _ = w.write_record(&rec);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_readable() {
        let p = |s: &str| PathBuf::from(s);
        assert_eq!(
            names(&[
                p("data/ilc20/site1/F4"),
                p("data/ilc20/site2/F4"),
                p("sim/"),
                p("other/site1/F4"),
                p("a b/walk.txt"),
            ]),
            vec!["site1_F4", "site2_F4", "sim", "site1_F4-2", "walk.txt"]
        );
        assert_eq!(names(&[p("/"), p(".")]), vec!["dataset", "dataset-2"]);
    }

    /// Every row of the summaries has the header's columns, and the figures land under their names.
    #[test]
    fn summary_rows_match_their_headers() {
        let stats = |m: f64| ErrorStats {
            count: 10,
            mean: m,
            std: 1.0,
            median: m - 0.5,
            p90: m + 2.0,
            max: m + 5.0,
            rmse: m + 0.5,
        };
        let rows = vec![
            BatchRow {
                name: "F4".into(),
                input: PathBuf::from("site1/F4"),
                outcome: Ok(BatchFigures {
                    users: 108,
                    nodes: 1600,
                    fingerprint_loops: 900,
                    turning_loops: 40,
                    chain_links: 84,
                    localized: 3,
                    placed: Some((100, 108)),
                    accuracy: Some((stats(2.5), stats(3.5))),
                    seconds: 0.25,
                    warnings: 2,
                }),
            },
            BatchRow {
                name: "bad".into(),
                input: PathBuf::from("bad"),
                outcome: Err("no walk files".into()),
            },
        ];
        let md = markdown(&rows);
        let bars: Vec<usize> = md.lines().map(|l| l.matches('|').count()).collect();
        assert!(bars.iter().all(|&n| n == bars[0]), "{md}");
        assert!(md.contains("| 900 / 40 | 84 | 3 | 100 of 108 |"), "{md}");
        let text = csv(&rows);
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let header = r.headers().unwrap().clone();
        let records: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        assert_eq!(records.len(), 2);
        assert!(records.iter().all(|x| x.len() == header.len()));
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        assert_eq!(&records[0][col("chain_links")], "84");
        assert_eq!(&records[0][col("walks_localized")], "3");
        assert_eq!(&records[0][col("walks_placed")], "100");
        assert_eq!(&records[0][col("estimate_rmse")], "3");
        assert_eq!(&records[1][col("error")], "no walk files");
    }
}
