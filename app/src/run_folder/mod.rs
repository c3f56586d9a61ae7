//! The run folder `rfslam run` writes and `rfslam eval` reads back, side by side: its layout, the
//! writers of each file (`tables`, `report`, `interchange`) and the reader (`read`). Everything is
//! written into a fresh folder beside `OUT` and renamed into place, so a failed run leaves nothing.
mod interchange;
mod plots;
pub mod read;
mod report;
mod tables;

pub use interchange::{read_tum, tum_lines, VERTICES_HEADER};
pub use read::{read_run, run_protocol};
pub use tables::{LOOPS_HEADER, RADIO_MAP_HEADER, TRAJECTORY_HEADER};

use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::output::write_dir_atomically;
use crate::pipeline::PipelineResult;
use std::path::Path;

/// Where each walk's trajectories go: `NAME.csv` (estimate, odometry, truth), and for evo `NAME.tum`,
/// `NAME.odometry.tum` and `NAME.truth.tum`.
pub const TRAJECTORIES: &str = "trajectories";

/// Writes everything into `out`, which must not exist or be empty.
pub fn write_run(r: &PipelineResult, ds: &Dataset, out: &Path) -> Result<()> {
    write_dir_atomically(out, |dir| {
        let traj = dir.join(TRAJECTORIES);
        std::fs::create_dir_all(&traj).map_err(|e| Error::io(&traj, e))?;
        tables::write_trajectories(r, ds, &traj)?;
        interchange::write_tum(r, ds, &traj)?;
        tables::write_radio_map(r, ds, dir)?;
        interchange::write_graphs(r, dir)?;
        tables::write_loops(r, &dir.join("loops.csv"))?;
        r.model.save(&dir.join("model.json"))?;
        report::write_report(r, ds, &dir.join("report.json"))?;
        write(&dir.join("summary.txt"), &r.full_report(&ds.name, None))?;
        plots::write_plots(r, ds, dir)
    })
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
