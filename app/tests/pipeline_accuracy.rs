//! The C-SLAM-RF pipeline on generated data with known ground truth: accuracy against the raw odometry
//! for both motion sources and both backends, over seeds, with the options beyond the paper; and the same
//! input gives the same output.
mod common;

use common::pipeline::*;
use rfslam::config::MotionSource;
use rfslam::pipeline::run;
use rfslam::run_folder::write_run as write_outputs;
use rfslam::simulate::{simulate, SimConfig};

#[test]
fn building_axes_are_learned_from_the_steps_and_keep_the_measured_baseline() {
    // The simulated floor's corridors run along x and y. Seed 1, the demo's building.
    let ds = simulate(&SimConfig {
        seed: 1,
        ..Default::default()
    });
    let plain = run(&ds, &with(MotionSource::Step, "rust")).unwrap();
    let mut opts = with(MotionSource::Step, "rust");
    opts.config.motion.building_axes = Some(true);
    let r = run(&ds, &opts).unwrap();
    let axes = r.motion.axes.expect("the steps follow the corridors");
    let (a, p) = (
        r.evaluation.accuracy.unwrap(),
        plain.evaluation.accuracy.unwrap(),
    );
    eprintln!(
        "building axes {:.1} deg (strength {:.2}): estimate {:.2} (plain {:.2}), raw snapped {:.2}, as measured {:.2}",
        axes.theta.to_degrees(),
        axes.strength,
        a.estimate.mean,
        p.estimate.mean,
        a.odometry.mean,
        p.odometry.mean
    );
    // Measured: 7.0 degrees (4 walkers' mean compass bias is in it), strength 0.40; estimate 4.26 m
    // against 4.82, raw PDR 13.14 against 17.73 m.
    assert!(axes.theta.abs() < 10f64.to_radians() && axes.strength > 0.3);
    assert_eq!(a.odometry_measured_headings.unwrap().mean, p.odometry.mean);
    assert!(a.odometry.mean < 0.8 * p.odometry.mean);
    assert!(a.estimate.mean < p.estimate.mean);
    // Tango-style tracks keep their headings, with a warning saying so.
    let mut tango = with(MotionSource::Tango, "rust");
    tango.config.motion.building_axes = Some(true);
    let t = run(&ds, &tango).unwrap();
    assert!(t.motion.axes.is_none());
    assert!(
        t.warnings.iter().any(|w| w.contains("building_axes")),
        "{:?}",
        t.warnings
    );
}

#[test]
fn optimised_error_is_far_below_odometry_for_both_motion_sources() {
    let ds = simulate(&SimConfig {
        users: 4,
        duration: 500.0,
        seed: 3,
        ..Default::default()
    });
    for (source, factor) in [(MotionSource::Tango, 0.4), (MotionSource::Step, 0.7)] {
        let r = run(&ds, &with(source, "rust")).unwrap();
        let a = r.evaluation.accuracy.as_ref().unwrap();
        eprintln!(
            "{source:?}: estimate {:.2} +/- {:.2} (max {:.2}), odometry {:.2} +/- {:.2} (max {:.2}); loops {} fingerprint, {} turning",
            a.estimate.mean, a.estimate.std, a.estimate.max, a.odometry.mean, a.odometry.std, a.odometry.max,
            r.counts.fingerprint_loops, r.counts.turning_loops
        );
        assert!(
            a.estimate.mean < factor * a.odometry.mean,
            "{source:?}: {} vs {}",
            a.estimate.mean,
            a.odometry.mean
        );
        assert!(a.estimate.rmse < factor * a.odometry.rmse);
        assert_eq!(a.per_user.len(), 4);
        assert!(r.counts.fingerprint_loops > 100);
        assert_eq!(r.counts.track_links, 3);
        // The run in words: the counts, the solve, the times and the accuracy table with its numbers.
        let text = r.full_report("sim", None);
        let lines: Vec<&str> = text.lines().collect();
        assert!(lines[0].starts_with(&format!("sim: 4 users, {} nodes, ", r.counts.nodes)));
        assert!(lines.iter().any(|l| l.starts_with("solver (rust): chi2 ")));
        assert!(lines.iter().any(|l| l.starts_with("time (s): motion ")));
        let row = format!(
            "| C-SLAM-RF | {:.2} +/- {:.2} | {:.2} / {:.2} |",
            a.estimate.mean, a.estimate.std, a.estimate.max, a.estimate.median
        );
        assert!(lines.iter().any(|l| l.starts_with(&row)), "{text}");
        assert!(!text.contains("reading"));
        let timed = r.full_report("sim", Some([1.5, 0.25]));
        assert!(timed.contains("time (s): reading 1.500; motion "));
        assert!(timed.contains("; writing 0.250\n"));
    }
}

#[test]
fn the_paper_experiment_holds_over_five_simulated_buildings() {
    // Seed 1 is the demo; the error reduction of one 4-walker realisation varies widely with the seed
    // (docs/SIMULATOR.md, "Seed spread"), so the bounds are per seed and on the mean.
    let mut reductions = [Vec::new(), Vec::new()];
    for seed in 1..=5 {
        let ds = simulate(&SimConfig {
            seed,
            ..Default::default()
        });
        for (k, source) in [MotionSource::Tango, MotionSource::Step]
            .into_iter()
            .enumerate()
        {
            let r = run(&ds, &with(source, "rust")).unwrap();
            let a = r.evaluation.accuracy.as_ref().unwrap();
            reductions[k].push(1.0 - a.estimate.mean / a.odometry.mean);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    eprintln!(
        "error reductions, seeds 1-5: Tango-like {:?}, step counter {:?}",
        reductions[0], reductions[1]
    );
    // Measured: Tango-like 84.8, 86.8, 85.8, 83.7, 86.0 % (mean 85.4); step counter 72.9, 55.4, 68.2,
    // 76.1, 81.7 % (mean 70.8). Paper: 90.4 and 66.3 %.
    assert!(
        reductions[0].iter().all(|&r| r > 0.82),
        "{:?}",
        reductions[0]
    );
    assert!(
        reductions[1].iter().all(|&r| r > 0.5),
        "{:?}",
        reductions[1]
    );
    assert!(mean(&reductions[0]) > 0.84 && mean(&reductions[1]) > 0.68);
}

#[cfg(feature = "ceres")]
#[test]
fn both_backends_give_the_same_result() {
    let ds = small();
    let a = run(&ds, &with(MotionSource::Tango, "rust")).unwrap();
    let b = run(&ds, &with(MotionSource::Tango, "ceres")).unwrap();
    assert_eq!(
        a.solve.solution.summary.iterations,
        b.solve.solution.summary.iterations
    );
    let mut worst = 0.0f64;
    for (p, q) in a.solve.solution.poses.iter().zip(&b.solve.solution.poses) {
        worst = worst
            .max((p.x - q.x).abs())
            .max((p.y - q.y).abs())
            .max(rfslam_graph::variables::wrap_angle(p.theta - q.theta).abs());
    }
    assert!(worst < 1e-6, "poses differ by {worst}");
    let (ea, eb) = (
        a.evaluation.accuracy.unwrap().estimate,
        b.evaluation.accuracy.unwrap().estimate,
    );
    assert!((ea.mean - eb.mean).abs() < 1e-6);
}

#[test]
fn same_input_same_output_bit_for_bit() {
    let ds = small();
    let dirs: Vec<_> = (0..2)
        .map(|k| {
            let out = common::scratch(&format!("pipeline_repeat_{k}")).join("out");
            let opts = with(MotionSource::Tango, "rust");
            let r = run(&ds, &opts).unwrap();
            write_outputs(&r, &ds, &out, &Default::default()).unwrap();
            out
        })
        .collect();
    for f in [
        "graph.g2o",
        "loops.csv",
        "radio_map.csv",
        "model.json",
        "trajectories/user1.csv",
        "plots/all_users.svg",
        "plots/errors.svg",
    ] {
        let a = std::fs::read(dirs[0].join(f)).unwrap();
        let b = std::fs::read(dirs[1].join(f)).unwrap();
        assert!(a == b, "{f} differs between two identical runs");
    }
}

#[test]
fn loop_variances_estimated_from_the_solution_reweight_the_graph() {
    // The demo's building (seed 1), Tango-like odometry: the learned var(d|s) overstates how far apart
    // the accepted loops' fingerprints are, and variance-component estimation measures by how much.
    let ds = simulate(&SimConfig::default());
    let mut opts = with(MotionSource::Tango, "rust");
    let plain = run(&ds, &opts).unwrap();
    opts.config.solver.estimate_variances = vec![
        rfslam::config::edge_groups::EdgeGroup::FingerprintLoop,
        rfslam::config::edge_groups::EdgeGroup::TurningLoop,
    ];
    let r = run(&ds, &opts).unwrap();
    let v = r.solve.variances.as_ref().expect("a variance report");
    eprint!("{}", v.table());
    assert!(v.converged);
    let (group, factor) = v.factors[0].clone();
    assert_eq!(group.group, "fingerprint_loop");
    // Measured: 0.112 (the model's variances about 9x the loops' scatter at the solution).
    assert!((0.08..0.2).contains(&factor), "{factor}");
    // The graph carries the reweighted loops: position variance = model variance x factor.
    let first = r
        .solve
        .graph
        .edges()
        .iter()
        .find(|e| r.solve.graph.group(e.group).name == "fingerprint_loop")
        .unwrap();
    let var = 1.0 / first.information.matrix()[(0, 0)];
    // Loop edges enter the graph in `r.loops` order.
    let learned = r
        .loops
        .edges
        .iter()
        .find(|l| l.kind == rfslam::stages::loops::LoopKind::Fingerprint)
        .unwrap()
        .xy_variance;
    assert!((var / (learned * factor) - 1.0).abs() < 1e-9);
    // Measured: 0.80 m against 1.04 m with the model's variances as learned.
    let (a, b) = (
        r.evaluation.accuracy.as_ref().unwrap().estimate.mean,
        plain.evaluation.accuracy.as_ref().unwrap().estimate.mean,
    );
    eprintln!("estimated loop variances {a:.3} m, learned {b:.3} m");
    assert!(a < 0.85 && b > 1.0, "{a} vs {b}");
    assert!(plain.solve.variances.is_none());
}

#[test]
fn odometry_scales_estimated_with_the_poses_match_the_simulated_ones() {
    // The demo's building (seed 1), Tango-like odometry: each user's odometry is stretched by its own
    // scale error (SIMULATOR.md). From the common start only the ratios are observable (mean held at 1).
    let ds = simulate(&SimConfig::default());
    let mut opts = with(MotionSource::Tango, "rust");
    let plain = run(&ds, &opts).unwrap();
    opts.config.motion.estimate_scale = true;
    let r = run(&ds, &opts).unwrap();
    let report = r.solve.scales.as_ref().expect("a scale report");
    assert!(report.converged, "{report:?}");
    let length = |p: &mut dyn Iterator<Item = (f64, f64)>| {
        let pts: Vec<(f64, f64)> = p.collect();
        pts.windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum::<f64>()
    };
    // The scale that undoes each user's stretch, normalised to mean 1 as the estimate is.
    let truth: Vec<f64> = ds
        .users
        .iter()
        .map(|u| {
            length(&mut u.ground_truth.iter().map(|g| (g.x, g.y)))
                / length(&mut u.odometry.iter().map(|o| (o.pose.x, o.pose.y)))
        })
        .collect();
    let mean = truth.iter().sum::<f64>() / truth.len() as f64;
    for (est, t) in report.scales.iter().zip(&truth) {
        eprintln!("scale {est:.4}, simulated {:.4}", t / mean);
        // Measured: within 0.7 % on every user (Tango-like poses every 5 s, interpolated at the scans).
        assert!(
            (est - t / mean).abs() < 0.01,
            "{:?} vs {truth:?}",
            report.scales
        );
    }
    // Measured: 0.85 m against 1.04 m with the odometry's scale as given.
    let (a, b) = (
        r.evaluation.accuracy.as_ref().unwrap().estimate.mean,
        plain.evaluation.accuracy.as_ref().unwrap().estimate.mean,
    );
    eprintln!("with scales {a:.3} m, without {b:.3} m");
    assert!(a < b - 0.1 && b > 1.0, "{a} vs {b}");
    assert!(plain.solve.scales.is_none());
    // With the scales estimated the odometry model is right enough for the loops' variance components:
    // measured 0.68 m (90.0 % below the raw 6.81 m; the paper: 90.4 %).
    opts.config.solver.estimate_variances = vec![
        rfslam::config::edge_groups::EdgeGroup::FingerprintLoop,
        rfslam::config::edge_groups::EdgeGroup::TurningLoop,
    ];
    let both = run(&ds, &opts).unwrap();
    assert!(both.solve.scales.is_some() && both.solve.variances.is_some());
    let c = both.evaluation.accuracy.as_ref().unwrap();
    eprintln!("with scales and loop variances {:.3} m", c.estimate.mean);
    assert!(c.estimate.mean < 0.72 && c.estimate.mean < 0.105 * c.odometry.mean);
}

#[test]
fn tango_frames_facing_different_ways_are_turned_into_one_by_wifi() {
    // The demo's building (seed 1) with three users' Tango-like frames turned, as VIO sessions start in
    // their own yaw. The paper's graph cannot gate loops across such frames, and the track links hold
    // the frames as turned (measured: 88 m mean error against 1.04 m, the trust check not confirming
    // the loops, and the run pointing to `[frames]`); `[frames]` turns them back from WiFi alone.
    let ds = simulate(&SimConfig::default());
    let turns = [0.0, 1.2, -2.0, 3.0];
    let mut turned = ds.clone();
    for (u, &a) in turned.users.iter_mut().zip(&turns) {
        let (s, c) = f64::sin_cos(a);
        for p in &mut u.odometry {
            let q = p.pose;
            p.pose = rfslam_graph::variables::Pose2::new(
                c * q.x - s * q.y,
                s * q.x + c * q.y,
                rfslam_graph::variables::wrap_angle(q.theta + a),
            );
        }
    }
    let plain = with(MotionSource::Tango, "rust");
    let mut aligned = plain.clone();
    aligned.config.frames.enabled = true;
    let mean = |r: &rfslam::pipeline::PipelineResult| {
        r.evaluation.accuracy.as_ref().unwrap().estimate.mean
    };

    let broken = run(&turned, &plain).unwrap();
    assert!(mean(&broken) > 10.0, "{}", mean(&broken));
    // WiFi finds the three turned frames, and the run names them.
    assert!(
        (broken.warnings.iter()).any(|w| w.contains("VIO frames face other ways")
            && ["user2", "user3", "user4"].iter().all(|u| w.contains(u))),
        "{:?}",
        broken.warnings
    );
    assert!(
        broken
            .warnings
            .iter()
            .any(|w| w.contains("[frames] enabled = true")),
        "{:?}",
        broken.warnings
    );

    let as_given = run(&ds, &aligned).unwrap();
    let fixed = run(&turned, &aligned).unwrap();
    let (f0, f1) = (
        as_given.joins.frames.as_ref().unwrap(),
        fixed.joins.frames.as_ref().unwrap(),
    );
    assert_eq!((f1.reference, f1.aligned()), (Some(0), 4));
    for (k, turn) in turns.iter().enumerate().skip(1) {
        let (y0, y1) = (f0.yaws[k].unwrap(), f1.yaws[k].unwrap());
        // The frames as simulated face the same way, up to each user's early Tango drift.
        assert!(y0.abs() < 0.1, "user {k}: {y0}");
        let e = rfslam_graph::variables::wrap_angle(y1 - (y0 - turn));
        assert!(e.abs() < 0.01, "user {k}: turned back by {y1}, {e} off");
    }
    // Measured: 1.04 m either way; the raw odometry with its frames aligned, 6.06 m (6.81 as simulated).
    assert!((mean(&fixed) - mean(&as_given)).abs() < 0.02);
    assert!(mean(&fixed) < 1.2, "{}", mean(&fixed));
    let acc = fixed.evaluation.accuracy.as_ref().unwrap();
    assert!(acc.odometry_frames_aligned && acc.odometry.mean < 7.0);
    assert_eq!(acc.odometry_label(), "raw odometry, frames aligned by WiFi");
    // A track whose WiFi matches nobody's keeps its frame, and the run names it.
    let mut deaf = turned.clone();
    deafen(&mut deaf, 3);
    let r = run(&deaf, &aligned).unwrap();
    let f = r.joins.frames.as_ref().unwrap();
    assert_eq!((f.aligned(), f.yaws[3]), (3, None));
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("1 of 4 Tango-style tracks") && w.ends_with("user4")),
        "{:?}",
        r.warnings
    );
    // A single track: nothing to turn it into, and the run says so.
    let mut one = ds.clone();
    one.users.truncate(1);
    let r = run(&one, &aligned).unwrap();
    assert_eq!(r.joins.frames.unwrap().aligned(), 0);
    assert!(r.warnings.iter().any(|w| w.contains("a single track")));
    // Step-counter tracks share the compass's north: nothing to turn.
    let mut step = aligned.clone();
    step.config.motion.source = MotionSource::Step;
    let r = run(&ds, &step).unwrap();
    assert_eq!(r.joins.frames.unwrap().aligned(), 0);
    assert!(r
        .warnings
        .iter()
        .any(|w| w.contains("no Tango-style track")));
}
