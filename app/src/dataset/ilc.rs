//! The Indoor Location Competition 2.0 logs (`../shared/data/ilc20`): one walk per file, one user per walk.
//!
//! Lines are `time_ms<TAB>TYPE_...<TAB>fields`, split on tabs only (SSIDs may be empty or hold spaces).
//! Streams are sorted by time (the files are not), a WiFi scan is the `TYPE_WIFI` lines sharing one time,
//! re-reported cached entries (`last_seen_ms` at or before the previous scan; for an older logger's
//! lines without it, an RSS repeated from the previous scan) are dropped unless asked for, a BSSID heard
//! twice in a scan (two bands) keeps its stronger reading, the heading is the Android azimuth of the
//! rotation vector converted to the map convention (without one, a compass from the raw sensors,
//! `super::compass`), and waypoints are the ground truth.
//! Unknown record types are skipped and counted.
use super::compass::{heading_from_imu, Vec3Sample};
use super::limits::Quantity;
use super::{
    sort_and_dedup, AccelSample, Dataset, GroundTruth, HeadingSample, Reading, Scan, UserLog,
};
use crate::error::{Error, Result};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

/// Reader options.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IlcOptions {
    /// Keep WiFi entries the phone re-reported from its cache (`last_seen_ms` at or before the previous
    /// scan). Off by default: about half of all entries are such stale copies.
    pub keep_cached: bool,
}

/// What reading one walk produced, before BSSIDs are interned into the dataset's table.
struct Walk {
    log: UserLog,
    /// Per scan, the (BSSID, RSS) readings with BSSIDs as text.
    scans: Vec<(f64, Vec<(String, f64)>)>,
    warnings: Vec<String>,
    skipped: BTreeMap<String, usize>,
}

/// Reads a floor folder: every `path_data_files/*.txt[.gz]` in name order. Walks that cannot be read
/// are skipped with a warning naming the file; the floor fails only if no walk can be read.
pub fn read_floor(floor: &Path, options: &IlcOptions) -> Result<Dataset> {
    let dir = floor.join("path_data_files");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| Error::io(&dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let n = p
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            n.ends_with(".txt") || n.ends_with(".txt.gz")
        })
        .collect();
    files.sort();
    // `gzip -k` or `gunzip -k` leaves both: the walk would be read twice, as two walkers.
    let stem = |p: &PathBuf| p.to_string_lossy().trim_end_matches(".gz").to_string();
    if let Some(w) = files.windows(2).find(|w| stem(&w[0]) == stem(&w[1])) {
        return Err(Error::Invalid(format!(
            "{} and {} are one walk twice: remove one",
            w[0].display(),
            w[1].display()
        )));
    }
    if files.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no walk files (*.txt, *.txt.gz)",
            dir.display()
        )));
    }
    let mut ds = read_walks(&files, floor, options)?;
    ds.floor_plan = super::floor_plan::FloorPlan::read_ilc(floor, &mut ds.warnings)?;
    Ok(ds)
}

/// Reads the given walk files (in parallel), one user per walk, in the given order.
pub fn read_walks(files: &[PathBuf], source: &Path, options: &IlcOptions) -> Result<Dataset> {
    let results: Vec<Result<Walk>> = files.par_iter().map(|f| read_walk(f, options)).collect();
    let mut ds = Dataset {
        name: dataset_name(source),
        source: source.to_path_buf(),
        // Crowdsourced walks, each from wherever its recording began.
        walks_start_apart: true,
        ..Default::default()
    };
    let mut errors = Vec::new();
    for (file, r) in files.iter().zip(results) {
        match r {
            Ok(walk) => {
                let mut log = walk.log;
                log.scans = walk
                    .scans
                    .into_iter()
                    .map(|(t, readings)| {
                        let mut readings: Vec<Reading> = readings
                            .into_iter()
                            .map(|(b, rss)| Reading {
                                bssid: ds.bssids.intern(&b),
                                rss_dbm: rss,
                            })
                            .collect();
                        merge_duplicates(&mut readings);
                        Scan { t, readings }
                    })
                    .collect();
                ds.warnings.extend(walk.warnings);
                for (k, v) in walk.skipped {
                    *ds.skipped_records.entry(k).or_default() += v;
                }
                ds.users.push(log);
            }
            Err(e) => {
                ds.warnings
                    .push(format!("skipped walk {}: {e}", file.display()));
                errors.push(e);
            }
        }
    }
    if ds.users.is_empty() {
        let first = errors
            .into_iter()
            .next()
            .map(|e| e.to_string())
            .unwrap_or_default();
        return Err(Error::Invalid(format!(
            "{}: no walk could be read ({first})",
            source.display()
        )));
    }
    Ok(ds)
}

fn dataset_name(source: &Path) -> String {
    let parts: Vec<String> = source
        .components()
        .rev()
        .take(2)
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    parts.into_iter().rev().collect::<Vec<_>>().join("/")
}

/// Sorts by BSSID and keeps the strongest reading of a BSSID heard twice in one scan.
pub(crate) fn merge_duplicates(readings: &mut Vec<Reading>) {
    readings.sort_by(|a, b| a.bssid.cmp(&b.bssid).then(b.rss_dbm.total_cmp(&a.rss_dbm)));
    readings.dedup_by_key(|r| r.bssid);
}

fn open_text(file: &Path) -> Result<Box<dyn BufRead>> {
    let f = std::fs::File::open(file).map_err(|e| Error::io(file, e))?;
    let is_gz = file.extension().is_some_and(|e| e == "gz");
    let r: Box<dyn Read> = if is_gz {
        Box::new(flate2::read::GzDecoder::new(f))
    } else {
        Box::new(f)
    };
    Ok(Box::new(BufReader::with_capacity(1 << 16, r)))
}

/// Android's azimuth (clockwise from north) of a rotation vector, as a map heading (counter-clockwise from
/// east): `getRotationMatrixFromVector` then `getOrientation`, `azimuth = atan2(R[1], R[4])`.
pub fn heading_from_rotation_vector(x: f64, y: f64, z: f64) -> Option<f64> {
    let w2 = 1.0 - x * x - y * y - z * z;
    let w = if w2 > 0.0 { w2.sqrt() } else { 0.0 };
    let r1 = 2.0 * (x * y - z * w);
    let r4 = 1.0 - 2.0 * (x * x + z * z);
    if !(r1.is_finite() && r4.is_finite()) || (r1 == 0.0 && r4 == 0.0) {
        return None;
    }
    let azimuth = r1.atan2(r4);
    Some(rfslam_graph::variables::wrap_angle(
        std::f64::consts::FRAC_PI_2 - azimuth,
    ))
}

/// The longest line a walk file may hold: ILC's are under 200 bytes (a WiFi line with a long SSID).
const MAX_LINE_BYTES: usize = 64_000;

/// Reads one walk. Malformed lines are skipped and counted; I/O failures (including a truncated gzip)
/// and a walk with nothing usable are errors.
fn read_walk(file: &Path, options: &IlcOptions) -> Result<Walk> {
    let reader = open_text(file)?;
    let name = file
        .file_name()
        .map(|n| {
            n.to_string_lossy()
                .trim_end_matches(".gz")
                .trim_end_matches(".txt")
                .to_string()
        })
        .unwrap_or_default();
    let mut log = UserLog {
        name,
        source: file.to_path_buf(),
        ..Default::default()
    };
    // (scan time ms, bssid, rss, last_seen ms when logged)
    let mut wifi: Vec<WifiLine> = Vec::new();
    let mut start_ms: Option<i64> = None;
    let (mut brand, mut model): (Option<String>, Option<String>) = (None, None);
    let mut skipped: BTreeMap<String, usize> = BTreeMap::new();
    let mut malformed: Vec<usize> = Vec::new();
    // For a compass when the phone wrote no rotation vector (`compass`).
    let (mut magnetometer, mut gyroscope) = (Vec::new(), Vec::new());
    let mut buf = Vec::new();
    let mut reader = reader;
    let mut lineno = 0usize;
    loop {
        buf.clear();
        // At most one byte past the longest line, so a file of no newlines (a gzip of zeros
        // decompresses to gigabytes) is not held in memory whole.
        let n = (reader.by_ref().take(MAX_LINE_BYTES as u64 + 1))
            .read_until(b'\n', &mut buf)
            .map_err(|e| {
                Error::Invalid(format!(
                    "{}: read failed after line {lineno} ({e}); the file may be truncated",
                    file.display()
                ))
            })?;
        if n == 0 {
            break;
        }
        lineno += 1;
        if buf.len() > MAX_LINE_BYTES {
            return Err(Error::Invalid(format!(
                "{}:{lineno}: a line longer than {} kB: not an ILC log",
                file.display(),
                MAX_LINE_BYTES / 1000
            )));
        }
        let line = String::from_utf8_lossy(&buf);
        let line = line.trim_end_matches(['\n', '\r']);
        if line.is_empty() {
            continue;
        }
        if line.starts_with('#') {
            for kv in line.split('\t') {
                if let Some(v) = kv.strip_prefix("startTime:") {
                    start_ms = v.trim().parse().ok();
                    if start_ms.is_none() {
                        malformed.push(lineno);
                    }
                } else if let Some(v) = kv.strip_prefix("Brand:") {
                    brand = Some(v.trim().to_string());
                } else if let Some(v) = kv.strip_prefix("Model:") {
                    model = Some(v.trim().to_string());
                }
            }
            continue;
        }
        let f: Vec<&str> = line.split('\t').collect();
        if f.len() < 2 {
            malformed.push(lineno);
            continue;
        }
        let Ok(t_ms) = f[0].parse::<i64>() else {
            malformed.push(lineno);
            continue;
        };
        let t = t_ms as f64 / 1000.0;
        if Quantity::Time.out_of_range(t).is_some() {
            malformed.push(lineno);
            continue;
        }
        // A finite number within the column's physical range (`limits`), else the line is malformed.
        let parsed = |k: usize| {
            f.get(k)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .filter(|v| v.is_finite())
        };
        let num = |k: usize, q: Quantity| parsed(k).filter(|v| q.out_of_range(*v).is_none());
        let acc = |k: usize| num(k, Quantity::Acceleration);
        // Rotation-vector components are a unit quaternion's vector part: |v| <= 1.
        let rot = |k: usize| parsed(k).filter(|v| v.abs() <= 1.01);
        let xy = |k: usize| num(k, Quantity::Coordinate);
        let vec3 = |q: Quantity| match (num(2, q), num(3, q), num(4, q)) {
            (Some(x), Some(y), Some(z)) => Some(Vec3Sample { t, v: [x, y, z] }),
            _ => None,
        };
        match f[1] {
            "TYPE_ACCELEROMETER" => match (acc(2), acc(3), acc(4)) {
                (Some(x), Some(y), Some(z)) => {
                    log.accelerometer.push(AccelSample { t, a: [x, y, z] })
                }
                _ => malformed.push(lineno),
            },
            "TYPE_ROTATION_VECTOR" => match (rot(2), rot(3), rot(4)) {
                (Some(x), Some(y), Some(z)) => match heading_from_rotation_vector(x, y, z) {
                    Some(h) => log.heading.push(HeadingSample { t, heading: h }),
                    None => malformed.push(lineno),
                },
                _ => malformed.push(lineno),
            },
            // Read only until the first rotation vector: with one, they are not needed.
            "TYPE_MAGNETIC_FIELD" if log.heading.is_empty() => {
                match vec3(Quantity::MagneticField) {
                    Some(v) => magnetometer.push(v),
                    None => malformed.push(lineno),
                }
            }
            "TYPE_GYROSCOPE" if log.heading.is_empty() => match vec3(Quantity::AngularRate) {
                Some(v) => gyroscope.push(v),
                None => malformed.push(lineno),
            },
            "TYPE_WAYPOINT" => match (xy(2), xy(3)) {
                (Some(x), Some(y)) => log.ground_truth.push(GroundTruth { t, x, y }),
                _ => malformed.push(lineno),
            },
            "TYPE_WIFI" => {
                let bssid = f.get(3).map(|s| s.trim()).unwrap_or("");
                // Older loggers write no `last_seen_ms` (nor a frequency): such an entry is kept and
                // judged by its RSS instead (`group_scans`); a column that is there must parse.
                let last_seen = match f.get(6).map(|s| s.trim()) {
                    None | Some("") => Some(None),
                    Some(s) => s.parse::<i64>().ok().map(Some),
                };
                // The frequency is not used, but one that is not a positive number (MHz) marks a
                // line whose columns are not what they seem.
                let frequency_ok = match f.get(5).map(|s| s.trim()) {
                    None | Some("") => true,
                    Some(s) => s.parse::<f64>().is_ok_and(|v| v.is_finite() && v > 0.0),
                };
                match (num(4, Quantity::Rss), last_seen) {
                    (Some(rss), Some(ls)) if !bssid.is_empty() && frequency_ok => {
                        wifi.push((t_ms, bssid.to_string(), rss, ls))
                    }
                    _ => malformed.push(lineno),
                }
            }
            other => *skipped.entry(other.to_string()).or_default() += 1,
        }
    }
    let mut warnings = Vec::new();
    let fname = file.display();
    if !malformed.is_empty() {
        let shown: Vec<String> = malformed.iter().take(5).map(|l| l.to_string()).collect();
        warnings.push(format!(
            "{fname}: skipped {} malformed line(s) (lines {}{})",
            malformed.len(),
            shown.join(", "),
            if malformed.len() > 5 { ", ..." } else { "" }
        ));
    }
    let (_, dup) = sort_and_dedup(&mut log.accelerometer, |s| s.t);
    if dup > 0 {
        warnings.push(format!(
            "{fname}: dropped {dup} accelerometer sample(s) with a repeated time"
        ));
    }
    sort_and_dedup(&mut log.heading, |s| s.t);
    // Two positions at one time cannot both be the truth: the first is kept, as the CSV reader does.
    let (_, dup) = sort_and_dedup(&mut log.ground_truth, |g| g.t);
    if dup > 0 {
        warnings.push(format!(
            "{fname}: dropped {dup} waypoint(s) with a repeated time (the file's first kept)"
        ));
    }
    let waypoints = log.ground_truth.iter().map(|g| (g.t, g.x, g.y));
    super::limits::warn_fast(&mut warnings, file, waypoints);
    let gaps = log
        .accelerometer
        .windows(2)
        .filter(|w| w[1].t - w[0].t > 1.0)
        .count();
    if gaps > 0 {
        warnings.push(format!(
            "{fname}: {gaps} gap(s) longer than 1 s in the accelerometer"
        ));
    }
    if log.accelerometer.is_empty() {
        warnings.push(format!(
            "{fname}: no accelerometer samples: step-counter PDR is impossible for this walk"
        ));
    }
    if !log.heading.is_empty() {
        // Read before the first rotation vector, and not needed.
        for (kind, n) in [
            ("TYPE_MAGNETIC_FIELD", magnetometer.len()),
            ("TYPE_GYROSCOPE", gyroscope.len()),
        ] {
            if n > 0 {
                *skipped.entry(kind.to_string()).or_default() += n;
            }
        }
    } else if !magnetometer.is_empty() && !log.accelerometer.is_empty() {
        let by_time = |a: &Vec3Sample, b: &Vec3Sample| a.t.total_cmp(&b.t);
        magnetometer.sort_by(by_time);
        gyroscope.sort_by(by_time);
        let accelerometer: Vec<Vec3Sample> = log
            .accelerometer
            .iter()
            .map(|s| Vec3Sample { t: s.t, v: s.a })
            .collect();
        log.heading = heading_from_imu(&accelerometer, &magnetometer, &gyroscope);
        sort_and_dedup(&mut log.heading, |s| s.t);
        warnings.push(format!(
            "{fname}: no rotation vector: the compass heading is computed from the accelerometer, the \
             magnetometer{} (`dataset::compass`)",
            if gyroscope.is_empty() {
                " (no gyroscope either: less steady)"
            } else {
                " and the gyroscope"
            }
        ));
    }
    if log.heading.is_empty() {
        warnings.push(format!(
            "{fname}: no rotation vector{}: no compass heading for this walk",
            if magnetometer.is_empty() {
                " and no magnetometer"
            } else {
                ""
            }
        ));
    }
    let unstamped = wifi.iter().filter(|w| w.3.is_none()).count();
    if unstamped > 0 && !options.keep_cached {
        warnings.push(format!(
            "{fname}: {unstamped} WiFi entries without last_seen_ms: an entry is taken for a re-report from \
             the phone's cache when the previous scan had its BSSID at the same RSS (on ILC site1's walks \
             that finds 94 % of the cached entries and takes 8 % of the fresh ones for cached)"
        ));
    }
    let scans = group_scans(wifi, start_ms, options);
    // The header names the phone's make and model, not the phone itself (no serial number).
    log.device = match (brand, model) {
        (None, None) => None,
        (b, m) => Some(
            format!("{} {}", b.unwrap_or_default(), m.unwrap_or_default())
                .trim()
                .to_string(),
        ),
    };
    if scans.is_empty() {
        warnings.push(format!("{fname}: no WiFi scans"));
    }
    if log.accelerometer.is_empty() && scans.is_empty() && log.ground_truth.is_empty() {
        return Err(Error::Invalid(format!(
            "{fname}: no usable records ({lineno} lines)"
        )));
    }
    Ok(Walk {
        log,
        scans,
        warnings,
        skipped,
    })
}

/// One `TYPE_WIFI` line: scan time (ms), BSSID, RSS (dBm) and `last_seen_ms` when the logger wrote it.
type WifiLine = (i64, String, f64, Option<i64>);

/// Groups WiFi lines into scans by their time and drops cached re-reports: an entry last seen at or
/// before the previous scan, or, for an entry without `last_seen_ms`, one whose BSSID the previous scan
/// had at the same RSS (a fresh reading repeats the last one to the dBm far less often).
fn group_scans(
    mut wifi: Vec<WifiLine>,
    start_ms: Option<i64>,
    options: &IlcOptions,
) -> Vec<(f64, Vec<(String, f64)>)> {
    wifi.sort_by_key(|w| w.0);
    let mut scans = Vec::new();
    let mut previous: Option<i64> = start_ms;
    // The previous scan as logged, cached entries included: BSSID (lower case) -> its RSS values (two
    // when it was heard on two bands).
    let mut heard: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut i = 0;
    while i < wifi.len() {
        let t = wifi[i].0;
        let mut j = i;
        let mut readings = Vec::new();
        let mut now: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        while j < wifi.len() && wifi[j].0 == t {
            let (_, ref b, rss, last_seen) = wifi[j];
            let key = b.to_ascii_lowercase();
            let cached = match last_seen {
                Some(ls) => previous.is_some_and(|p| ls <= p),
                None => heard.get(&key).is_some_and(|v| v.contains(&rss)),
            };
            if options.keep_cached || !cached {
                readings.push((b.clone(), rss));
            }
            now.entry(key).or_default().push(rss);
            j += 1;
        }
        if !readings.is_empty() {
            scans.push((t as f64 / 1000.0, readings));
        }
        previous = Some(t);
        heard = now;
        i = j;
    }
    scans
}

#[cfg(test)]
mod tests;
