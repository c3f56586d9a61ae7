//! `rfslam localize`: walks placed on a radio map, or measured leave-one-walk-out.
use clap::Args;
use rfslam::error::{Error, Result};
use std::io::IsTerminal;
use std::path::PathBuf;

use super::{open_dataset, PipelineArgs};

#[derive(Args)]
pub(super) struct LocalizeArgs {
    /// The walk(s) to place (ILC walk file or rfslam dataset); with --leave-one-out, a floor.
    input: PathBuf,
    /// The radio map (`radio_map.json` of `rfslam run`).
    #[arg(
        long,
        required_unless_present = "leave_one_out",
        conflicts_with = "leave_one_out"
    )]
    map: Option<PathBuf>,
    /// Each walk of the floor in turn: left out of a pipeline run (with --config) whose estimate is
    /// the map, then placed on it; prints the errors beside the anchored raw PDR of the same walks.
    #[arg(long)]
    leave_one_out: bool,
    /// With --leave-one-out: put the map's fingerprints at the other walks' ground truth instead of
    /// the pipeline's estimate (evaluation only: what the WiFi matching allows on a perfect map).
    #[arg(long, requires = "leave_one_out")]
    truth_map: bool,
    /// Write the placed walks here (CSV: user, t, x, y, theta); with --leave-one-out, a folder (which
    /// must not exist or be empty) for `leave_one_out.csv` (per walk), `errors.svg` and `summary.md`.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Draw the placed walks over the map's fingerprints (and their ground truth, when they have some)
    /// into this SVG file, which must not exist.
    #[arg(long, conflicts_with = "leave_one_out")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    pipeline: PipelineArgs,
}

pub(super) fn run_localize(a: LocalizeArgs) -> Result<()> {
    let config = a.pipeline.config()?;
    let mut ds = open_dataset(&a.input, false)?;
    if a.leave_one_out {
        if let Some(out) = &a.out {
            rfslam::io::output::check_output_dir(out)?;
        }
        let positions = if a.truth_map {
            rfslam::commands::experiments::MapPositions::GroundTruth
        } else {
            rfslam::commands::experiments::MapPositions::Estimate
        };
        let r = rfslam::commands::experiments::leave_one_out(
            &ds,
            &config,
            positions,
            std::io::stderr().is_terminal(),
        )?;
        for f in &r.failed {
            eprintln!("rfslam: warning: not localised: {f}");
        }
        let summary = r.summary(&ds.name, positions);
        print!("{summary}");
        if let Some(out) = &a.out {
            let title = format!(
                "{}: leave-one-walk-out, {} walks{}",
                ds.name,
                r.walks,
                if a.truth_map {
                    ", map at the ground truth"
                } else {
                    ""
                }
            );
            rfslam::io::output::write_dir_atomically(out, |dir| {
                let w = |name: &str, text: &str| {
                    let p = dir.join(name);
                    std::fs::write(&p, text).map_err(|e| Error::io(&p, e))
                };
                w("leave_one_out.csv", &r.csv())?;
                w("errors.svg", &r.error_plot(&title).render())?;
                w("summary.md", &summary)
            })?;
            println!("wrote {}", out.display());
        }
        return Ok(());
    }
    if let Some(out) = [&a.out, &a.plot].into_iter().flatten().find(|o| o.exists()) {
        return Err(Error::Invalid(format!(
            "{} exists: rfslam does not overwrite it",
            out.display()
        )));
    }
    let map_path = a.map.expect("clap requires it");
    let map = rfslam::stages::localize::RadioMap::load(&map_path, &mut ds.bssids, &config)?;
    if let Some(m) = map.overridden_measure() {
        eprintln!(
            "rfslam: warning: {} was built from fingerprints of RSS >= {} dBm ({} weighting); the config's {} dBm ({}) is used instead",
            map_path.display(),
            m.threshold(),
            m.weighting().name(),
            map.measure().threshold(),
            map.measure().weighting().name()
        );
    }
    // The walks are read as the map was.
    let mut config = config;
    config.fingerprint = map.measure().clone();
    if config.localize.map_uncertainty && !map.has_covariances() {
        eprintln!(
            "rfslam: warning: localize.map_uncertainty is on but {} has no position covariances (write it with solver.marginals = true): the plain kernel is used",
            map_path.display()
        );
    }
    let mut rows: Vec<Vec<String>> = Vec::new();
    // Each walk from its own PDR started at the origin (the config's start protocol is the map's); all
    // at once, reported in the input's order.
    use rayon::prelude::*;
    let placed: Vec<_> = (0..ds.users.len())
        .into_par_iter()
        .map(|u| rfslam::stages::localize::localize_user(u, &ds.users[u], &map, &config))
        .collect();
    let mut drawn = Vec::new();
    for (log, placed) in ds.users.iter().zip(placed) {
        let w = match placed {
            Ok(Some(w)) => w,
            Ok(None) => {
                eprintln!(
                    "rfslam: warning: {}: fewer than two scans with motion",
                    log.name
                );
                continue;
            }
            Err(e) => {
                // Most errors name the walk already.
                let e = e.to_string();
                if e.contains(&log.name) {
                    eprintln!("rfslam: warning: {e}");
                } else {
                    eprintln!("rfslam: warning: {}: {e}", log.name);
                }
                continue;
            }
        };
        let (track, l) = (&w.track, &w.placed);
        for (n, p) in track.nodes.iter().zip(&l.poses) {
            rows.push(vec![
                log.name.clone(),
                n.t.to_string(),
                p.x.to_string(),
                p.y.to_string(),
                p.theta.to_string(),
            ]);
        }
        let errors = rfslam::stages::localize::errors_at_ground_truth(track, &l.poses, log);
        let e = rfslam::stages::evaluate::ErrorStats::from_errors(&errors);
        if e.count > 0 {
            println!(
                "{}: {} of {} nodes matched the map (PDR turned {:+.3} rad by the fit, margin {:.1} over any place {} m away); error at {} waypoints: mean {:.2}, median {:.2}, max {:.2} m",
                log.name, l.matched, l.poses.len(), l.fit.rotation, l.fit.margin, rfslam::stages::localize::AMBIGUITY_DISTANCE, e.count, e.mean, e.median, e.max
            );
        } else {
            println!(
                "{}: {} of {} nodes matched the map (PDR turned {:+.3} rad by the fit, margin {:.1} over any place {} m away)",
                log.name,
                l.matched,
                l.poses.len(),
                l.fit.rotation,
                l.fit.margin,
                rfslam::stages::localize::AMBIGUITY_DISTANCE
            );
        }
        drawn.push((log, w));
    }
    // A file of headers alone, and exit status 0, would read as a success.
    if drawn.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: none of its {} walks could be placed on {} (the warnings above say why)",
            a.input.display(),
            ds.users.len(),
            map_path.display()
        )));
    }
    if let Some(out) = &a.out {
        let csv = rfslam::io::output::csv_table(&["user", "t", "x", "y", "theta"], rows);
        rfslam::io::output::write_file_atomically(out, csv.as_bytes())?;
        println!("wrote {}", out.display());
    }
    if let Some(path) = &a.plot {
        let walks: Vec<_> = drawn.iter().map(|(log, w)| (*log, w)).collect();
        let svg = rfslam::stages::localize::placement_plot(&map, &walks).render();
        rfslam::io::output::write_file_atomically(path, svg.as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}
