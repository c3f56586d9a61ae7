//! An ambiguous walk stays unplaced (issue 40): in a building of two parallel corridors whose WiFi is
//! the same, a walk down one of them fits the other as well, so the seeded protocol reports it unplaced
//! with the reason, and places nothing where it cannot tell.
use rfslam::config::{Config, MotionSource, StartProtocol};
use rfslam::dataset::{BssidTable, Dataset, GroundTruth, Reading, Scan, TimedPose, UserLog};
use rfslam::pipeline::{run, PipelineOptions};
use rfslam_graph::Pose2;

/// Corridor A runs along y = 0, corridor B along y = 30, both from x = 0 to 60 m. Every access point
/// has a twin mirrored across y = 15 under one BSSID, so a place in A and its mirror in B hear the same.
fn rss(ap: usize, x: f64, y: f64) -> f64 {
    let (ax, ay) = (5.0 * ap as f64 + 2.5, -3.0);
    let d = |yy: f64| ((x - ax).powi(2) + (y - yy).powi(2)).sqrt().max(1.0);
    let near = d(ay).min(d(30.0 - ay));
    -40.0 - 25.0 * near.log10()
}

/// A walk at 1 m/s along a corridor (`y`), from `x0` towards `x1`, with exact odometry in its own
/// frame, a scan a second and a waypoint every 10 s. With `twins` false corridor B's access points
/// have BSSIDs of their own, and the corridors are told apart.
fn walk(name: &str, y: f64, x0: f64, x1: f64, twins: bool, bssids: &mut BssidTable) -> UserLog {
    let length = (x1 - x0).abs();
    let dir = (x1 - x0).signum();
    let steps = (length * 10.0) as usize;
    let at = |k: usize| x0 + dir * k as f64 * 0.1;
    let odometry = (0..=steps)
        .map(|k| TimedPose {
            t: k as f64 * 0.1,
            pose: Pose2::new(k as f64 * 0.1, 0.0, 0.0),
        })
        .collect();
    let scans = (0..=length as usize)
        .map(|s| {
            let x = at(10 * s);
            let mut readings: Vec<Reading> = (0..12)
                .map(|ap| Reading {
                    bssid: bssids.intern(&format!(
                        "02:00:00:00:{:02x}:{ap:02x}",
                        u8::from(!twins && y > 15.0)
                    )),
                    rss_dbm: rss(ap, x, y).round(),
                })
                .collect();
            readings.sort_by_key(|r| r.bssid);
            Scan {
                t: s as f64,
                readings,
            }
        })
        .collect();
    let ground_truth = (0..=length as usize / 10)
        .map(|w| GroundTruth {
            t: 10.0 * w as f64,
            x: at(100 * w),
            y,
        })
        .collect();
    UserLog {
        name: name.into(),
        scans,
        odometry,
        ground_truth,
        ..Default::default()
    }
}

/// The seeded run of the two seeds and a walk down corridor A from x = 10 to 50 m.
fn seeded(twins: bool) -> rfslam::stages::seeded::SeededReport {
    let mut bssids = BssidTable::default();
    let users = vec![
        walk("seed_a", 0.0, 0.0, 60.0, twins, &mut bssids),
        walk("seed_b", 30.0, 0.0, 60.0, twins, &mut bssids),
        walk("twin", 0.0, 10.0, 50.0, twins, &mut bssids),
    ];
    let ds = Dataset {
        name: "twin-corridors".into(),
        users,
        bssids,
        walks_start_apart: true,
        ..Default::default()
    };
    let mut config = Config::default();
    config.solver.backend = "rust".into();
    config.motion.source = MotionSource::Tango;
    config.start.protocol = StartProtocol::Seeded;
    config.start.seed_walks = vec!["seed_a".into(), "seed_b".into()];
    let r = run(
        &ds,
        &PipelineOptions {
            config,
            ..Default::default()
        },
    )
    .unwrap();
    r.seeded.expect("a seeded report")
}

#[test]
fn a_walk_that_fits_two_corridors_stays_unplaced() {
    let s = seeded(true);
    eprintln!("placed {:?}, unplaced {:?}", s.placed, s.unplaced);
    assert_eq!(s.seeds, ["seed_a", "seed_b"]);
    assert!(s.placed.is_empty(), "placed: {:?}", s.placed);
    let twin = s
        .unplaced
        .iter()
        .find(|u| u.user == "twin")
        .expect("twin is reported");
    assert!(twin.reason.contains("margin"), "{}", twin.reason);
}

#[test]
fn the_same_walk_is_placed_where_the_corridors_differ() {
    let s = seeded(false);
    eprintln!("placed {:?}, errors {:?}", s.placed, s.placed_errors);
    assert!(s.unplaced.is_empty(), "{:?}", s.unplaced);
    assert_eq!(s.placed.len(), 1);
    // Exact odometry and a noise-free radio: placed within a metre or two of its corridor.
    assert!(
        s.placed_errors.unwrap().median < 2.0,
        "{:?}",
        s.placed_errors
    );
}
