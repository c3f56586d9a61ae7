//! Seeded starts (issue 40): a tenth of the walks anchored, the others placed onto their map as it
//! grows. On a simulated crowd every walk is placed near the fully anchored run's accuracy; on the
//! shared real floors far fewer are (the figures are docs/RESULTS.md's, "Seeded starts").
mod common;

use rfslam::config::{Config, StartProtocol};
use rfslam::dataset::{ilc::IlcOptions, Dataset};
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, SimConfig};

fn with(protocol: StartProtocol, edit: impl FnOnce(&mut Config)) -> PipelineOptions {
    let mut config = Config::default();
    config.solver.backend = "rust".into();
    config.start.protocol = protocol;
    edit(&mut config);
    PipelineOptions {
        config,
        ..Default::default()
    }
}

/// `rfslam simulate --preset real --start-anywhere --users 40 --duration 300 --seed 1`.
fn crowd() -> Dataset {
    simulate(&SimConfig {
        users: 40,
        duration: 300.0,
        seed: 1,
        start_anywhere: true,
        ..SimConfig::real()
    })
}

#[test]
fn a_seeded_crowd_grows_from_a_tenth_of_its_walks() {
    let ds = crowd();
    let seeded = run(&ds, &with(StartProtocol::Seeded, |_| {})).unwrap();
    let anchored = run(&ds, &with(StartProtocol::Anchored, |_| {})).unwrap();
    let s = seeded.seeded.as_ref().unwrap();
    let e = s.placed_errors.unwrap();
    let full = anchored
        .evaluation
        .accuracy
        .as_ref()
        .unwrap()
        .estimate
        .median;
    eprintln!(
        "seeded crowd: {} seeds, {} placed in {} rounds, {} unplaced; placed median {:.2} m (p90 {:.2}), fully anchored {full:.2} m",
        s.seeds.len(),
        s.placed.len(),
        s.rounds,
        s.unplaced.len(),
        e.median,
        e.p90
    );
    // Measured: 4 seeds, all 36 others placed in 5 rounds, median 1.91 m (p90 4.37) against 1.57 m.
    assert_eq!(s.seeds.len(), 4);
    assert_eq!((s.placed.len(), s.unplaced.len()), (36, 0));
    assert!(e.median < 1.3 * full, "{} vs {full}", e.median);
    assert_eq!(s.placed_beyond_10m, Some(0.0));
    // The same draw every time, and the rounds do not depend on threads.
    let one_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let again = one_thread
        .install(|| run(&ds, &with(StartProtocol::Seeded, |_| {})))
        .unwrap();
    assert_eq!(again.seeded.as_ref(), Some(s));
    assert_eq!(again.estimate.poses, seeded.estimate.poses);
}

#[test]
fn seed_walks_are_named_or_the_run_says_which_is_not_a_walk() {
    let ds = simulate(&SimConfig {
        users: 6,
        duration: 120.0,
        seed: 2,
        start_anywhere: true,
        ..SimConfig::real()
    });
    let named = with(StartProtocol::Seeded, |c| {
        c.start.seed_walks = vec!["user2".into(), "user5".into()];
    });
    let r = run(&ds, &named).unwrap();
    assert_eq!(r.seeded.as_ref().unwrap().seeds, ["user2", "user5"]);
    let wrong = with(StartProtocol::Seeded, |c| {
        c.start.seed_walks = vec!["user9".into()];
    });
    let e = run(&ds, &wrong).err().unwrap().to_string();
    assert!(
        e.contains("start.seed_walks: \"user9\" is not a walk"),
        "{e}"
    );
    // A seeded key under another protocol is a warning, not silently ignored.
    let unused = with(StartProtocol::Anchored, |c| c.start.seed_fraction = 0.5);
    let r = run(&ds, &unused).unwrap();
    assert!(
        r.warnings.iter().any(|w| w.contains("start.seed_fraction")),
        "{:?}",
        r.warnings
    );
}

#[test]
fn a_seeded_real_floor_places_what_it_can_and_reports_the_rest() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "a_seeded_real_floor") else {
        return;
    };
    let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    let r = run(&ds, &with(StartProtocol::Seeded, |_| {})).unwrap();
    let s = r.seeded.as_ref().unwrap();
    let e = s.placed_errors.unwrap();
    eprintln!(
        "site1/F4 seeded 10 %: {} seeds, {} placed, {} unplaced; placed median {:.2} m, p90 {:.2} m, over 10 m {:?}",
        s.seeds.len(),
        s.placed.len(),
        s.unplaced.len(),
        e.median,
        e.p90,
        s.placed_beyond_10m
    );
    // Measured: 11 seeds, 20 of 98 placed, median 5.0 m, p90 19.9 m, 32 % over 10 m (the issue asks for
    // 90 % placed at 1.5 times the anchored median, 2.1 m: not met). Every walk not placed says why.
    assert_eq!(s.seeds.len(), 11);
    assert!(s.placed.len() >= 15 && e.median < 6.0, "{s:?}");
    assert_eq!(s.placed.len() + s.unplaced.len(), 98);
    assert!(s.unplaced.iter().all(|u| !u.reason.is_empty()));
    // With the floor's plan, a placement through walls is not confident: fewer placed, closer.
    let planned = with(StartProtocol::Seeded, |c| {
        c.floor_plan.path = Some("auto".into())
    });
    let r = run(&ds, &planned).unwrap();
    let p = r.seeded.as_ref().unwrap();
    let pe = p.placed_errors.unwrap();
    eprintln!(
        "site1/F4 seeded 10 % with the plan: {} placed; median {:.2} m, p90 {:.2} m, over 10 m {:?}",
        p.placed.len(),
        pe.median,
        pe.p90,
        p.placed_beyond_10m
    );
    // Measured: 16 placed, median 3.9 m, p90 13.2 m (19.9 without the plan), 21 % over 10 m.
    assert!(
        p.placed.len() >= 12 && pe.p90 < e.p90 && pe.median < 5.5,
        "{p:?}"
    );
}

/// A seeded run's rounds are long work: each solve says what it anchors and localises, on the log.
#[test]
fn a_seeded_run_logs_its_rounds() {
    let dir = common::scratch("seeded_rounds");
    let data = dir.join("crowd");
    let args = ["--preset", "real", "--start-anywhere", "--users", "10"];
    common::simulate(&data, &[&args[..], &["--duration", "120"]].concat());
    let cfg = dir.join("seeded.toml");
    std::fs::write(
        &cfg,
        "[start]\nprotocol = \"seeded\"\nseed_fraction = 0.2\n",
    )
    .unwrap();
    let o = common::rfslam_with_config(
        &["run", data.to_str().unwrap(), "--backend", "rust"],
        "--config",
        &cfg,
        &dir.join("out"),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    // stderr is a pipe here, so the progress is log lines.
    assert!(
        err.contains("seeded solve 1: 2 anchored walks (2 seeds, 0 placed), then the other 8 localised on their map"),
        "{err}"
    );
    assert!(
        err.contains("seeded: ") && err.contains(" of 8 walks placed in "),
        "{err}"
    );
}
