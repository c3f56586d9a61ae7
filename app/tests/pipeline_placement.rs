//! Walks that start apart: placed from WiFi alone under unknown starts (by pair offsets, then on the
//! placed walks' map), and one phone's consecutive walks chained.
mod common;

use common::pipeline::*;
use rfslam::config::{MotionSource, StartProtocol};
use rfslam::pipeline::run;
use rfslam::run_folder::write_run as write_outputs;
use rfslam::simulate::{simulate, SimConfig};

#[test]
fn unknown_starts_place_walks_from_wifi_alone() {
    // Walks starting at different intersections, as crowdsourced walks do.
    let ds = simulate(&SimConfig {
        users: 4,
        duration: 500.0,
        seed: 3,
        start_anywhere: true,
        ..Default::default()
    });
    let starts: Vec<[f64; 2]> = ds
        .users
        .iter()
        .map(|u| [u.ground_truth[0].x, u.ground_truth[0].y])
        .collect();
    assert!(starts.windows(2).any(|w| w[0] != w[1]), "{starts:?}");
    let opts = with_start(MotionSource::Tango, StartProtocol::Unknown);
    let r = run(&ds, &opts).unwrap();
    let p = r.joins.placement.as_ref().unwrap();
    assert_eq!(p.placed(), 4, "{p:?}");
    assert!(r.joins.unplaced.is_empty());
    // Every placed walk is joined by the placement's links, and gets a compass prior on its first node.
    assert!(r.counts.track_links >= 3);
    let priors = count_edges(&r, rfslam::config::edge_groups::EdgeGroup::Prior);
    assert_eq!(priors, 4);
    let a = r.evaluation.accuracy.unwrap();
    eprintln!(
        "unknown starts: estimate {:.2}, odometry placed by WiFi {:.2}",
        a.estimate.mean, a.odometry.mean
    );
    // Measured: 1.33 m against 7.00 m.
    assert!(a.estimate.mean < 0.4 * a.odometry.mean);
}

#[test]
fn unknown_starts_with_one_walk_place_it_alone() {
    let ds = simulate(&SimConfig {
        users: 1,
        duration: 200.0,
        seed: 2,
        ..Default::default()
    });
    let opts = with_start(MotionSource::Tango, StartProtocol::Unknown);
    let r = run(&ds, &opts).unwrap();
    assert_eq!(r.joins.placement.as_ref().unwrap().placed(), 1);
    assert!(r.joins.unplaced.is_empty());
    assert_eq!(r.counts.track_links, 0);
}

#[test]
fn unknown_starts_place_a_simulated_crowd_of_short_walks() {
    // 60 walks of a minute each, starting anywhere: the shape of crowdsourced data, with informative WiFi.
    let ds = simulate(&SimConfig {
        users: 60,
        duration: 60.0,
        seed: 9,
        start_anywhere: true,
        ..Default::default()
    });
    let opts = short_walks(StartProtocol::Unknown);
    let r = run(&ds, &opts).unwrap();
    let p = r.joins.placement.as_ref().unwrap();
    let a = r.evaluation.accuracy.unwrap();
    eprintln!(
        "simulated crowd, unknown starts: {} of {} placed; estimate {:.2} m (median {:.2}), placed raw PDR {:.2} m",
        p.placed(),
        p.offsets.len(),
        a.estimate.mean,
        a.estimate.median,
        a.odometry.mean
    );
    // Measured: 58 of 60 placed by the pairs and the other 2 localised, 3.32 m (median 2.97)
    // against 7.28 m.
    assert!(p.placed() as f64 >= 0.95 * p.offsets.len() as f64);
    // The two left out are localised on the placed walks' map (any left out would say why), and
    // the score counts the overlap group.
    assert_eq!(
        r.joins.unplaced.len() + r.localized.len(),
        p.offsets.len() - p.placed()
    );
    assert_eq!(r.localized.len(), 2);
    assert!(r
        .joins
        .unplaced
        .iter()
        .all(|u| u.reason.contains("placed walk")));
    let s = r.evaluation.placement.as_ref().unwrap();
    eprintln!("simulated crowd, unknown starts: {s:?}");
    assert!(s.group_placed as f64 >= 0.95 * s.group as f64, "{s:?}");
    assert_eq!(s.beyond_10m, 0.0, "{s:?}");
    assert!(a.estimate.mean < 4.0 && a.estimate.median < 3.6);
    assert!(a.estimate.mean < 0.6 * a.odometry.mean);
}

#[test]
fn one_phones_consecutive_walks_are_chained() {
    let mut opts = short_walks(StartProtocol::Anchored);
    let plain = run(&one_phone_in_pieces(2, Some("phone")), &opts).unwrap();
    opts.config.chain.enabled = Some(true);
    let r = run(&one_phone_in_pieces(2, Some("phone")), &opts).unwrap();
    // Eight pauses of 5 s (plus the scan spacing): eight links, from each walk's last node to the next
    // walk's first, as chain-link edges.
    assert_eq!(r.counts.chain_links, 8);
    assert_eq!(
        count_edges(&r, rfslam::config::edge_groups::EdgeGroup::ChainLink),
        8
    );
    assert_eq!(
        count_edges(&r, rfslam::config::edge_groups::EdgeGroup::TrackLink),
        0
    );
    for (k, c) in r.joins.chain.iter().enumerate() {
        assert_eq!((c.from, c.to), (k, k + 1));
        assert!(c.gap >= 5.0 && c.gap < 8.0 && (c.sigma - (1.0 + 0.5 * c.gap)).abs() < 1e-12);
    }
    let (a, p) = (
        r.evaluation.accuracy.clone().unwrap(),
        plain.evaluation.accuracy.unwrap(),
    );
    eprintln!(
        "one phone in 9 pieces: chained RMSE {:.2}, not chained {:.2}, raw PDR {:.2}",
        a.estimate.rmse, p.estimate.rmse, p.odometry.rmse
    );
    // Measured: 3.54 m against 4.53 m not chained (raw PDR 4.56 m).
    assert!(
        a.estimate.rmse < 0.85 * p.estimate.rmse,
        "{} vs {}",
        a.estimate.rmse,
        p.estimate.rmse
    );
    // The links are in loops.csv (position variance) and drawn with the walks.
    let out = common::scratch("pipeline_chain").join("out");
    let ds = one_phone_in_pieces(2, Some("phone"));
    write_outputs(&r, &ds, &out, &Default::default()).unwrap();
    let loops = std::fs::read_to_string(out.join("loops.csv")).unwrap();
    let rows: Vec<&str> = loops
        .lines()
        .filter(|l| l.starts_with("chain_link,"))
        .collect();
    assert_eq!(rows.len(), 8);
    let c = r.joins.chain[0];
    assert!(
        rows[0].starts_with("chain_link,walk0,")
            && rows[0].contains(",walk1,")
            && rows[0].ends_with(&format!(",,{0},{0},{0},", c.sigma * c.sigma)),
        "{}",
        rows[0]
    );
    let svg = std::fs::read_to_string(out.join("plots/all_users.svg")).unwrap();
    assert!(svg.contains("chain links (one phone's consecutive walks)"));
    // Without their phone the walks are not chained, and the run says why.
    let r = run(&one_phone_in_pieces(2, None), &opts).unwrap();
    assert_eq!(r.counts.chain_links, 0);
    assert!(r
        .warnings
        .iter()
        .any(|w| w.contains("chain.enabled: no two walks of one phone")));
    // Chains are for anchored starts only.
    opts.config.start.protocol = StartProtocol::Unknown;
    let r = run(&one_phone_in_pieces(2, Some("phone")), &opts).unwrap();
    assert_eq!(r.counts.chain_links, 0);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("ignored under unknown")),
        "{:?}",
        r.warnings
    );
}

/// `rfslam simulate --preset real --start-anywhere --users 40 --duration 300 --seed SEED`, run under
/// unknown starts with the step counter.
fn step_crowd(seed: u64) -> (rfslam::dataset::Dataset, rfslam::pipeline::PipelineOptions) {
    let ds = simulate(&SimConfig {
        users: 40,
        duration: 300.0,
        seed,
        start_anywhere: true,
        ..SimConfig::real()
    });
    let mut opts = rfslam::pipeline::PipelineOptions::default();
    opts.config.start.protocol = StartProtocol::Unknown;
    opts.config.solver.backend = "rust".into();
    opts.config.motion.source = MotionSource::Step;
    (ds, opts)
}

#[test]
fn unknown_starts_localise_the_walks_the_pairs_leave_out() {
    // `rfslam simulate --preset real --start-anywhere --users 40 --duration 300 --seed 1`, step counter:
    // the pair offsets place few walks, and the rest are grown onto their map round by round.
    let (ds, mut opts) = step_crowd(1);
    let r = run(&ds, &opts).unwrap();
    let by_pairs = r.joins.placement.as_ref().unwrap().placed();
    let s = r.evaluation.placement.as_ref().unwrap();
    eprintln!(
        "real-preset crowd, unknown starts: {by_pairs} placed by pairs, {} localised, {} unplaced; {s:?}",
        r.localized.len(),
        r.joins.unplaced.len()
    );
    // Measured: 9 placed by pairs, 31 localised, all 40 at 2.94 m median (p90 7.29 m).
    assert_eq!(by_pairs + r.localized.len() + r.joins.unplaced.len(), 40);
    assert_eq!(s.placed, by_pairs + r.localized.len());
    assert!(r.localized.len() >= 29, "{}", r.localized.len());
    assert!(s.group_placed >= 38, "{s:?}");
    assert_eq!(s.beyond_10m, 0.0, "{s:?}");
    assert!(s.median < 3.1 && s.p90 < 7.6, "{s:?}");
    // Each walk left out says what the pairs and the map said.
    for u in &r.joins.unplaced {
        assert!(u.reason.contains("on the placed walks' map"), "{u:?}");
    }
    // A localised walk's trajectory carries its ground truth, as the placed walks' do.
    let out = common::scratch("pipeline_localised").join("out");
    write_outputs(&r, &ds, &out, &Default::default()).unwrap();
    let name = &r.localized[0].track.user;
    let csv = std::fs::read_to_string(out.join(format!("trajectories/{name}.csv"))).unwrap();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert!(
        row[7].parse::<f64>().is_ok() && row[8].parse::<f64>().is_ok(),
        "{row:?}"
    );
    assert!(out.join(format!("trajectories/{name}.truth.tum")).is_file());
    // The localised walks are in the radio map too, every node of theirs.
    let map: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("radio_map.json")).unwrap())
            .unwrap();
    let entries = map["fingerprints"].as_array().unwrap();
    let nodes = |u: &str| entries.iter().filter(|e| e["user"] == u).count();
    assert_eq!(nodes(name), r.localized[0].placed.poses.len());
    let graph_nodes: usize = r.motion.tracks.iter().map(|t| t.nodes.len()).sum();
    let localised_nodes: usize = r.localized.iter().map(|w| w.placed.poses.len()).sum();
    assert_eq!(entries.len(), graph_nodes + localised_nodes);
    // Off, the pairs' placement alone, as before.
    opts.config.placement.localize_margin = f64::INFINITY;
    let off = run(&ds, &opts).unwrap();
    assert!(off.localized.is_empty());
    assert_eq!(off.joins.placement.as_ref().unwrap().placed(), by_pairs);
    assert_eq!(off.joins.unplaced.len(), 40 - by_pairs);
}

#[test]
fn unknown_starts_grow_a_crowd_from_two_walks() {
    // The same crowd at seed 2: the pair offsets place only two walks, and the rest, most of them
    // only partly on that small map at first, are grown onto it (placement.localize_matched).
    let (ds, opts) = step_crowd(2);
    let r = run(&ds, &opts).unwrap();
    let by_pairs = r.joins.placement.as_ref().unwrap().placed();
    let s = r.evaluation.placement.as_ref().unwrap();
    eprintln!(
        "seed 2: {by_pairs} placed by pairs, {} localised; {s:?}",
        r.localized.len()
    );
    // Measured: 2 placed by pairs, 38 localised, all 40 at 4.02 m median (p90 9.00 m), none over
    // 10 m off (only 3 of 40 placed when a walk had to be 95 % on the map).
    assert!(by_pairs <= 3, "{by_pairs}");
    assert!(s.group_placed >= 38, "{s:?}");
    assert_eq!(s.beyond_10m, 0.0, "{s:?}");
    assert!(s.median < 4.3 && s.p90 < 9.5, "{s:?}");
}
