//! The summary of a batch folder (`summary.md`, `summary.csv`, `summary.svg`), rebuilt from the run
//! folders and failure records found in it, whoever wrote them (`rfslam summarize OUT`, and `rfslam
//! batch` at its end): a row per dataset with its figures or its error, and those of an expected list that
//! are missing.
use super::list::Entry;
use crate::error::{Error, Result};
use crate::pipeline::provenance::Provenance;
use crate::run_folder::RunReport;
use crate::stages::evaluate::{Accuracy, ErrorStats};
use serde::Deserialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

mod csv_rows;
pub use csv_rows::{csv, CSV_HEADER};

/// A failure record, `OUT/NAME.failed.json`.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, Deserialize)]
pub struct Failure {
    /// The dataset's name in the batch.
    pub name: String,
    /// The input the run read.
    pub input: String,
    /// The error the run stopped with.
    pub error: String,
    /// What was to be run (version, configuration and input hashes), where and when.
    pub provenance: Provenance,
}

/// How a dataset of the batch stands.
#[derive(Clone, Debug)]
pub enum Status {
    /// Done: the figures of its `report.json`.
    Done(Box<RunReport>),
    /// Failed: its failure record.
    Failed(Box<Failure>),
    /// Expected (in the list) but neither done nor failed: not run yet, or in flight, or killed.
    Missing,
}

/// One dataset's line of the summary.
#[derive(Clone, Debug)]
pub struct Row {
    /// The dataset's name in the batch (its run folder's).
    pub name: String,
    /// The input it reads, as its report, failure record or the expected list says.
    pub input: String,
    /// Whether it is done, failed or missing.
    pub status: Status,
}

fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = crate::error::read_text(path)?;
    serde_json::from_str(&text).map_err(|e| Error::parse(path, e.line(), e.to_string()))
}

/// The rows of `out`: every run folder (`NAME/report.json`) and failure record found, and with
/// `expected` the datasets of that list missing, in the list's order (else by name).
pub fn collect(out: &Path, expected: Option<&[Entry]>) -> Result<Vec<Row>> {
    let mut found: std::collections::BTreeMap<String, Row> = Default::default();
    for e in std::fs::read_dir(out).map_err(|e| Error::io(out, e))? {
        let p = e.map_err(|e| Error::io(out, e))?.path();
        let file = p
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if file.starts_with('.') {
            continue;
        }
        if p.is_dir() {
            // One report that cannot be read (another version's, a damaged file) is its row's
            // failure, not the whole summary's. A run folder is renamed into place whole, so one
            // without its report was damaged after.
            let report = p.join("report.json");
            let read = if report.is_file() {
                RunReport::read(&report)
            } else {
                Err(Error::Invalid(format!(
                    "{}: the run folder has no report.json file (damaged after the run: run it again with rfslam batch --resume)",
                    p.display()
                )))
            };
            let status = match read {
                Ok(f) => Status::Done(Box::new(f)),
                Err(e) => Status::Failed(Box::new(Failure {
                    name: file.clone(),
                    input: String::new(),
                    error: format!("its report cannot be read: {e}"),
                    provenance: Provenance::default(),
                })),
            };
            let input = match &status {
                Status::Done(f) => f.dataset.clone(),
                _ => String::new(),
            };
            found.insert(
                file.clone(),
                Row {
                    name: file,
                    input,
                    status,
                },
            );
        } else if let Some(name) = file.strip_suffix(".failed.json") {
            let f: Failure = read_json(&p)?;
            // A later success supersedes a failure record (it is removed on commit).
            found.entry(name.to_string()).or_insert(Row {
                name: name.to_string(),
                input: f.input.clone(),
                status: Status::Failed(Box::new(f)),
            });
        }
    }
    let mut rows = Vec::new();
    for e in expected.unwrap_or_default() {
        let mut r = found.remove(&e.name).unwrap_or(Row {
            name: e.name.clone(),
            input: String::new(),
            status: Status::Missing,
        });
        r.input = e.input.display().to_string();
        rows.push(r);
    }
    rows.extend(found.into_values());
    Ok(rows)
}

/// Writes `summary.md`, `summary.csv` and `summary.svg` into `out`, each whole.
pub fn write(out: &Path, rows: &[Row]) -> Result<()> {
    for (name, text) in [
        ("summary.md", markdown(rows)),
        ("summary.csv", csv(rows)),
        ("summary.svg", plot(rows)),
    ] {
        crate::io::output::write_file_atomically(&out.join(name), text.as_bytes())?;
    }
    Ok(())
}

/// A share in per cent; empty where it does not exist (report.json's `null`).
fn pct(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| format!("{:.1}", 100.0 * v))
}

/// The walks placed and those there were to place: unknown starts' placement, or the seeded
/// protocol's walks other than the seeds.
fn placed_of(f: &RunReport) -> Option<(usize, usize)> {
    if let Some(s) = &f.seeded {
        return Some((s.placed.len(), s.placed.len() + s.unplaced.len()));
    }
    // Unknown starts: placed by the pair offsets, or localised on their walks' map.
    let p = f.placement.as_ref()?;
    Some((
        p.offsets.iter().flatten().count() + f.localized.len(),
        p.offsets.len(),
    ))
}

/// How the placed walks did against the ground truth (unknown or seeded starts).
struct PlacedScore {
    /// Unknown starts: the largest overlap group's walks placed, and its size.
    group: Option<(usize, usize)>,
    median: f64,
    p90: f64,
    beyond_10m: f64,
}

/// Unknown starts: `placement_score` (after one rigid alignment); seeded: the placed walks' errors
/// (in the anchors' frame).
fn placed_score(f: &RunReport) -> Option<PlacedScore> {
    if let Some(p) = &f.placement_score {
        return Some(PlacedScore {
            group: Some((p.group_placed, p.group)),
            median: p.median,
            p90: p.p90,
            beyond_10m: p.beyond_10m,
        });
    }
    let s = f.seeded.as_ref()?;
    let e = s.placed_errors?;
    Some(PlacedScore {
        group: None,
        median: e.median,
        p90: e.p90,
        beyond_10m: s.placed_beyond_10m.unwrap_or(0.0),
    })
}

/// A figure as the CSV writes it; empty where it does not exist.
fn figure(v: Option<f64>) -> String {
    v.map_or(String::new(), |v| v.to_string())
}

/// The summary as a markdown table.
pub fn markdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "| dataset | status | walks | nodes | loops (fingerprint / turning) | chain links | walks localised | walks placed | placed walks: of overlap group, median / p90 (m), over 10 m | C-SLAM-RF median / RMSE (m) | raw PDR median / RMSE (m) | per-walk oracle median / RMSE (m) | RMSE below raw | loops within 3 / 5 / 10 m (%) | loops inside own 95 % ellipse (%) | trust (held-out cost gain) | seconds |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        match &r.status {
            Status::Done(f) => {
                let acc = |e: &ErrorStats| format!("{:.2} / {:.2}", e.median, e.rmse);
                let (est, raw, oracle, gain) = match &f.accuracy {
                    Some(a) => (
                        acc(&a.estimate),
                        acc(a.raw()),
                        acc(&a.odometry_oracle_translation),
                        format!("{:.1} %", 100.0 * (1.0 - a.estimate.rmse / a.raw().rmse)),
                    ),
                    None => (
                        "no ground truth".into(),
                        String::new(),
                        String::new(),
                        String::new(),
                    ),
                };
                let (lp, inside) = match f.loop_precision.as_ref().and_then(|p| p.first()) {
                    Some(p) if p.scored > 0 => (
                        format!(
                            "{} / {} / {}",
                            pct(p.within_3m),
                            pct(p.within_5m),
                            pct(p.within_10m)
                        ),
                        pct(p.inside_own_95),
                    ),
                    _ => (String::new(), String::new()),
                };
                let c = &f.counts;
                let placed = placed_of(f).map_or(String::new(), |(k, n)| format!("{k} of {n}"));
                let scored = placed_score(f).map_or(String::new(), |p| {
                    let group = p
                        .group
                        .map_or(String::new(), |(k, n)| format!("{k} of {n}, "));
                    format!(
                        "{group}{:.2} / {:.2}, {:.0} %",
                        p.median,
                        p.p90,
                        100.0 * p.beyond_10m
                    )
                });
                let trust = f.trust.as_ref().map_or(String::new(), |t| {
                    let gain = t.gain().map_or(String::new(), |g| format!(" ({g:+.1})"));
                    match (t.trusted, t.fell_back) {
                        (None, _) => "not checked".into(),
                        (Some(true), _) => format!("yes{gain}"),
                        (Some(false), true) => format!("no: dead reckoning{gain}"),
                        (Some(false), false) => format!("no{gain}"),
                    }
                });
                let warned = match f.warnings.len() {
                    0 => String::new(),
                    1 => " (1 warning)".into(),
                    n => format!(" ({n} warnings)"),
                };
                let _ = writeln!(
                    s,
                    "| {} | ok{warned} | {} | {} | {} / {} | {} | {} | {placed} | {scored} | {est} | {raw} | {oracle} | {gain} | {lp} | {inside} | {trust} | {:.2} |",
                    r.name, c.users, c.nodes, c.fingerprint_loops, c.turning_loops, c.chain_links,
                    c.localized_walks, f.times.total
                );
            }
            Status::Failed(f) => {
                let _ = writeln!(
                    s,
                    "| {} | failed: {} |{}",
                    r.name,
                    f.error.replace('|', "\\|"),
                    " |".repeat(15)
                );
            }
            Status::Missing => {
                let _ = writeln!(
                    s,
                    "| {} | missing (not run, in flight or killed) |{}",
                    r.name,
                    " |".repeat(15)
                );
            }
        }
    }
    let count = |f: fn(&Status) -> bool| rows.iter().filter(|r| f(&r.status)).count();
    let _ = writeln!(
        s,
        "\n{} done, {} failed, {} missing.",
        count(|s| matches!(s, Status::Done(_))),
        count(|s| matches!(s, Status::Failed(_))),
        count(|s| matches!(s, Status::Missing))
    );
    s
}

/// The datasets' RMSE beside their raw PDR's and the per-walk oracle's (those with ground truth).
pub fn plot(rows: &[Row]) -> String {
    let measured: Vec<(&str, &Accuracy)> = rows
        .iter()
        .filter_map(|r| match &r.status {
            Status::Done(f) => f.accuracy.as_ref().map(|a| (r.name.as_str(), a)),
            _ => None,
        })
        .collect();
    crate::plot::BarPlot {
        title: "position error per dataset (RMSE)".into(),
        x_label: "RMSE (m)".into(),
        categories: measured.iter().map(|m| m.0.to_string()).collect(),
        series: vec![
            (
                "C-SLAM-RF".into(),
                "#1f77b4".into(),
                measured.iter().map(|m| m.1.estimate.rmse).collect(),
            ),
            (
                "raw PDR".into(),
                "#7f7f7f".into(),
                measured.iter().map(|m| m.1.raw().rmse).collect(),
            ),
            (
                "per-walk oracle".into(),
                "#2ca02c".into(),
                measured
                    .iter()
                    .map(|m| m.1.odometry_oracle_translation.rmse)
                    .collect(),
            ),
        ],
    }
    .render()
}

/// Every entry of `list` in `out` that is not done, and why (for the end of a batch).
pub fn not_done(rows: &[Row]) -> Vec<(String, String)> {
    rows.iter()
        .filter_map(|r| match &r.status {
            Status::Done(_) => None,
            Status::Failed(f) => Some((r.name.clone(), format!("failed: {}", f.error))),
            Status::Missing => Some((r.name.clone(), "missing".into())),
        })
        .collect()
}

/// Where a run folder of `out` is.
pub fn run_dir(out: &Path, name: &str) -> PathBuf {
    out.join(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_come_from_the_folders_found_and_the_list_names_the_missing() {
        let dir = std::env::temp_dir().join(format!("rfslam-summary-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // A real run's report, as rfslam writes it.
        let ds = crate::simulate::simulate(&crate::simulate::SimConfig {
            users: 2,
            duration: 120.0,
            seed: 3,
            ..Default::default()
        });
        let mut opts = crate::pipeline::PipelineOptions::default();
        opts.config.solver.backend = "rust".into();
        let run = crate::pipeline::run(&ds, &opts).unwrap();
        let written = crate::run_folder::RunReport::of(&run, &ds);
        let write = crate::run_folder::WriteOptions::default();
        crate::run_folder::write_run(&run, &ds, &dir.join("a"), &write).unwrap();
        std::fs::write(
            dir.join("b.failed.json"),
            r#"{"name": "b", "input": "in/b", "error": "no walk | files", "provenance": {"version": "0.1.0", "git_commit": "", "config_hash": "", "options_hash": "o", "input_fingerprint": "", "backend": "rust", "host": "h", "started_at": "s", "finished_at": "f"}}"#,
        )
        .unwrap();
        std::fs::create_dir_all(dir.join(".c.partial")).unwrap();
        let list: Vec<Entry> = ["a", "b", "c"]
            .iter()
            .map(|n| Entry {
                name: n.to_string(),
                input: PathBuf::from(format!("in/{n}")),
            })
            .collect();
        let rows = collect(&dir, Some(&list)).unwrap();
        assert_eq!(rows.len(), 3);
        assert!(matches!(rows[0].status, Status::Done(_)));
        assert!(matches!(rows[1].status, Status::Failed(_)));
        assert!(matches!(rows[2].status, Status::Missing));
        let md = markdown(&rows);
        let bars: Vec<usize> = md
            .lines()
            .filter(|l| l.starts_with('|'))
            .map(|l| l.matches('|').count() - l.matches("\\|").count())
            .collect();
        assert!(bars.iter().all(|&n| n == bars[0]), "{md}");
        let acc = written.accuracy.as_ref().unwrap();
        let cell = |e: &ErrorStats| format!("{:.2} / {:.2}", e.median, e.rmse);
        let gain = 100.0 * (1.0 - acc.estimate.rmse / acc.raw().rmse);
        let row = format!(
            "| {} | {} | {} | {gain:.1} % |",
            cell(&acc.estimate),
            cell(acc.raw()),
            cell(&acc.odometry_oracle_translation)
        );
        assert!(md.contains(&row), "{row} not in {md}");
        assert!(md.contains("1 done, 1 failed, 1 missing."), "{md}");
        let text = csv(&rows);
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let header = r.headers().unwrap().clone();
        let records: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
        assert!(records.iter().all(|x| x.len() == header.len()));
        let col = |name: &str| header.iter().position(|h| h == name).unwrap();
        let oracle = acc.odometry_oracle_translation.rmse.to_string();
        assert_eq!(&records[0][col("walks")], "2");
        assert_eq!(&records[0][col("oracle_rmse")], oracle);
        assert_eq!(&records[0][col("host")], written.provenance.host);
        assert_eq!(&records[1][col("error")], "no walk | files");
        assert_eq!(&records[2][col("status")], "missing");
        assert_eq!(not_done(&rows).len(), 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_unreadable_report_is_its_rows_failure() {
        let dir = std::env::temp_dir().join(format!("rfslam-summary-bad-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("old")).unwrap();
        std::fs::write(dir.join("old/report.json"), r#"{"dataset": "x"}"#).unwrap();
        let rows = collect(&dir, None).unwrap();
        match &rows[0].status {
            Status::Failed(f) => assert!(f.error.contains("cannot be read"), "{}", f.error),
            _ => panic!("read as done"),
        }
        // A run folder whose report is gone, or is not a file, is a failed row, not left out.
        std::fs::create_dir_all(dir.join("gone")).unwrap();
        std::fs::create_dir_all(dir.join("dir/report.json")).unwrap();
        let rows = collect(&dir, None).unwrap();
        assert_eq!(rows.len(), 3);
        for r in &rows[..2] {
            match &r.status {
                Status::Failed(f) => assert!(f.error.contains("has no report.json"), "{}", f.error),
                _ => panic!("{} not failed", r.name),
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
