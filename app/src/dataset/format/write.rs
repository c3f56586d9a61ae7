//! The writer of rfslam's dataset format, the reader's twin in `format.rs`.
use super::{
    csv_err, ACCELEROMETER, GROUND_TRUTH, HEADING, INFO, ODOMETRY, USER_INFO, WALLS, WIFI,
};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::io::output::write_dir_atomically;
use std::path::Path;

fn csv_writer(path: &Path) -> Result<csv::Writer<std::fs::File>> {
    csv::Writer::from_path(path).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))
}

/// Writes a dataset in rfslam's format into `out` (which must not exist or be empty), atomically.
pub fn write_dataset(ds: &Dataset, out: &Path) -> Result<()> {
    write_dataset_with(ds, out, &[])
}

/// Writes the dataset and, beside the user folders, the given `(file name, text)` files (the reader
/// ignores top-level files other than `walls.csv`).
pub fn write_dataset_with(ds: &Dataset, out: &Path, extra: &[(&str, String)]) -> Result<()> {
    ds.check_bssids().map_err(Error::Invalid)?;
    write_dir_atomically(out, |root| {
        for (name, text) in extra {
            let p = root.join(name);
            std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
        }
        for u in &ds.users {
            let dir = root.join(sanitize(&u.name));
            std::fs::create_dir_all(&dir).map_err(|e| Error::io(&dir, e))?;
            let p = dir.join(WIFI);
            let mut w = csv_writer(&p)?;
            w.write_record(["t", "bssid", "rss_dbm"])
                .map_err(csv_err(&p))?;
            for s in &u.scans {
                for r in &s.readings {
                    w.write_record([
                        s.t.to_string(),
                        ds.bssids.name(r.bssid).to_string(),
                        r.rss_dbm.to_string(),
                    ])
                    .map_err(csv_err(&p))?;
                }
            }
            w.flush().map_err(|e| Error::io(&p, e))?;
            write_rows(
                &dir.join(ODOMETRY),
                &["t", "x", "y", "theta"],
                u.odometry
                    .iter()
                    .map(|p| vec![p.t, p.pose.x, p.pose.y, p.pose.theta]),
            )?;
            write_rows(
                &dir.join(ACCELEROMETER),
                &["t", "ax", "ay", "az"],
                u.accelerometer
                    .iter()
                    .map(|a| vec![a.t, a.a[0], a.a[1], a.a[2]]),
            )?;
            write_rows(
                &dir.join(HEADING),
                &["t", "heading"],
                u.heading.iter().map(|h| vec![h.t, h.heading]),
            )?;
            if let Some(d) = &u.device {
                let p = dir.join(USER_INFO);
                let text = toml::to_string(&toml::Table::from_iter([(
                    "device".to_string(),
                    toml::Value::String(d.clone()),
                )]))
                .map_err(|e| Error::Invalid(format!("{}: {e}", p.display())))?;
                std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
            }
            write_rows(
                &dir.join(GROUND_TRUTH),
                &["t", "x", "y"],
                u.ground_truth.iter().map(|g| vec![g.t, g.x, g.y]),
            )?;
        }
        if ds.walks_start_apart {
            let p = root.join(INFO);
            std::fs::write(&p, "walks_start_apart = true\n").map_err(|e| Error::io(&p, e))?;
        }
        if let Some(plan) = ds.floor_plan.as_ref().filter(|p| !p.walls.is_empty()) {
            write_rows(
                &root.join(WALLS),
                &["x0", "y0", "x1", "y1"],
                plan.walls.iter().map(|(a, b)| vec![a[0], a[1], b[0], b[1]]),
            )?;
        }
        Ok(())
    })
}

/// Writes a numeric CSV (nothing for an empty stream).
fn write_rows(path: &Path, header: &[&str], rows: impl Iterator<Item = Vec<f64>>) -> Result<()> {
    let mut rows = rows.peekable();
    if rows.peek().is_none() {
        return Ok(());
    }
    let mut w = csv_writer(path)?;
    w.write_record(header).map_err(csv_err(path))?;
    for r in rows {
        w.write_record(r.iter().map(|v| v.to_string()))
            .map_err(csv_err(path))?;
    }
    w.flush().map_err(|e| Error::io(path, e))
}

/// A user name usable as a folder name.
fn sanitize(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() || s.starts_with('.') {
        format!("user_{s}")
    } else {
        s
    }
}
