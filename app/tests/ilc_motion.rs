//! Phone logs to motion on real data: the ILC 2.0 floors of ../shared/data/ilc20 (skipped when absent).
mod common;

use rfslam::dataset::{ilc::IlcOptions, Dataset};
use rfslam::stages::evaluate::pdr_at_waypoints;
use rfslam::stages::motion::{Pdr, StepLength};
use rfslam::stages::turning::TurnDetector;

fn floor(name: &str, test: &str) -> Option<Dataset> {
    let dir = common::shared_or_skip(&format!("ilc20/site1/{name}"), test)?;
    Some(Dataset::open(&dir, &IlcOptions::default()).unwrap())
}

#[test]
fn reads_whole_floors() {
    let Some(f4) = floor("F4", "reads_whole_floors") else {
        return;
    };
    assert_eq!(f4.users.len(), 109);
    assert_eq!(f4.num_scans(), 1940);
    let readings: usize = f4
        .users
        .iter()
        .flat_map(|u| &u.scans)
        .map(|s| s.readings.len())
        .sum();
    assert!((100.0..140.0).contains(&(readings as f64 / f4.num_scans() as f64)));
    for u in &f4.users {
        assert!(
            u.accelerometer.windows(2).all(|w| w[0].t < w[1].t),
            "{} accelerometer sorted",
            u.name
        );
        assert!(u.scans.windows(2).all(|w| w[0].t < w[1].t));
        assert!(
            u.scans
                .iter()
                .all(|s| s.readings.windows(2).all(|r| r[0].bssid < r[1].bssid)),
            "one reading per BSSID"
        );
        assert!(u.ground_truth.len() >= 2);
    }
    let Some(b1) = floor("B1", "reads_whole_floors") else {
        return;
    };
    assert_eq!(b1.users.len(), 157);
    // One B1 walk has no WiFi at all: loaded, with a warning naming it.
    assert!(b1
        .warnings
        .iter()
        .any(|w| w.contains("5ddb93079191710006b5763b") && w.contains("no WiFi")));
}

/// Measured on this project's machine (see docs/MOTION.md); the bounds leave about 10 % of margin.
#[test]
fn step_counter_pdr_at_the_waypoints() {
    for (name, median_max, rmse_max) in [("F4", 3.2, 5.1), ("B1", 3.45, 5.25)] {
        let Some(ds) = floor(name, "step_counter_pdr_at_the_waypoints") else {
            return;
        };
        let ev = pdr_at_waypoints(&ds, &Pdr::default());
        let e = ev.errors;
        eprintln!(
            "{name}: {} waypoints, mean {:.2} median {:.2} p90 {:.2} max {:.2} rmse {:.2}; distance ratio {:.3} ({:.3}-{:.3})",
            e.count, e.mean, e.median, e.p90, e.max, e.rmse, ev.distance_ratio_median, ev.distance_ratio_q1, ev.distance_ratio_q3
        );
        assert!(ev.skipped.is_empty(), "{:?}", ev.skipped);
        assert!(
            e.median <= median_max && e.rmse <= rmse_max,
            "{name}: median {} rmse {}",
            e.median,
            e.rmse
        );
        // The step counter neither misses nor invents many steps: distance within 10 % of the waypoints'.
        assert!(
            (0.9..=1.1).contains(&ev.distance_ratio_median),
            "{name}: ratio {}",
            ev.distance_ratio_median
        );
        assert!(ev.distance_ratio_q3 - ev.distance_ratio_q1 < 0.25);
        let weinberg = pdr_at_waypoints(
            &ds,
            &Pdr {
                step_length: StepLength::Weinberg {
                    k: 0.45,
                    min: 0.3,
                    max: 1.2,
                },
                ..Default::default()
            },
        );
        eprintln!(
            "{name} weinberg: median {:.2} rmse {:.2} ratio {:.3}",
            weinberg.errors.median, weinberg.errors.rmse, weinberg.distance_ratio_median
        );
        assert!(weinberg.errors.median <= median_max + 0.3);
        // Headings snapped to the floor's walking directions (`rfslam pdr --building-axes`). Measured:
        // RMSE 4.62 -> 3.96 m (F4), 4.76 -> 4.50 m (B1); medians 2.85 -> 2.63, 3.11 -> 2.89 m.
        let axes =
            rfslam::stages::evaluate::learn_building_axes(&ds, &Pdr::default(), 0.35, 0.3).unwrap();
        let snapped = pdr_at_waypoints(
            &ds,
            &Pdr {
                axes: Some(axes),
                ..Default::default()
            },
        );
        eprintln!(
            "{name} building axes {:.1} deg: median {:.2} rmse {:.2}",
            axes.theta.to_degrees(),
            snapped.errors.median,
            snapped.errors.rmse
        );
        assert!(snapped.errors.rmse < 0.97 * e.rmse && snapped.errors.median < e.median);
    }
}

#[test]
fn turns_on_real_walks_are_few_and_real() {
    let Some(ds) = floor("F4", "turns_on_real_walks_are_few_and_real") else {
        return;
    };
    // The paper's w = 40 exceeds most ILC walks (median ~15 scans); a window of 10 poses fits them.
    let det = TurnDetector {
        window: 10,
        ..Default::default()
    };
    let mut turns = 0;
    let mut nodes = 0;
    for u in &ds.users {
        let h: Vec<f64> = u.scans.iter().filter_map(|s| u.heading_at(s.t)).collect();
        nodes += h.len();
        turns += det.detect(&h).len();
    }
    eprintln!("F4: {turns} turns over {nodes} scan poses");
    assert!(
        turns > 20 && turns < nodes / 5,
        "{turns} turns in {nodes} poses"
    );
}

#[test]
fn bad_walks_do_not_stop_a_floor() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "bad_walks_do_not_stop_a_floor")
    else {
        return;
    };
    let scratch = common::scratch("ilc_bad");
    let floor = scratch.join("floor");
    let walks = floor.join("path_data_files");
    std::fs::create_dir_all(&walks).unwrap();
    let src = std::fs::read_dir(dir.join("path_data_files"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .min()
        .unwrap();
    let bytes = std::fs::read(&src).unwrap();
    std::fs::write(walks.join("a_good.txt.gz"), &bytes).unwrap();
    std::fs::write(walks.join("b_truncated.txt.gz"), &bytes[..bytes.len() / 3]).unwrap();
    std::fs::write(walks.join("c_noaccel.txt"), "1000\tTYPE_WAYPOINT\t1\t2\n5000\tTYPE_WAYPOINT\t4\t2\n3000\tTYPE_WIFI\tx\taa:bb:cc:dd:ee:ff\t-50\t2412\t2999\n").unwrap();
    std::fs::write(walks.join("d_garbage.txt"), "not a log\n\u{1}\u{2}\n").unwrap();
    let ds = Dataset::open(&floor, &IlcOptions::default()).unwrap();
    let names: Vec<&str> = ds.users.iter().map(|u| u.name.as_str()).collect();
    assert_eq!(names, ["a_good", "c_noaccel"]);
    let w = ds.warnings.join("\n");
    assert!(
        w.contains("b_truncated.txt.gz") && w.contains("truncated"),
        "{w}"
    );
    assert!(w.contains("c_noaccel.txt: no accelerometer"), "{w}");
    assert!(w.contains("d_garbage.txt"), "{w}");
    // Dead reckoning the walk without an accelerometer is an error naming it, not a panic.
    let ev = pdr_at_waypoints(&ds, &Pdr::default());
    assert_eq!(ev.walks.len(), 1);
    assert!(ev
        .skipped
        .iter()
        .any(|s| s.contains("c_noaccel") && s.contains("accelerometer")));
}

#[test]
fn convert_round_trips_a_floor() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "convert_round_trips_a_floor") else {
        return;
    };
    let out = common::scratch("ilc_convert").join("f4");
    let o = std::process::Command::new(common::rfslam_bin())
        .arg("convert")
        .arg(&dir)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    let b = Dataset::open(&out, &IlcOptions::default()).unwrap();
    assert_eq!(a.users.len(), b.users.len());
    assert_eq!(a.num_scans(), b.num_scans());
    assert_eq!(a.bssids.len(), b.bssids.len());
    assert_eq!(a.users[5].accelerometer, b.users[5].accelerometer);
    assert_eq!(a.users[5].ground_truth, b.users[5].ground_truth);
    // Converting into an existing, non-empty folder is refused.
    let o = std::process::Command::new(common::rfslam_bin())
        .arg("convert")
        .arg(&dir)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
}

/// A floor as an older logger or a phone without a rotation-vector sensor writes it: every
/// `TYPE_ROTATION_VECTOR` line and every WiFi line's `last_seen_ms` removed. The compass comes from the
/// accelerometer, magnetometer and gyroscope (`dataset::compass`), cached WiFi entries are told by their
/// repeated RSS, and the dead reckoning stays close to the full logs'.
#[test]
fn floors_without_rotation_vector_or_last_seen() {
    for (name, rmse_max) in [("F4", 5.2), ("B1", 5.8)] {
        let test = "floors_without_rotation_vector_or_last_seen";
        let Some(dir) = common::shared_or_skip(&format!("ilc20/site1/{name}"), test) else {
            return;
        };
        let floor = common::scratch(&format!("ilc_stripped_{name}")).join(name);
        let walks = floor.join("path_data_files");
        std::fs::create_dir_all(&walks).unwrap();
        std::fs::copy(dir.join("floor_info.json"), floor.join("floor_info.json")).unwrap();
        let mut files: Vec<_> = std::fs::read_dir(dir.join("path_data_files"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        files.sort();
        for f in &files {
            let mut text = String::new();
            std::io::Read::read_to_string(
                &mut flate2::read::GzDecoder::new(std::fs::File::open(f).unwrap()),
                &mut text,
            )
            .unwrap();
            let stripped: Vec<String> = text
                .lines()
                .filter(|l| !l.contains("\tTYPE_ROTATION_VECTOR\t"))
                .map(|l| {
                    if l.contains("\tTYPE_WIFI\t") {
                        l.split('\t').take(6).collect::<Vec<_>>().join("\t")
                    } else {
                        l.to_string()
                    }
                })
                .collect();
            let out = f.file_name().unwrap().to_string_lossy().replace(".gz", "");
            std::fs::write(walks.join(out), stripped.join("\n")).unwrap();
        }
        let full = Dataset::open(&dir, &IlcOptions::default()).unwrap();
        let old = Dataset::open(&floor, &IlcOptions::default()).unwrap();
        assert_eq!(old.users.len(), full.users.len());
        let w = old.warnings.join("\n");
        assert!(
            w.contains("the compass heading is computed from the accelerometer")
                && w.contains("without last_seen_ms"),
            "{w}"
        );
        // The compass against the rotation vector, at the rotation vector's times.
        let mut off: Vec<f64> = Vec::new();
        for (a, b) in full.users.iter().zip(&old.users) {
            let mut k = 0;
            for h in &a.heading {
                while k + 1 < b.heading.len() && b.heading[k].t < h.t {
                    k += 1;
                }
                if b.heading.get(k).is_some_and(|s| s.t == h.t) {
                    off.push(
                        rfslam_graph::variables::wrap_angle(b.heading[k].heading - h.heading).abs(),
                    );
                }
            }
        }
        off.sort_by(f64::total_cmp);
        let median = off[off.len() / 2].to_degrees();
        let p90 = off[off.len() * 9 / 10].to_degrees();
        // WiFi entries kept: the RSS rule against last_seen_ms.
        let entries = |ds: &Dataset| -> usize {
            ds.users
                .iter()
                .flat_map(|u| &u.scans)
                .map(|s| s.readings.len())
                .sum()
        };
        let kept = entries(&old) as f64 / entries(&full) as f64;
        let ev = pdr_at_waypoints(&old, &Pdr::default());
        let e = ev.errors;
        eprintln!(
            "{name} stripped: compass off the rotation vector by {median:.2} deg (median, p90 {p90:.2}, {} samples); WiFi entries kept {kept:.3} of last_seen_ms's; PDR median {:.2} rmse {:.2}",
            off.len(),
            e.median,
            e.rmse
        );
        assert!(off.len() > 100_000 && median < 2.0 && p90 < 6.0);
        assert!((0.9..1.2).contains(&kept), "{kept}");
        assert!(ev.skipped.is_empty(), "{:?}", ev.skipped);
        assert!(e.rmse <= rmse_max, "{name}: rmse {}", e.rmse);
    }
}

/// A step length no walker takes is an error before any file is read, not a dead reckoning of
/// zero-length steps.
#[test]
fn pdr_refuses_a_step_length_out_of_range() {
    for (args, expect) in [
        (
            &["--step-length", "1e-308"][..],
            "--step-length: metres must be in [0.1, 3] m",
        ),
        (
            &["--step-model", "weinberg", "--weinberg-k=-1"][..],
            "--weinberg-k: Weinberg needs k > 0",
        ),
    ] {
        let o = std::process::Command::new(common::rfslam_bin())
            .arg("pdr")
            .arg("no-such-dataset")
            .args(args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && err.contains(expect),
            "{args:?}: {err}"
        );
    }
}
