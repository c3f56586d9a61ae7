//! Reading a run folder back: each walk's estimate and odometry from its trajectory CSV (columns by
//! header name), and what `report.json` says of how the run measured itself.
use super::{safe, TRAJECTORY_HEADER};
use crate::config::StartProtocol;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::stages::motion::{Node, Track};
use rfslam_graph::variables::Pose2;
use std::path::Path;

/// Refuses a run whose `report.json` records another ground truth than `ds`'s (an estimate of one building
/// scored against another's truth would give plausible-looking garbage). Runs without a report, or from
/// versions that did not record it, are let through.
fn check_truth_fingerprint(out: &std::path::Path, ds: &Dataset) -> Result<()> {
    let path = out.join("report.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let report: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::parse(&path, e.line(), format!("not a run report: {e}")))?;
    let here = ds.truth_fingerprint();
    match report.get("truth_fingerprint").and_then(|v| v.as_str()) {
        Some(recorded) if recorded != here => Err(Error::Invalid(format!(
            "{}: this run was made from a dataset with another ground truth than {} (fingerprint {recorded}, \
             here {here}); evaluate it against the dataset it was run on",
            path.display(),
            ds.source.display(),
        ))),
        _ => Ok(()),
    }
}

/// The start protocol a run used, as its `report.json` records it (`None` without a report or the key):
/// it decides whether the run's accuracy was measured after an alignment (not under `anchored`).
pub fn run_protocol(out: &Path) -> Result<Option<StartProtocol>> {
    let path = out.join("report.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(None);
    };
    let report: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::parse(&path, e.line(), format!("not a run report: {e}")))?;
    Ok(report
        .pointer("/parameters/start/protocol")
        .and_then(|v| serde_json::from_value(v.clone()).ok()))
}

/// Reads `OUT/trajectories/*.csv` of a run back as tracks (odometry poses) and estimates, matched to the
/// dataset's users by name; returns them with the index of each track's user.
#[allow(clippy::type_complexity)]
pub fn read_run(
    out: &std::path::Path,
    ds: &Dataset,
) -> Result<(Vec<Track>, Vec<Vec<Pose2>>, Vec<usize>)> {
    check_truth_fingerprint(out, ds)?;
    let dir = out.join("trajectories");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .map_err(|e| Error::io(&dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "csv"))
        .collect();
    files.sort();
    let (mut tracks, mut est, mut users) = (Vec::new(), Vec::new(), Vec::new());
    for f in files {
        let name = f
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        // Files are named by `safe(user)`.
        let Some(u) = ds.users.iter().position(|u| safe(&u.name) == name) else {
            return Err(Error::Invalid(format!(
                "{}: no user {name:?} in the dataset",
                f.display()
            )));
        };
        let mut r = csv::Reader::from_path(&f)
            .map_err(|e| Error::Invalid(format!("{}: {e}", f.display())))?;
        let header = r
            .headers()
            .map_err(|e| Error::parse(&f, 1, e.to_string()))?
            .clone();
        // The columns by name, as the writer's header names them.
        let columns: Vec<usize> = TRAJECTORY_HEADER[..7]
            .iter()
            .map(|name| {
                header
                    .iter()
                    .position(|h| h == *name)
                    .ok_or_else(|| Error::parse(&f, 1, format!("no column {name:?}")))
            })
            .collect::<Result<_>>()?;
        let mut nodes = Vec::new();
        let mut e = Vec::new();
        for (k, rec) in r.records().enumerate() {
            let rec = rec.map_err(|e| Error::parse(&f, k + 2, e.to_string()))?;
            let v: Vec<f64> = columns
                .iter()
                .map(|&i| {
                    rec.get(i)
                        .and_then(|s| s.parse().ok())
                        .filter(|x: &f64| x.is_finite())
                })
                .collect::<Option<Vec<f64>>>()
                .ok_or_else(|| {
                    Error::parse(
                        &f,
                        k + 2,
                        format!(
                            "expected numbers in the columns {}",
                            TRAJECTORY_HEADER[..7].join(", ")
                        ),
                    )
                })?;
            // t, x, y, theta, odometry_x, odometry_y, odometry_theta: in the ranges a dataset holds.
            use crate::dataset::limits::Quantity::{Angle, Coordinate, Time};
            let ranges = [
                Time, Coordinate, Coordinate, Angle, Coordinate, Coordinate, Angle,
            ];
            for ((q, x), name) in ranges.iter().zip(&v).zip(TRAJECTORY_HEADER) {
                if let Some(why) = q.out_of_range(*x) {
                    return Err(Error::parse(&f, k + 2, format!("{name}: {why}")));
                }
            }
            // The writer's order; out of it, the ground truth would be matched to the wrong nodes.
            if let Some(last) = nodes.last().map(|n: &Node| n.t).filter(|&l| v[0] < l) {
                let why = format!(
                    "t {} is before the row above's {last}: rows are in time order",
                    v[0]
                );
                return Err(Error::parse(&f, k + 2, why));
            }
            e.push(Pose2::new(v[1], v[2], v[3]));
            nodes.push(Node {
                t: v[0],
                scan: k,
                pose: Pose2::new(v[4], v[5], v[6]),
                distance: 0.0,
            });
        }
        if nodes.is_empty() {
            return Err(Error::parse(&f, 1, "a header and no rows: no trajectory"));
        }
        tracks.push(Track {
            user: ds.users[u].name.clone(),
            nodes,
            ..Default::default()
        });
        est.push(e);
        users.push(u);
    }
    if tracks.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: no trajectories",
            dir.display()
        )));
    }
    Ok((tracks, est, users))
}
