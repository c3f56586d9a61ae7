//! Every report rfslam writes, rfslam reads: `report.json` of generated degenerate runs (one walk, no
//! loops, no WiFi, no ground truth, under each start protocol) is written, read back with
//! `RunReport::read` and written again, byte for byte. A figure that does not exist (the median of no
//! loops) is `null` on both sides, never NaN, infinity or `-0.0`.
mod common;

use common::pipeline::deafen;
use rfslam::config::{Config, MotionSource, StartProtocol};
use rfslam::dataset::Dataset;
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::run_folder::{write_run, RunReport, WriteOptions};
use rfslam::simulate::{simulate, SimConfig};

/// The ways a building can be degenerate, each applied to a generated dataset.
#[derive(Clone, Copy, Debug)]
enum Case {
    AsGenerated,
    OneWalk,
    /// One user heard no WiFi (a building where no user did is an error: nothing to map).
    NoWifi,
    NoGroundTruth,
    /// No loops: every user hears only BSSIDs of its own, and turning matching is off.
    NoLoops,
}

fn dataset(case: Case, seed: u64) -> Dataset {
    let users = if matches!(case, Case::OneWalk) { 1 } else { 2 };
    let mut ds = simulate(&SimConfig {
        users,
        duration: 120.0,
        seed,
        ..Default::default()
    });
    match case {
        Case::NoWifi => ds.users[0].scans.clear(),
        Case::NoGroundTruth => ds.users.iter_mut().for_each(|u| u.ground_truth.clear()),
        Case::NoLoops => (0..ds.users.len()).for_each(|u| deafen(&mut ds, u)),
        Case::AsGenerated | Case::OneWalk => {}
    }
    ds
}

fn options(case: Case, protocol: StartProtocol) -> PipelineOptions {
    let mut config = Config::default();
    config.solver.backend = "rust".into();
    config.motion.source = MotionSource::Step;
    config.start.protocol = protocol;
    if matches!(case, Case::NoLoops) {
        config.turning.enabled = false;
    }
    PipelineOptions {
        config,
        ..Default::default()
    }
}

#[test]
fn every_report_of_a_degenerate_run_reads_back_as_written() {
    let root = common::scratch("report_roundtrip");
    let mut read = 0;
    for case in [
        Case::AsGenerated,
        Case::OneWalk,
        Case::NoWifi,
        Case::NoGroundTruth,
        Case::NoLoops,
    ] {
        for protocol in [
            StartProtocol::Common,
            StartProtocol::Anchored,
            StartProtocol::Unknown,
            StartProtocol::Seeded,
        ] {
            for seed in [3, 31] {
                let what = format!("{case:?} {protocol:?} seed {seed}");
                let ds = dataset(case, seed);
                let r = match run(&ds, &options(case, protocol)) {
                    Ok(r) => r,
                    // Anchored and seeded starts need waypoints: a clear error, not a report.
                    Err(e) if matches!(case, Case::NoGroundTruth) => {
                        assert!(e.to_string().contains("waypoint"), "{what}: {e}");
                        continue;
                    }
                    Err(e) => panic!("{what}: {e}"),
                };
                if matches!(case, Case::NoLoops) {
                    let c = &r.counts;
                    assert_eq!((c.fingerprint_loops, c.turning_loops), (0, 0), "{what}");
                }
                let out = root.join(format!("{case:?}_{protocol:?}_{seed}"));
                write_run(&r, &ds, &out, &WriteOptions::default()).unwrap();
                let path = out.join("report.json");
                let written = std::fs::read_to_string(&path).unwrap();
                let negative_zero = written
                    .match_indices("-0.0")
                    .any(|(i, _)| !written[i + 4..].starts_with(|c: char| c.is_ascii_digit()));
                assert!(!negative_zero, "{what}: a negative zero in {written}");
                assert!(!written.contains("NaN"), "{what}");
                let back = RunReport::read(&path).unwrap_or_else(|e| panic!("{what}: {e}"));
                let again = serde_json::to_string_pretty(&back).unwrap();
                let first_change =
                    (again.lines().zip(written.lines()).enumerate()).find(|(_, (a, w))| a != w);
                assert!(
                    again == written,
                    "{what}: the report does not read back as written; line, read and written: {first_change:?}"
                );
                read += 1;
            }
        }
    }
    // A building where no one heard WiFi is a clear error, not a report.
    let mut deaf = dataset(Case::AsGenerated, 3);
    deaf.users.iter_mut().for_each(|u| u.scans.clear());
    let e = run(&deaf, &options(Case::AsGenerated, StartProtocol::Common)).err();
    assert!(format!("{e:?}").contains("WiFi"), "{e:?}");
    // Every case but the anchored and seeded runs without ground truth (2 seeds each) gave a report.
    assert_eq!(read, 5 * 4 * 2 - 4);
    // And `rfslam summarize` reads them all back, as a batch on Slurm does.
    let rows = rfslam::commands::batch::collect(&root, None).unwrap();
    assert_eq!(rows.len(), read);
    assert!(rows
        .iter()
        .all(|r| matches!(r.status, rfslam::commands::batch::Status::Done(_))));
    let table = rfslam::commands::batch::summary::markdown(&rows);
    assert!(!table.contains("NaN"), "{table}");
    std::fs::remove_dir_all(&root).ok();
}
