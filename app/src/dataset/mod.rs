//! Phone logs: what each user's phone recorded (WiFi scans, motion, compass, ground truth), read from
//! rfslam's own format (`docs/FORMAT.md`) or the ILC 2.0 competition logs, all in one convention:
//! times in seconds, positions in metres, headings in radians counter-clockwise from +x (east).
pub mod compass;
pub mod floor_plan;
pub mod format;
pub mod ilc;
pub mod limits;
pub mod plan_areas;

use crate::error::{Error, Result};
use rfslam_graph::variables::Pose2;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Interned BSSIDs: each distinct (lower-case) MAC address gets a dense id, in order of first appearance.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BssidTable {
    names: Vec<String>,
    #[serde(skip)]
    index: HashMap<String, u32>,
}

impl BssidTable {
    /// The id of `bssid` (trimmed, lower-cased), giving it the next id when it is new.
    pub fn intern(&mut self, bssid: &str) -> u32 {
        // Most names come normalised already: look them up without allocating.
        if let Some(&id) = self.index.get(bssid) {
            return id;
        }
        let key = bssid.trim().to_ascii_lowercase();
        if let Some(&id) = self.index.get(&key) {
            return id;
        }
        let id = self.names.len() as u32;
        self.names.push(key.clone());
        self.index.insert(key, id);
        id
    }

    /// Interns every name of `other` in its id order; returns the new id of each of `other`'s ids. Tables
    /// filled apart (one per user, in parallel) and absorbed in user order give the ids one sequential
    /// pass would have given.
    pub fn absorb(&mut self, other: &BssidTable) -> Vec<u32> {
        other.names.iter().map(|n| self.intern(n)).collect()
    }

    /// The lower-case MAC address of id `id`; an id past the table (a hand-built dataset that
    /// [`Dataset::check_bssids`] would reject) gives "".
    pub fn name(&self, id: u32) -> &str {
        self.names.get(id as usize).map_or("", String::as_str)
    }

    /// Number of distinct BSSIDs.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True when no BSSID has been interned.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// One access point heard in a scan.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reading {
    /// The access point's BSSID id in the dataset's [`BssidTable`].
    pub bssid: u32,
    /// Received signal strength, dBm (negative).
    pub rss_dbm: f64,
}

/// One WiFi scan: the readings reported together at time `t`, sorted by BSSID id, each BSSID once.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scan {
    /// Time of the scan, s.
    pub t: f64,
    /// The access points heard.
    pub readings: Vec<Reading>,
}

/// A raw accelerometer sample (m/s^2, device frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccelSample {
    /// Time of the sample, s.
    pub t: f64,
    /// Acceleration along the device's x, y and z axes, m/s^2.
    pub a: [f64; 3],
}

impl AccelSample {
    /// The acceleration's norm, m/s^2.
    pub fn magnitude(&self) -> f64 {
        (self.a[0] * self.a[0] + self.a[1] * self.a[1] + self.a[2] * self.a[2]).sqrt()
    }
}

/// A compass heading in the map frame: radians counter-clockwise from +x (east).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeadingSample {
    /// Time of the sample, s.
    pub t: f64,
    /// The heading, rad counter-clockwise from +x (east).
    pub heading: f64,
}

/// A pose from visual-inertial odometry (Tango-style), in the user's own frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimedPose {
    /// Time of the pose, s.
    pub t: f64,
    /// The pose in the user's odometry frame (m, rad).
    pub pose: Pose2,
}

/// A ground-truth position (a surveyed waypoint or a reference track), map frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GroundTruth {
    /// Time of the position, s.
    pub t: f64,
    /// Map x (east), m.
    pub x: f64,
    /// Map y (north), m.
    pub y: f64,
}

/// Everything one user's phone logged. Every stream is sorted by time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UserLog {
    /// The user's name (its folder's, or its ILC walk file's without `.txt`).
    pub name: String,
    /// Where it came from (a folder or a walk file), for messages.
    pub source: PathBuf,
    /// The phone that recorded it, when the log says (ILC headers' brand and model, `user.toml`): one
    /// phone's walks recorded back to back can be chained (`[chain]`).
    pub device: Option<String>,
    /// The WiFi scans.
    pub scans: Vec<Scan>,
    /// Visual-inertial odometry poses (Tango-style); empty when the log has none.
    pub odometry: Vec<TimedPose>,
    /// Raw accelerometer samples, for the step counter; empty when the log has none.
    pub accelerometer: Vec<AccelSample>,
    /// Compass headings in the map frame; empty when the log has none.
    pub heading: Vec<HeadingSample>,
    /// Ground-truth positions, for evaluation only; empty when the log has none.
    pub ground_truth: Vec<GroundTruth>,
}

impl UserLog {
    /// Heading at time `t`, interpolated on the circle between the two nearest samples (held at the ends).
    pub fn heading_at(&self, t: f64) -> Option<f64> {
        interpolate_heading(&self.heading, t)
    }
}

/// A dataset: several users in one building, with one BSSID table.
#[derive(Clone, Debug, Default)]
pub struct Dataset {
    /// The dataset's name: its folder's, or for ILC the last two parts of its path (`site1/F4`).
    pub name: String,
    /// The folder or walk file it was read from.
    pub source: PathBuf,
    /// Every user's log.
    pub users: Vec<UserLog>,
    /// The BSSID ids of all the users' readings.
    pub bssids: BssidTable,
    /// Things skipped or repaired while reading, each naming its file.
    pub warnings: Vec<String>,
    /// Records of types rfslam does not use (ILC `TYPE_BEACON`, ...), skipped, counted by type.
    pub skipped_records: std::collections::BTreeMap<String, usize>,
    /// The floor's outlines in its metres, when the dataset has them (ILC floors).
    pub floor_plan: Option<floor_plan::FloorPlan>,
    /// Its users' walks start at different places (ILC floors, simulations with `--start-anywhere`), not
    /// together as in the paper's experiment: `start.protocol = "auto"` then does not join them.
    pub walks_start_apart: bool,
}

impl Dataset {
    /// Every reading's BSSID id is in the table: readers guarantee it, a dataset built by hand may
    /// not. The error names the walk and the scan.
    pub fn check_bssids(&self) -> std::result::Result<(), String> {
        for u in &self.users {
            for s in &u.scans {
                if let Some(r) = s
                    .readings
                    .iter()
                    .find(|r| r.bssid as usize >= self.bssids.len())
                {
                    return Err(format!(
                        "{}: the scan at t = {} s reads BSSID id {}, past the dataset's table of {}",
                        u.source.display(),
                        s.t,
                        r.bssid,
                        self.bssids.len()
                    ));
                }
            }
        }
        Ok(())
    }

    /// A 64-bit FNV-1a hash of every user's name and ground truth (times and positions, bit for bit), in
    /// hex: what an estimate is measured against. `rfslam run` records it and `rfslam eval` checks it, so
    /// an estimate is never scored against another building's truth. It leaves out the scans, which reader
    /// options (such as ILC's cached entries) change.
    pub fn truth_fingerprint(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for b in bytes {
                h = (h ^ u64::from(*b)).wrapping_mul(0x0100_0000_01b3);
            }
        };
        for u in &self.users {
            eat(u.name.as_bytes());
            eat(&(u.ground_truth.len() as u64).to_le_bytes());
            for g in &u.ground_truth {
                for v in [g.t, g.x, g.y] {
                    eat(&v.to_bits().to_le_bytes());
                }
            }
        }
        format!("{h:016x}")
    }

    /// Opens a dataset, recognising the layout: an rfslam dataset folder, an ILC floor folder (with
    /// `path_data_files/`), or a single ILC walk file (`.txt` or `.txt.gz`).
    pub fn open(path: &Path, options: &ilc::IlcOptions) -> Result<Dataset> {
        if path.is_file() {
            if path
                .extension()
                .is_some_and(|e| e == "g2o" || e == "graph" || e == "toro")
            {
                return Err(Error::Invalid(format!(
                    "{} is a pose graph, not a dataset of phone logs: solve it with `rfslam solve`",
                    path.display()
                )));
            }
            return ilc::read_walks(&[path.to_path_buf()], path, options);
        }
        if !path.is_dir() {
            return Err(Error::Invalid(format!(
                "{}: no such file or folder",
                path.display()
            )));
        }
        if path.join("path_data_files").is_dir() {
            return ilc::read_floor(path, options);
        }
        format::read_dataset(path)
    }

    /// Number of scans, all users'.
    pub fn num_scans(&self) -> usize {
        self.users.iter().map(|u| u.scans.len()).sum()
    }

    /// The logs of the users `users` indexes, in that order (a track's log, by its user index).
    pub fn logs_of(&self, users: &[usize]) -> Vec<&UserLog> {
        users.iter().map(|&u| &self.users[u]).collect()
    }
}

/// Circular interpolation of a sorted heading series.
pub fn interpolate_heading(series: &[HeadingSample], t: f64) -> Option<f64> {
    let first = series.first()?;
    let last = series.last()?;
    if t <= first.t {
        return Some(first.heading);
    }
    if t >= last.t {
        return Some(last.heading);
    }
    let k = series.partition_point(|s| s.t <= t);
    let (a, b) = (series[k - 1], series[k]);
    let span = b.t - a.t;
    if span <= 0.0 {
        return Some(b.heading);
    }
    let d = rfslam_graph::variables::wrap_angle(b.heading - a.heading);
    Some(rfslam_graph::variables::wrap_angle(
        a.heading + d * (t - a.t) / span,
    ))
}

/// Sorts a stream by time (stable) and drops exact duplicate times, keeping the first; returns how many
/// entries were out of order and how many were duplicates.
pub(crate) fn sort_and_dedup<T>(v: &mut Vec<T>, time: impl Fn(&T) -> f64) -> (usize, usize) {
    let out_of_order = v.windows(2).filter(|w| time(&w[1]) < time(&w[0])).count();
    v.sort_by(|a, b| time(a).total_cmp(&time(b)));
    let before = v.len();
    v.dedup_by(|b, a| time(a) == time(b));
    (out_of_order, before - v.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interns_case_insensitively_in_order() {
        let mut t = BssidTable::default();
        assert_eq!(t.intern("AA:bb:cc:00:11:22"), 0);
        assert_eq!(t.intern("11:22:33:44:55:66"), 1);
        assert_eq!(t.intern("aa:BB:cc:00:11:22"), 0);
        assert_eq!(t.name(1), "11:22:33:44:55:66");
    }

    #[test]
    fn heading_interpolates_across_the_wrap() {
        let s = [
            HeadingSample {
                t: 0.0,
                heading: 3.0,
            },
            HeadingSample {
                t: 1.0,
                heading: -3.0,
            },
        ];
        let h = interpolate_heading(&s, 0.5).unwrap();
        assert!((h.abs() - std::f64::consts::PI).abs() < 1e-9, "{h}");
        assert_eq!(interpolate_heading(&s, -1.0), Some(3.0));
        assert_eq!(interpolate_heading(&[], 0.0), None);
    }

    #[test]
    fn sorting_counts_disorder_and_duplicates() {
        let mut v = vec![1.0, 3.0, 2.0, 2.0, 4.0];
        assert_eq!(sort_and_dedup(&mut v, |x| *x), (1, 1));
        assert_eq!(v, vec![1.0, 2.0, 3.0, 4.0]);
    }
}
