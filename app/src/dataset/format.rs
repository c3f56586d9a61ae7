//! rfslam's own dataset format (see `docs/FORMAT.md`): a folder per dataset, a folder per user, one CSV
//! file with a header per stream, SI units, times in seconds, headings counter-clockwise from +x (east).
use super::{
    ilc::merge_duplicates, limits::Quantity, sort_and_dedup, AccelSample, BssidTable, Dataset,
    GroundTruth, HeadingSample, Reading, Scan, TimedPose, UserLog,
};
use crate::error::{Error, Result};
use rayon::prelude::*;
use rfslam_graph::variables::Pose2;
use std::path::Path;

/// A user's WiFi detections (`t,bssid,rss_dbm`), in the user folder.
pub const WIFI: &str = "wifi.csv";
/// A user's visual-inertial odometry poses (`t,x,y,theta`), in the user folder (optional).
pub const ODOMETRY: &str = "odometry.csv";
/// A user's raw accelerometer (`t,ax,ay,az`), in the user folder (optional).
pub const ACCELEROMETER: &str = "accelerometer.csv";
/// A user's compass heading in the map frame (`t,heading`), in the user folder (optional).
pub const HEADING: &str = "heading.csv";
/// A user's reference positions in the map frame (`t,x,y`), in the user folder (optional).
pub const GROUND_TRUTH: &str = "ground_truth.csv";
/// The building's wall segments, in the dataset folder itself (optional).
pub const WALLS: &str = "walls.csv";
/// Optional, beside the user folders: facts about the whole dataset (`DatasetInfo`).
pub const INFO: &str = "dataset.toml";
/// Optional, in a user folder: facts about that user's log (`UserInfo`).
pub const USER_INFO: &str = "user.toml";

/// Reads every CSV row of `file` (if it exists) as numbers after checking the header; the closure gets the
/// line number, the text fields and the parsed numbers of the numeric columns.
fn read_csv(
    file: &Path,
    header: &[&str],
    text_columns: &[usize],
    mut row: impl FnMut(usize, &csv::StringRecord, &[f64]) -> Result<()>,
) -> Result<bool> {
    if !file.is_file() {
        return Ok(false);
    }
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        // Rows of the wrong length reach the column check below, which says so plainly.
        .flexible(true)
        .from_path(file)
        .map_err(|e| Error::Invalid(format!("{}: {e}", file.display())))?;
    let got: Vec<String> = r
        .headers()
        .map_err(|e| Error::parse(file, 1, e.to_string()))?
        .iter()
        .map(|h| h.to_string())
        .collect();
    if got.is_empty() || got == [""] {
        return Err(Error::parse(
            file,
            1,
            format!(
                "the file is empty (it needs the header `{}`)",
                header.join(",")
            ),
        ));
    }
    if got != header {
        return Err(Error::parse(
            file,
            1,
            format!(
                "header must be `{}`, found `{}`",
                header.join(","),
                got.join(",")
            ),
        ));
    }
    let mut nums = Vec::with_capacity(header.len());
    for rec in r.records() {
        let rec = rec.map_err(|e| {
            let line = e.position().map_or(0, |p| p.line() as usize);
            Error::parse(file, line, format!("malformed CSV row: {e}"))
        })?;
        let line = rec.position().map_or(0, |p| p.line() as usize);
        if rec.len() != header.len() {
            return Err(Error::parse(
                file,
                line,
                format!(
                    "expected {} columns (`{}`), found {}",
                    header.len(),
                    header.join(","),
                    rec.len()
                ),
            ));
        }
        nums.clear();
        for (k, field) in rec.iter().enumerate() {
            if text_columns.contains(&k) {
                nums.push(f64::NAN);
                continue;
            }
            let v: f64 = field.parse().map_err(|_| {
                Error::parse(
                    file,
                    line,
                    format!("column {} ({:?}) is not a number", header[k], clip(field)),
                )
            })?;
            if !v.is_finite() {
                return Err(Error::parse(
                    file,
                    line,
                    format!(
                        "column {} is {} (NaN and infinity are not allowed)",
                        header[k],
                        clip(field)
                    ),
                ));
            }
            if let Some(why) = quantity_of(header[k]).and_then(|q| q.out_of_range(v)) {
                return Err(Error::parse(
                    file,
                    line,
                    format!("column {}: {why}", header[k]),
                ));
            }
            nums.push(v);
        }
        row(line, &rec, &nums)?;
    }
    Ok(true)
}

/// The physical quantity of a numeric column, by its header name.
fn quantity_of(column: &str) -> Option<Quantity> {
    Some(match column {
        "t" => Quantity::Time,
        "x" | "y" | "x0" | "y0" | "x1" | "y1" => Quantity::Coordinate,
        "theta" | "heading" => Quantity::Angle,
        "ax" | "ay" | "az" => Quantity::Acceleration,
        "rss_dbm" => Quantity::Rss,
        _ => return None,
    })
}

/// A field for an error message: one of thousands of characters by its start and length.
fn clip(field: &str) -> String {
    match field.char_indices().nth(24) {
        Some((end, _)) => format!("{}... ({} characters)", &field[..end], field.len()),
        None => field.to_string(),
    }
}

fn warn_order(
    warnings: &mut Vec<String>,
    file: &Path,
    what: &str,
    (out_of_order, dups): (usize, usize),
) {
    if out_of_order > 0 {
        warnings.push(format!(
            "{}: {out_of_order} {what} row(s) out of time order: sorted",
            file.display()
        ));
    }
    if dups > 0 {
        warnings.push(format!(
            "{}: dropped {dups} {what} row(s) repeating a time",
            file.display()
        ));
    }
}

/// Reads one user folder.
pub fn read_user(
    dir: &Path,
    bssids: &mut BssidTable,
    warnings: &mut Vec<String>,
) -> Result<UserLog> {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut u = UserLog {
        name,
        source: dir.to_path_buf(),
        ..Default::default()
    };
    if let Some(i) = read_toml::<UserInfo>(&dir.join(USER_INFO))? {
        u.device = i.device;
    }
    let mut wifi: Vec<(f64, Reading)> = Vec::new();
    let f = dir.join(WIFI);
    let has_wifi = read_csv(&f, &["t", "bssid", "rss_dbm"], &[1], |line, rec, n| {
        let bssid = rec.get(1).unwrap_or("");
        if bssid.is_empty() {
            return Err(Error::parse(&f, line, "empty bssid"));
        }
        wifi.push((
            n[0],
            Reading {
                bssid: bssids.intern(bssid),
                rss_dbm: n[2],
            },
        ));
        Ok(())
    })?;
    let disorder = wifi.windows(2).filter(|w| w[1].0 < w[0].0).count();
    warn_order(warnings, &f, "wifi", (disorder, 0));
    wifi.sort_by(|a, b| a.0.total_cmp(&b.0));
    for chunk in wifi.chunk_by(|a, b| a.0 == b.0) {
        let mut readings: Vec<Reading> = chunk.iter().map(|(_, r)| *r).collect();
        merge_duplicates(&mut readings);
        u.scans.push(Scan {
            t: chunk[0].0,
            readings,
        });
    }
    let f = dir.join(ODOMETRY);
    read_csv(&f, &["t", "x", "y", "theta"], &[], |_, _, n| {
        u.odometry.push(TimedPose {
            t: n[0],
            pose: Pose2::new(n[1], n[2], n[3]),
        });
        Ok(())
    })?;
    warn_order(
        warnings,
        &f,
        "odometry",
        sort_and_dedup(&mut u.odometry, |p| p.t),
    );
    super::limits::warn_fast(
        warnings,
        &f,
        u.odometry.iter().map(|p| (p.t, p.pose.x, p.pose.y)),
    );
    let f = dir.join(ACCELEROMETER);
    read_csv(&f, &["t", "ax", "ay", "az"], &[], |_, _, n| {
        u.accelerometer.push(AccelSample {
            t: n[0],
            a: [n[1], n[2], n[3]],
        });
        Ok(())
    })?;
    warn_order(
        warnings,
        &f,
        "accelerometer",
        sort_and_dedup(&mut u.accelerometer, |a| a.t),
    );
    let f = dir.join(HEADING);
    // A compass reads within one turn; most values beyond 2 pi (and none beyond 360) are degrees.
    let (mut beyond_turn, mut beyond_360) = (0usize, false);
    read_csv(&f, &["t", "heading"], &[], |_, _, n| {
        beyond_turn += usize::from(n[1].abs() > std::f64::consts::TAU + 1e-6);
        beyond_360 |= n[1].abs() > 360.0;
        u.heading.push(HeadingSample {
            t: n[0],
            heading: rfslam_graph::variables::wrap_angle(n[1]),
        });
        Ok(())
    })?;
    if !beyond_360 && 2 * beyond_turn > u.heading.len() {
        warnings.push(format!(
            "{}: {beyond_turn} of {} headings exceed 2 pi and none 360: are they degrees? Headings are \
             radians (docs/FORMAT.md)",
            f.display(),
            u.heading.len()
        ));
    }
    warn_order(
        warnings,
        &f,
        "heading",
        sort_and_dedup(&mut u.heading, |h| h.t),
    );
    let f = dir.join(GROUND_TRUTH);
    read_csv(&f, &["t", "x", "y"], &[], |_, _, n| {
        u.ground_truth.push(GroundTruth {
            t: n[0],
            x: n[1],
            y: n[2],
        });
        Ok(())
    })?;
    // Two positions at one time cannot both be the truth: the first is kept, as for the motion streams.
    warn_order(
        warnings,
        &f,
        "ground_truth",
        sort_and_dedup(&mut u.ground_truth, |g| g.t),
    );
    super::limits::warn_fast(warnings, &f, u.ground_truth.iter().map(|g| (g.t, g.x, g.y)));
    if !has_wifi || u.scans.is_empty() {
        warnings.push(format!("{}: user has no WiFi scans", dir.display()));
    }
    if u.odometry.is_empty() && u.accelerometer.is_empty() {
        warnings.push(format!(
            "{}: user has neither odometry.csv nor accelerometer.csv: no motion",
            dir.display()
        ));
    }
    // A stream file with no rows, or a file rfslam does not read (a misspelt name), would otherwise
    // change which motion source a walk takes without a word.
    for (file, empty) in [
        (ODOMETRY, u.odometry.is_empty()),
        (ACCELEROMETER, u.accelerometer.is_empty()),
        (HEADING, u.heading.is_empty()),
        (GROUND_TRUTH, u.ground_truth.is_empty()),
    ] {
        if empty && dir.join(file).is_file() {
            warnings.push(format!(
                "{}: no rows, read as absent",
                dir.join(file).display()
            ));
        }
    }
    let known = [
        WIFI,
        ODOMETRY,
        ACCELEROMETER,
        HEADING,
        GROUND_TRUTH,
        USER_INFO,
    ];
    let mut unknown: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.') && !known.contains(&n.as_str()))
        .collect();
    unknown.sort();
    if !unknown.is_empty() {
        warnings.push(format!(
            "{}: not read (the files a user folder holds: {}): {}",
            dir.display(),
            known.join(", "),
            unknown.join(" ")
        ));
    }
    Ok(u)
}

/// Reads a dataset folder: each sub-folder (in name order) is a user.
pub fn read_dataset(dir: &Path) -> Result<Dataset> {
    let mut users: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.is_dir()
                && !p
                    .file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with('.'))
        })
        .collect();
    users.sort();
    if users.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: not a dataset: no user folders (see docs/FORMAT.md), no ILC path_data_files/",
            dir.display()
        )));
    }
    let mut ds = Dataset {
        name: dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        source: dir.to_path_buf(),
        ..Default::default()
    };
    // Users are read in parallel, each with its own BSSID table, then merged in name order.
    let parts: Vec<Result<(UserLog, BssidTable, Vec<String>)>> = users
        .par_iter()
        .map(|u| {
            let (mut table, mut warnings) = (BssidTable::default(), Vec::new());
            let log = read_user(u, &mut table, &mut warnings)?;
            Ok((log, table, warnings))
        })
        .collect();
    for part in parts {
        let (mut log, table, warnings) = part?;
        let remap = ds.bssids.absorb(&table);
        for scan in &mut log.scans {
            for r in &mut scan.readings {
                r.bssid = remap[r.bssid as usize];
            }
            scan.readings.sort_by_key(|r| r.bssid);
        }
        ds.users.push(log);
        ds.warnings.extend(warnings);
    }
    let f = dir.join(WALLS);
    let mut walls = Vec::new();
    read_csv(&f, &["x0", "y0", "x1", "y1"], &[], |_, _, n| {
        walls.push(([n[0], n[1]], [n[2], n[3]]));
        Ok(())
    })?;
    if !walls.is_empty() {
        let (w, h) = walls
            .iter()
            .flat_map(|(a, b)| [a, b])
            .fold((0.0f64, 0.0f64), |m, p| (m.0.max(p[0]), m.1.max(p[1])));
        ds.floor_plan = Some(super::floor_plan::FloorPlan {
            width: w,
            height: h,
            rings: Vec::new(),
            walls,
        });
    }
    if let Some(i) = read_toml::<DatasetInfo>(&dir.join(INFO))? {
        ds.walks_start_apart = i.walks_start_apart;
    }
    Ok(ds)
}

/// Reads an optional TOML file; an error names the file and line.
fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<Option<T>> {
    if !path.exists() {
        return Ok(None);
    }
    let text = crate::error::read_text(path)?;
    crate::io::toml_file::from_toml(&text, path).map(Some)
}

fn csv_err(path: &Path) -> impl Fn(csv::Error) -> Error + '_ {
    move |e| Error::Invalid(format!("{}: {e}", path.display()))
}

/// What `dataset.toml` says about the whole dataset (all optional).
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
struct DatasetInfo {
    /// The walks start at different places (crowdsourced walks), not together as the paper's users.
    walks_start_apart: bool,
}

/// What a user folder's `user.toml` says about its log (all optional).
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
struct UserInfo {
    /// The phone that recorded the log: one phone's walks recorded back to back can be chained.
    device: Option<String>,
}

mod write;
pub use write::{write_dataset, write_dataset_with};

#[cfg(test)]
mod tests;
