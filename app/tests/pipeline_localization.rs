//! Walks localised on a radio map: in the library, by `rfslam localize`, and walks without a waypoint
//! placed on the anchored walks' map.
mod common;

use common::pipeline::*;
use rfslam::config::{Config, MotionSource, StartProtocol};
use rfslam::dataset::{ilc::IlcOptions, Dataset};
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::run_folder::write_run as write_outputs;
use rfslam::simulate::{simulate, SimConfig};
use std::process::Command;

#[test]
fn a_walk_is_localised_on_a_radio_map() {
    use rfslam::stages::localize::{errors_at_ground_truth, localize, RadioMap};
    let ds = simulate(&SimConfig {
        users: 3,
        duration: 400.0,
        seed: 6,
        ..Default::default()
    });
    let mut opts = with(MotionSource::Step, "rust");
    // The map: the first two users' fingerprints at their optimised positions.
    let mut two = ds.clone();
    two.users.truncate(2);
    let r = run(&two, &opts).unwrap();
    let align = r.evaluation.accuracy.as_ref().unwrap().estimate_alignment;
    let mut map = RadioMap::with_measure(&r.setup.config.fingerprint);
    for (t, tr) in r.motion.tracks.iter().enumerate() {
        for (k, n) in tr.nodes.iter().enumerate() {
            let p = r.estimate.poses[t][k];
            map.push(
                align.transform_point([p.x, p.y]),
                &two.users[r.motion.user_of_track[t]].scans[n.scan],
            );
        }
    }
    // The third walk, from its own PDR (started at the origin) and WiFi only.
    opts.config.start.protocol = StartProtocol::Common;
    let log = &ds.users[2];
    let track = rfslam::stages::motion::walk_track(log, &opts.config.motion, false, None).unwrap();
    let fps: Vec<_> = track
        .nodes
        .iter()
        .map(|n| {
            rfslam::stages::fingerprints::Fingerprint::from_scan(
                &log.scans[n.scan],
                &opts.config.fingerprint,
            )
        })
        .collect();
    let l = localize(&track, &fps, &map, &opts.config.localize).unwrap();
    let e = rfslam::stages::evaluate::ErrorStats::from_errors(&errors_at_ground_truth(
        &track, &l.poses, log,
    ));
    let raw: Vec<_> = track.nodes.iter().map(|n| n.pose).collect();
    let unplaced = rfslam::stages::evaluate::ErrorStats::from_errors(&errors_at_ground_truth(
        &track, &raw, log,
    ));
    eprintln!(
        "localised: {} of {} nodes matched; median {:.2} m, mean {:.2} m (PDR from the origin: {:.2} m)",
        l.matched,
        l.poses.len(),
        e.median,
        e.mean,
        unplaced.mean
    );
    // Measured: 179 of 401 nodes, median 4.57 m with the similarity field. Before the common start's
    // link held the start to a metre: 198 nodes and 3.85 m (185 and 3.72 m without the field), as the
    // two-user step-counter map went from 3.48 to 4.20 m mean error (docs/MOTION.md).
    assert!(5 * l.matched > 2 * l.poses.len());
    assert!(e.median < 4.8, "median {}", e.median);
}

#[test]
fn localize_command_places_walks_on_a_written_map() {
    let base = common::scratch("localize_cli");
    let (data, out) = (base.join("data"), base.join("out"));
    let ok = |args: &[&std::ffi::OsStr]| {
        let o = Command::new(common::rfslam_bin())
            .args(args)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let s = |x: &str| std::ffi::OsString::from(x);
    ok(&[
        &s("simulate"),
        &s("--users"),
        &s("2"),
        &s("--duration"),
        &s("200"),
        &s("--out"),
        data.as_os_str(),
    ]);
    ok(&[
        &s("run"),
        data.as_os_str(),
        &s("--backend"),
        &s("rust"),
        &s("--out"),
        out.as_os_str(),
    ]);
    // The map records how it read fingerprints, so walks placed on it are read the same way.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("radio_map.json")).unwrap())
            .unwrap();
    assert_eq!(
        json["fingerprint"],
        serde_json::json!({"rss_threshold": -70.0, "weighting": "raw", "offset_floor": -100.0})
    );
    let placed = base.join("placed.csv");
    let picture = base.join("placed.svg");
    let localize = [
        s("localize"),
        data.clone().into(),
        s("--map"),
        out.join("radio_map.json").into(),
        s("--out"),
        placed.clone().into(),
        s("--plot"),
        picture.clone().into(),
    ];
    let refs: Vec<&std::ffi::OsStr> = localize.iter().map(|a| a.as_os_str()).collect();
    let text = ok(&refs);
    assert!(
        text.contains("nodes matched the map") && text.contains("margin"),
        "{text}"
    );
    let csv = std::fs::read_to_string(&placed).unwrap();
    assert!(csv.starts_with("user,t,x,y,theta\n") && csv.lines().count() > 100);
    // The picture: each walk as placed and its ground truth, over the map's fingerprints.
    let svg = std::fs::read_to_string(&picture).unwrap();
    assert!(
        svg.contains("2 walk(s) localised on a radio map")
            && svg.contains("radio map fingerprints")
            && svg.contains("user1: ground truth")
            && svg.matches("<polyline").count() >= 4,
        "{svg}"
    );
    // Neither file is written over.
    let o = Command::new(common::rfslam_bin())
        .args(&localize)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not overwrite"));
    // Walks with no ground truth, under a config whose start protocol is anchored (the map's): each
    // walk is still placed from its own PDR, not refused for want of a waypoint.
    let bare = base.join("bare");
    common::copy_dir(&data, &bare);
    for e in std::fs::read_dir(&bare).unwrap() {
        let truth = e.unwrap().path().join("ground_truth.csv");
        if truth.exists() {
            std::fs::remove_file(truth).unwrap();
        }
    }
    let anchored = base.join("anchored.toml");
    std::fs::write(&anchored, "[start]\nprotocol = \"anchored\"\n").unwrap();
    let text = ok(&[
        &s("localize"),
        bare.as_os_str(),
        &s("--map"),
        out.join("radio_map.json").as_os_str(),
        &s("--config"),
        anchored.as_os_str(),
    ]);
    assert_eq!(text.matches("nodes matched the map").count(), 2, "{text}");
    // Walks of one scan each: none can be placed, so no file of headers alone and no success.
    let deaf = base.join("deaf");
    common::copy_dir(&bare, &deaf);
    for u in ["user1", "user2"] {
        let wifi = deaf.join(u).join("wifi.csv");
        let text = std::fs::read_to_string(&wifi).unwrap();
        let first = text
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .next()
            .unwrap()
            .to_string();
        let kept: Vec<&str> = (text.lines())
            .enumerate()
            .filter(|(i, l)| *i == 0 || l.split(',').next() == Some(first.as_str()))
            .map(|(_, l)| l)
            .collect();
        std::fs::write(&wifi, kept.join("\n") + "\n").unwrap();
    }
    let none = base.join("none.csv");
    let o = Command::new(common::rfslam_bin())
        .args([s("localize"), deaf.clone().into(), s("--map")])
        .arg(out.join("radio_map.json"))
        .args([s("--out"), none.clone().into()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && !none.exists(), "{err}");
    assert!(err.contains("none of its 2 walks could be placed"), "{err}");
    // A file that is not a radio map: a clear error naming it.
    let o = Command::new(common::rfslam_bin())
        .args([
            s("localize"),
            data.clone().into(),
            s("--map"),
            out.join("model.json").into(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a radio map"));
    // Leave-one-walk-out into a folder: per-walk rows, the error distributions and the table.
    let loo = base.join("loo");
    let args = [
        s("localize"),
        s("--leave-one-out"),
        data.clone().into(),
        s("--backend"),
        s("rust"),
        s("--out"),
        loo.clone().into(),
    ];
    let refs: Vec<&std::ffi::OsStr> = args.iter().map(|a| a.as_os_str()).collect();
    let text = ok(&refs);
    let rows = std::fs::read_to_string(loo.join("leave_one_out.csv")).unwrap();
    assert!(
        rows.starts_with("user,nodes,matched,fit_rotation,fit_margin,waypoints,"),
        "{rows}"
    );
    assert_eq!(rows.lines().count(), 3, "a row per walk: {rows}");
    let summary = std::fs::read_to_string(loo.join("summary.md")).unwrap();
    assert!(summary.contains("leave-one-walk-out over 2 walks") && text.contains(&summary));
    let svg = std::fs::read_to_string(loo.join("errors.svg")).unwrap();
    assert!(svg.contains("localised on the map") && svg.matches("<polyline").count() == 2);
    // The folder is not written over.
    let o = Command::new(common::rfslam_bin())
        .args(&args)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not empty"));
}

#[test]
fn walks_without_a_waypoint_are_localised_on_the_anchored_walks_map() {
    for floor in ["F4", "B1"] {
        let Some(dir) =
            common::shared_or_skip(&format!("ilc20/site1/{floor}"), "walks_without_a_waypoint")
        else {
            return;
        };
        let mut ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
        let stripped = strip_waypoints(&mut ds, 4);
        for config in ["anchored.toml", "anchored_axes_refit_chain_offset.toml"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("..")
                .join("configs")
                .join(config);
            let mut cfg = Config::load(&path).unwrap();
            // `auto` resolves it: most walks have their waypoint.
            cfg.start.protocol = StartProtocol::Auto;
            let r = run(
                &ds,
                &PipelineOptions {
                    config: cfg.clone(),
                    ..Default::default()
                },
            )
            .unwrap();
            assert_eq!(r.setup.protocol, StartProtocol::Anchored);
            let (loc, pdr) = localised_errors(&r, &stripped, &cfg);
            eprintln!(
                "ILC {floor}, {config}: {} of {} walks without a waypoint localised on the map of {}: median {:.2} m (mean {:.2}, RMSE {:.2}); their raw PDR anchored at the waypoint they lost: median {:.2} (mean {:.2})",
                r.localized.len(), stripped.len(), r.motion.tracks.len(), loc.median, loc.mean, loc.rmse, pdr.median, pdr.mean
            );
            // With `[chain]`, a walk recorded right before or after an anchored one is held by that
            // link (measured: 26 of 27 walks on F4, 29 of 37 on B1).
            let tied = r.localized.iter().filter(|w| w.ties > 0).count();
            if cfg.chain.is_enabled() {
                assert!(3 * tied > 2 * r.localized.len(), "{floor}: {tied} tied");
            } else {
                assert_eq!(tied, 0);
            }
            // Measured (every 4th walk stripped): F4 27 of 27, median 4.17 and 3.60 m; B1 37 of 39 (two
            // have fewer than two scans with motion), 4.35 and 4.12 m (without the similarity field:
            // 4.88, 3.76, 4.27 and 4.38 m). Their raw PDR started where they really began: 2.58 and
            // 2.48 m. Not below it, as with the leave-one-out.
            assert!(
                r.localized.len() + 2 >= stripped.len(),
                "{floor}, {config}: {} of {}",
                r.localized.len(),
                stripped.len()
            );
            assert!(loc.median < 5.4, "{floor}, {config}: median {}", loc.median);
            assert!(loc.count > 100);
        }
    }
}

#[test]
fn walks_without_a_waypoint_are_localised_on_a_simulated_crowds_map() {
    let mut ds = simulate(&SimConfig {
        users: 40,
        duration: 60.0,
        seed: 9,
        start_anywhere: true,
        ..Default::default()
    });
    let stripped = strip_waypoints(&mut ds, 4);
    let mut opts = short_walks(StartProtocol::Auto);
    let r = run(&ds, &opts).unwrap();
    assert_eq!(r.setup.protocol, StartProtocol::Anchored);
    let (loc, pdr) = localised_errors(&r, &stripped, &opts.config);
    eprintln!(
        "simulated crowd: {} of {} walks without a waypoint localised on the map of {}: median {:.2} m (mean {:.2}); their raw PDR anchored at the waypoint they lost: median {:.2} (mean {:.2})",
        r.localized.len(), stripped.len(), r.motion.tracks.len(), loc.median, loc.mean, pdr.median, pdr.mean
    );
    // Measured: 10 of 10, median 2.15 m (mean 2.66; 2.21 and 2.88 without the similarity field) on the
    // map of the other 30, where the same walks' raw PDR started at their true start is 3.54 m off
    // (mean 4.59).
    assert_eq!(r.localized.len(), stripped.len());
    assert_eq!(r.counts.localized_walks, stripped.len());
    assert!(
        loc.median < 2.5 && loc.median < pdr.median,
        "{loc:?} {pdr:?}"
    );
    // A walk that fits another place almost as well is named in a warning.
    for w in &r.localized {
        let named = r
            .warnings
            .iter()
            .any(|x| x.contains("almost as well") && x.contains(&w.track.user));
        assert_eq!(
            named,
            w.placed.fit.margin < rfslam::stages::localize::UNSURE_MARGIN
        );
    }
    // Outputs: their trajectories beside the others' (no truth column), and report.json lists them.
    let out = common::scratch("localised_walks");
    write_outputs(&r, &ds, &out, &Default::default()).unwrap();
    for w in &r.localized {
        let csv = std::fs::read_to_string(out.join(format!("trajectories/{}.csv", w.track.user)))
            .unwrap();
        assert_eq!(csv.lines().count(), w.track.nodes.len() + 1);
        assert!(csv.lines().skip(1).all(|l| l.ends_with(",,")));
        let svg =
            std::fs::read_to_string(out.join(format!("plots/user_{}.svg", w.track.user))).unwrap();
        assert!(svg.contains("localised on the map") && svg.contains("anchored walks (the map)"));
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let listed = report["localized"].as_array().unwrap();
    assert_eq!(listed.len(), stripped.len());
    assert!(listed.iter().all(|w| (w["fit_margin"].is_null()
        || w["fit_margin"].as_f64().unwrap() >= 0.0)
        && w["chain_ties"] == 0));
    assert_eq!(report["parameters"]["start"]["unanchored"], "localize");
    std::fs::remove_dir_all(&out).unwrap();
    // With no waypoint at all there is no map to localise on: a clear error.
    let mut bare = ds.clone();
    for u in &mut bare.users {
        u.ground_truth.clear();
    }
    let mut anchored = opts.clone();
    anchored.config.start.protocol = StartProtocol::Anchored;
    let Err(e) = run(&bare, &anchored) else {
        panic!("anchored with no waypoint ran")
    };
    let e = e.to_string();
    assert!(
        e.contains("none of the 40 walk(s) has a ground-truth waypoint"),
        "{e}"
    );
    // Left out instead, each with a warning naming it.
    opts.config.start.unanchored = rfslam::config::Unanchored::LeaveOut;
    let left = run(&ds, &opts).unwrap();
    assert!(left.localized.is_empty());
    assert_eq!(left.motion.tracks.len(), r.motion.tracks.len());
    for (_, log) in &stripped {
        assert!(
            left.warnings
                .iter()
                .any(|w| w.contains(&log.name) && w.contains("no ground-truth waypoint")),
            "{}: {:?}",
            log.name,
            left.warnings
        );
    }
}
