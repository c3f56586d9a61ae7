//! The run folder `rfslam run` writes and `rfslam eval` reads back, side by side: its layout, the
//! writers of each file (`tables`, `report`, `interchange`) and the reader (`read`). Everything is
//! written into a fresh folder beside `OUT` and renamed into place, so a failed run leaves nothing.
mod interchange;
mod plots;
pub mod read;
mod report;
pub use report::RunReport;
mod tables;

pub use interchange::{read_tum, tum_lines, VERTICES_HEADER};
pub use read::{read_run, run_protocol};
pub use tables::{LOOPS_HEADER, RADIO_MAP_HEADER, TRAJECTORY_HEADER};

use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::io::output::write_dir_atomically;
use crate::pipeline::PipelineResult;
use std::path::Path;

/// Where each walk's trajectories go: `NAME.csv` (estimate, odometry, truth), and for evo `NAME.tum`,
/// `NAME.odometry.tum` and `NAME.truth.tum`.
pub const TRAJECTORIES: &str = "trajectories";

/// Which radio map files a run folder gets (a reprocessing of hundreds of buildings need not keep
/// tens of MB of radio map each).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum RadioMapFormat {
    /// `radio_map.csv` and `radio_map.json` (what `rfslam localize` reads).
    #[default]
    Both,
    /// `radio_map.csv` only.
    Csv,
    /// `radio_map.csv.gz`.
    CsvGz,
    /// `radio_map.json` only.
    Json,
    /// No radio map.
    None,
}

/// What a run folder holds beyond its fixed files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriteOptions {
    /// Which radio map files to write.
    pub radio_map: RadioMapFormat,
}

/// Writes everything into `out`, which must not exist or be empty.
pub fn write_run(r: &PipelineResult, ds: &Dataset, out: &Path, opts: &WriteOptions) -> Result<()> {
    write_dir_atomically(out, |dir| write_run_into(r, ds, dir, opts))
}

/// `dir/name`, created if missing. Not `create_dir_all`: a batch stopped by a signal removes `dir`
/// while its run may still be writing, and the run must fail then rather than build `dir` again.
pub(crate) fn subfolder(dir: &Path, name: &str) -> Result<std::path::PathBuf> {
    let p = dir.join(name);
    match std::fs::create_dir(&p) {
        Err(e) if e.kind() != std::io::ErrorKind::AlreadyExists => Err(Error::io(&p, e)),
        _ => Ok(p),
    }
}

/// Writes everything into the (empty) folder `dir`.
pub fn write_run_into(
    r: &PipelineResult,
    ds: &Dataset,
    dir: &Path,
    opts: &WriteOptions,
) -> Result<()> {
    let traj = subfolder(dir, TRAJECTORIES)?;
    tables::write_trajectories(r, ds, &traj)?;
    interchange::write_tum(r, ds, &traj)?;
    tables::write_radio_map(r, ds, dir, opts.radio_map)?;
    interchange::write_graphs(r, dir)?;
    tables::write_loops(r, &dir.join("loops.csv"))?;
    r.radio.model.save(&dir.join("model.json"))?;
    report::write_report(r, ds, &dir.join("report.json"))?;
    write(&dir.join("summary.txt"), &r.full_report(&ds.name, None))?;
    if let Some(field) = (r.floor_plan.as_ref()).and_then(|p| p.area.distance_field()) {
        write(&dir.join("walkable_distance.txt"), &field)?;
    }
    plots::write_plots(r, ds, dir)
}

pub(crate) fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::io(path, e))
}

/// `name` as a file name: anything but letters, digits and `-_.` becomes `_`.
pub fn safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

rfslam_graph::names!(RadioMapFormat, "radio map format" { Both => "both", Csv => "csv", CsvGz => "csv.gz", Json => "json", None => "none" });
crate::value_enum!(RadioMapFormat);
