//! The pipeline on real ILC 2.0 floors (../shared/data; SKIPPED without it): anchored walks end better
//! than their dead reckoning, unknown starts report the unplaced, localisation leave-one-walk-out.
mod common;

use common::pipeline::*;
use rfslam::config::{MotionSource, RssWeighting, StartProtocol};
use rfslam::dataset::{ilc::IlcOptions, Dataset};
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, SimConfig};

#[test]
fn runs_on_a_real_ilc_floor() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "runs_on_a_real_ilc_floor") else {
        return;
    };
    let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    // The floor plan: floor_info.json's size, the GeoJSON's floor and shop outlines in its metres.
    let plan = ds.floor_plan.as_ref().expect("F4 has floor_info.json");
    assert!((plan.width - 241.6437586249384).abs() < 1e-9);
    assert!(plan.rings.len() > 100, "{} rings", plan.rings.len());
    let inside = plan.rings.iter().flatten().all(|p| {
        (-1e-6..=plan.width + 1e-6).contains(&p[0]) && (-1e-6..=plan.height + 1e-6).contains(&p[1])
    });
    assert!(inside, "every outline lies on the floor");
    let opts = short_walks(StartProtocol::Common);
    let r = run(&ds, &opts).unwrap();
    let a = r.evaluation.accuracy.unwrap();
    eprintln!(
        "ILC F4 (common-start protocol): {} walks, {} loops; estimate {:.2} +/- {:.2} m, odometry {:.2} +/- {:.2} m",
        r.counts.users, r.loops.edges.len(), a.estimate.mean, a.estimate.std, a.odometry.mean, a.odometry.std
    );
    // One of the 109 walks has no WiFi at all and is left out with a warning.
    assert_eq!(r.counts.users, 108);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("5ddb93079191710006b5763b") || w.contains("left out")),
        "{:?}",
        &r.warnings[..3.min(r.warnings.len())]
    );
    assert!(
        a.estimate.count > 500,
        "{} waypoints evaluated",
        a.estimate.count
    );
    assert!(a.estimate.mean.is_finite());
}

#[test]
fn anchored_protocol_uses_priors_not_links() {
    let ds = simulate(&SimConfig {
        users: 3,
        duration: 400.0,
        seed: 4,
        ..Default::default()
    });
    let opts = with_start(MotionSource::Step, StartProtocol::Anchored);
    let r = run(&ds, &opts).unwrap();
    assert_eq!(r.counts.track_links, 0);
    let priors = count_edges(&r, rfslam::config::edge_groups::EdgeGroup::Prior);
    assert_eq!(priors, 3);
    // Nothing is held fixed: the priors anchor every track.
    assert!(r.solve.solution.summary.gauge_fixed.is_empty());
    let a = r.evaluation.accuracy.unwrap();
    assert_eq!(
        a.estimate_alignment,
        rfslam_graph::Pose2::IDENTITY,
        "no alignment under the anchored protocol"
    );
    eprintln!(
        "anchored: estimate {:.2}, odometry {:.2}, oracle {:.2}",
        a.estimate.mean, a.odometry.mean, a.odometry_oracle_translation.mean
    );
    // Measured 5.94 m against 15.57 m for the raw PDR (6.94 m without the per-pair cap and the Cauchy
    // loss); the per-walk oracle translation of the raw PDR gives 8.35 m.
    assert!(a.odometry_oracle_translation.mean < a.odometry.mean);
    assert!(
        a.estimate.mean < 0.9 * a.odometry.mean,
        "{} vs {}",
        a.estimate.mean,
        a.odometry.mean
    );
    assert_anchored_at_first_waypoints(&r.motion.tracks, &r.motion.user_of_track, &ds);
}

#[test]
fn anchored_walks_on_real_floors_end_better_than_their_dead_reckoning() {
    for floor in ["F4", "B1"] {
        let Some(dir) = common::shared_or_skip(&format!("ilc20/site1/{floor}"), "anchored_walks")
        else {
            return;
        };
        let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
        let opts = short_walks(StartProtocol::Anchored);
        let r = run(&ds, &opts).unwrap();
        let a = r.evaluation.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, anchored: estimate RMSE {:.2} (median {:.2}), raw PDR RMSE {:.2} (median {:.2}), oracle {:.2}",
            a.estimate.rmse,
            a.estimate.median,
            a.odometry.rmse,
            a.odometry.median,
            a.odometry_oracle_translation.rmse
        );
        // The anchor is the first waypoint alone: each walk's first scan comes ~2 s after it.
        assert_anchored_at_first_waypoints(&r.motion.tracks, &r.motion.user_of_track, &ds);
        // Measured: F4 3.85 against 4.48 m, B1 4.08 against 4.79 m (the issue asks for 30 % below:
        // not met). Without the per-pair cap and the Cauchy loss the loops made it worse: 6.22 and 5.90.
        assert!(
            a.estimate.rmse < 0.92 * a.odometry.rmse,
            "{floor}: {} vs {}",
            a.estimate.rmse,
            a.odometry.rmse
        );
        assert!(a.estimate.median < a.odometry.median);
        // With the walk refit (configs/anchored_refit.toml). Measured: F4 3.53, B1 3.88 m (21 % and 19 %
        // below the raw PDR).
        let mut refit = opts.clone();
        refit.config.refit.enabled = Some(true);
        let rr = run(&ds, &refit).unwrap();
        let b = rr.evaluation.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, anchored with the walk refit: RMSE {:.2} (median {:.2}), walks moved {:.2} m on average",
            b.estimate.rmse,
            b.estimate.median,
            rr.estimate.refit.as_ref().unwrap().mean_shift
        );
        assert!(
            b.estimate.rmse < 0.84 * a.odometry.rmse && b.estimate.rmse < a.estimate.rmse,
            "{floor}: refit {} vs plain {} and raw {}",
            b.estimate.rmse,
            a.estimate.rmse,
            a.odometry.rmse
        );
        // The refit weighing each match by the solve's covariance of the matched node
        // (`refit.map_uncertainty`). Measured: F4 3.53 -> 3.34 m, B1 3.88 -> 3.83 m.
        let mut sure = refit.clone();
        sure.config.solver.marginals = true;
        sure.config.refit.map_uncertainty = true;
        let c = run(&ds, &sure).unwrap().evaluation.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, the refit with the map's uncertainty: RMSE {:.2} (median {:.2})",
            c.estimate.rmse, c.estimate.median
        );
        assert!(
            c.estimate.rmse < b.estimate.rmse,
            "{floor}: {}",
            c.estimate.rmse
        );
        // Step headings snapped to the floor's walking directions (`motion.building_axes`), alone and with
        // the refit (configs/anchored_axes_refit.toml). Measured: F4 3.53 and 3.25 m (27 % below the raw
        // PDR), B1 3.88 and 3.71 m (23 %); the axes at -13.3 and -10.8 degrees, strength 0.45 and 0.44.
        let mut axes = opts.clone();
        axes.config.motion.building_axes = Some(true);
        let ra = run(&ds, &axes).unwrap();
        let strength = ra.motion.axes.as_ref().map_or(0.0, |x| x.strength);
        let c = ra.evaluation.accuracy.unwrap();
        axes.config.refit.enabled = Some(true);
        let d = run(&ds, &axes).unwrap().evaluation.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, anchored with building axes (strength {strength:.2}): RMSE {:.2}, and the walk refit {:.2}; raw PDR snapped {:.2}",
            c.estimate.rmse, d.estimate.rmse, c.odometry.rmse
        );
        assert!(strength > 0.4, "{floor}: strength {strength}");
        // The baseline stays the PDR with the compass as measured.
        assert_eq!(
            c.odometry_measured_headings.as_ref().map(|m| m.rmse),
            Some(a.odometry.rmse)
        );
        assert!(
            c.estimate.rmse < a.estimate.rmse
                && d.estimate.rmse < b.estimate.rmse
                && d.estimate.rmse < 0.81 * a.odometry.rmse,
            "{floor}: axes {} and axes + refit {} vs plain {}, refit {} and raw {}",
            c.estimate.rmse,
            d.estimate.rmse,
            a.estimate.rmse,
            b.estimate.rmse,
            a.odometry.rmse
        );
        // One phone's walks recorded back to back, chained (`[chain]`): alone, and with the axes and the
        // refit (configs/anchored_axes_refit_chain.toml). Measured: F4 84 links, 3.29 and 3.01 m (33 %
        // below the raw PDR); B1 82 links, 3.88 and 3.62 m (24 %).
        let mut chain = opts.clone();
        chain.config.chain.enabled = Some(true);
        let rc = run(&ds, &chain).unwrap();
        assert!(
            rc.counts.chain_links > 70,
            "{floor}: {}",
            rc.counts.chain_links
        );
        let e = rc.evaluation.accuracy.unwrap();
        axes.config.chain.enabled = Some(true);
        let f = run(&ds, &axes).unwrap().evaluation.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, anchored with walk chains ({} links): RMSE {:.2}; with the axes and the refit {:.2}",
            rc.counts.chain_links, e.estimate.rmse, f.estimate.rmse
        );
        assert!(
            e.estimate.rmse < 0.97 * a.estimate.rmse
                && f.estimate.rmse < d.estimate.rmse
                && f.estimate.rmse < 0.78 * a.odometry.rmse,
            "{floor}: chained {} and with axes + refit {} vs plain {}, axes + refit {} and raw {}",
            e.estimate.rmse,
            f.estimate.rmse,
            a.estimate.rmse,
            d.estimate.rmse,
            a.odometry.rmse
        );
        // And the fingerprints localisation matches best with (configs/anchored_axes_refit_chain_offset.toml:
        // RSS above a -100 dBm floor, -80 dBm threshold). Measured: F4 2.88 m (35.7 % below the raw
        // PDR), B1 3.35 m (30.2 %): the 30 % on both floors. The bound leaves a little room for
        // another machine's rounding.
        axes.config.fingerprint.weighting = Some(RssWeighting::Offset);
        axes.config.fingerprint.rss_threshold = Some(-80.0);
        let g = run(&ds, &axes).unwrap().evaluation.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, and with the localisation fingerprints: RMSE {:.2}",
            g.estimate.rmse
        );
        assert!(
            g.estimate.rmse < f.estimate.rmse && g.estimate.rmse < 0.71 * a.odometry.rmse,
            "{floor}: {} vs {} and raw {}",
            g.estimate.rmse,
            f.estimate.rmse,
            a.odometry.rmse
        );
        // Nothing set (what `rfslam run FLOOR` does): the protocol chosen from the floor, and under it
        // all of the above with the consensus loops (docs/LOOPS.md) and the paper's turning window of
        // 40. Measured: F4 3.01 m (32.8 % below the raw PDR), B1 3.56 m (25.7 %; 3.31 m, 30.9 %, with the
        // paper's loops: the consensus loops are right far more often but move B1's walks less well).
        let mut plain = PipelineOptions::default();
        plain.config.solver.backend = "rust".into();
        let rd = run(&ds, &plain).unwrap();
        assert_eq!(rd.setup.protocol, StartProtocol::Anchored);
        assert_eq!(rd.setup.choices.len(), 6, "{:?}", rd.setup.choices);
        assert!(rd.notes.is_empty(), "{:?}", rd.notes);
        let h = rd.evaluation.accuracy.unwrap();
        eprintln!(
            "ILC {floor}, the defaults: RMSE {:.2} (median {:.2})",
            h.estimate.rmse, h.estimate.median
        );
        assert_eq!(
            h.odometry_measured_headings.map(|m| m.rmse),
            Some(a.odometry.rmse)
        );
        assert!(
            h.estimate.rmse < 0.76 * a.odometry.rmse,
            "{floor}: {} vs raw {}",
            h.estimate.rmse,
            a.odometry.rmse
        );
        // And the loops are right: measured 70.8 / 73.4 % within 5 m, 95.3 / 96.9 % within 10 m, 94.8 /
        // 94.0 % inside their own 95 % ellipse (B1 / F4).
        let p = &rd.evaluation.loop_precision.as_ref().unwrap()[0];
        let (within_5m, within_10m) = (p.within_5m.unwrap(), p.within_10m.unwrap());
        assert!(within_5m > 0.70 && within_10m > 0.95, "{floor}: {p:?}");
        assert!(
            (0.92..0.97).contains(&p.inside_own_95.unwrap()),
            "{floor}: {p:?}"
        );
    }
}

#[test]
fn unknown_starts_on_a_real_floor_report_unplaced_walks() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "unknown_starts_on_a_real_floor")
    else {
        return;
    };
    let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    let opts = short_walks(StartProtocol::Unknown);
    let r = run(&ds, &opts).unwrap();
    let p = r.joins.placement.as_ref().unwrap();
    let a = r.evaluation.accuracy.unwrap();
    eprintln!(
        "ILC F4, unknown starts: {} of {} walks placed; estimate median {:.2} m, mean {:.2} m",
        p.placed(),
        p.offsets.len(),
        a.estimate.median,
        a.estimate.mean
    );
    // Measured: 8 of 108 placed (median 2.73 m, mean 3.37 m): far from the 95 %.
    assert_eq!(p.placed() + r.joins.unplaced.len(), 108);
    // The ground truth bounds it: walks meeting within 3 m at 3+ nodes form 4 groups, the largest of
    // 96 of the 106 walks with ground truth.
    let o = r.evaluation.overlap.as_ref().unwrap();
    assert_eq!(
        (o.walks, o.groups.len(), o.largest()),
        (106, 4, 96),
        "{o:?}"
    );
    assert!(p.placed() >= 5);
    assert!(a.estimate.median < 5.0);
    assert!(r.warnings.iter().any(|w| w.contains("could not be placed")));
    // Every walk left out says why: the most support it reached, or that nothing matched.
    for u in &r.joins.unplaced {
        assert!(
            u.reason.contains("placement.min_inliers") || u.reason.contains("is to a placed walk"),
            "{u:?}"
        );
    }
    // The support each walk left out reached stays under the bound that would have placed it.
    let reached: Vec<usize> = (p.offsets.iter().zip(&p.support))
        .filter(|(o, _)| o.is_none())
        .filter_map(|(_, s)| *s)
        .collect();
    let min = opts.config.placement.min_inliers;
    assert!(
        !reached.is_empty() && reached.iter().all(|&s| s < min),
        "{reached:?}"
    );
    // The score the issue asks for: how much of the largest group is placed, and how well.
    let s = r.evaluation.placement.as_ref().unwrap();
    eprintln!("ILC F4, unknown starts: {s:?}");
    // Measured: all 8 placed walks in the group of 96, none over 10 m off (p90 7.4 m).
    assert_eq!((s.group, s.group_placed, s.placed), (96, 8, 8), "{s:?}");
    assert_eq!((s.median, s.p90), (a.estimate.median, a.estimate.p90));
    assert_eq!(s.beyond_10m, 0.0, "{s:?}");
}

#[test]
fn localisation_leave_one_walk_out_on_a_real_floor() {
    let Some(dir) = common::shared_or_skip("ilc20/site1/F4", "localisation_leave_one_walk_out")
    else {
        return;
    };
    let ds = Dataset::open(&dir, &IlcOptions::default()).unwrap();
    let opts = short_walks(StartProtocol::Anchored);
    let r =
        rfslam::commands::experiments::leave_one_out(&ds, &opts.config, Default::default(), false)
            .unwrap();
    eprintln!(
        "ILC F4 leave-one-walk-out: {} walks, localised median {:.2} m (mean {:.2}), anchored raw PDR median {:.2} m",
        r.walks, r.localized.median, r.localized.mean, r.anchored_pdr.median
    );
    // Measured: 104 walks, median 3.19 m with the walk fitted whole and the similarity field (3.44 m
    // without it) against 2.80 m for the anchored raw PDR (the issue asks for below it: not met).
    assert!(r.walks >= 100);
    assert!(r.localized.median < 3.5, "median {}", r.localized.median);
    // The per-walk rows add up to the table.
    assert_eq!(r.per_walk.len(), r.walks);
    let waypoints: usize = r.per_walk.iter().map(|w| w.localized.len()).sum();
    assert_eq!(waypoints, r.localized.count);
    assert!(r
        .per_walk
        .iter()
        .all(|w| w.localized.len() == w.anchored_pdr.len() && w.rotation.abs() <= 0.3 + 1e-9));
    // The same walks with one setting changed.
    let variant = |what: &str, change: &dyn Fn(&mut rfslam::config::Config)| {
        let mut cfg = opts.config.clone();
        change(&mut cfg);
        let v = rfslam::commands::experiments::leave_one_out(&ds, &cfg, Default::default(), false)
            .unwrap();
        eprintln!(
            "{what}: median {:.2} m (mean {:.2})",
            v.localized.median, v.localized.mean
        );
        assert_eq!(v.walks, r.walks);
        v
    };
    // Without the similarity field (`localize.field_weight = 0`) the fit has only the matches' likelihood.
    // Measured: median 3.44 m, mean 4.38 m, against 3.19 and 4.03 with it.
    let p = variant("without the similarity field", &|c| {
        c.localize.field_weight = 0.0
    });
    assert!(
        r.localized.median < p.localized.median - 0.1 && r.localized.mean < p.localized.mean - 0.2,
        "with {:?}, without {:?}",
        r.localized,
        p.localized
    );
    // A map with its positions' covariances (`solver.marginals`), the fit trusting uncertain map
    // fingerprints less (`localize.map_uncertainty`). Measured: median 3.19 -> 3.12 m, mean 4.03 -> 3.86 m
    // (without the similarity field 3.44 -> 3.31 m, 4.38 -> 4.09 m).
    let u = variant("with the map's uncertainty", &|c| {
        c.solver.marginals = true;
        c.localize.map_uncertainty = true;
    });
    assert!(
        u.localized.mean < r.localized.mean - 0.15,
        "{}",
        u.localized.mean
    );
    assert!(
        u.localized.median < r.localized.median,
        "{}",
        u.localized.median
    );
}
