//! Small buildings (issue 36): 40 generated two-user buildings of two minutes each
//! (`rfslam simulate --users 2 --duration 120 --seed K`, K = 1..40), run with the defaults. Every solve
//! converges, and the trust check (`stages::trust`) keeps the estimates its loops do not confirm at dead
//! reckoning, so almost none ends worse than the raw odometry.
use rfslam::config::Config;
use rfslam::pipeline::{run, PipelineOptions};
use rfslam::simulate::{simulate, SimConfig};

#[test]
fn small_buildings_end_no_worse_than_their_odometry() {
    let mut config = Config::default();
    config.solver.backend = "rust".into();
    let opts = PipelineOptions {
        config,
        ..Default::default()
    };
    let mut ratios = Vec::new();
    let mut fell_back = Vec::new();
    for seed in 1..=40u64 {
        let ds = simulate(&SimConfig {
            users: 2,
            duration: 120.0,
            seed,
            ..Default::default()
        });
        let r = run(&ds, &opts).unwrap();
        let summary = &r.solve.solution.summary;
        assert_eq!(
            summary.termination,
            Some(rfslam_graph::optimizers::Termination::Convergence),
            "seed {seed}: {}",
            summary.message
        );
        let a = r.evaluation.accuracy.as_ref().unwrap();
        let ratio = a.estimate.rmse / a.raw().rmse;
        let trust = r.trust.as_ref().unwrap();
        if trust.fell_back {
            // Dead reckoning is the raw odometry: the same error.
            assert!((ratio - 1.0).abs() < 1e-9, "seed {seed}: {ratio}");
            fell_back.push(seed);
        }
        ratios.push((seed, ratio));
    }
    let worse: Vec<_> = ratios.iter().filter(|(_, q)| *q > 1.1).collect();
    let mean = ratios.iter().map(|(_, q)| q).sum::<f64>() / ratios.len() as f64;
    println!("RMSE / raw odometry's: mean {mean:.3}; above 1.1: {worse:?}; dead reckoning kept: {fell_back:?}");
    // Measured: mean 0.752 (0.753 without the check; 1.27 before the track link kept the relative
    // heading; seed 27 was 1.155 before it held the start to a metre). None above 1.1.
    assert!(mean < 0.76, "mean {mean}");
    assert!(worse.is_empty(), "{worse:?}");
    // Without the check seed 2 ends 1.13 times worse than the odometry.
    assert!(fell_back.contains(&2), "seed 2 was trusted: {fell_back:?}");
    // The check keeps 14 of 40 at dead reckoning; 6 of them had gained from their loops (at best
    // seed 17, 0.92).
    assert!(fell_back.len() <= 15, "{fell_back:?}");
}

#[test]
fn the_common_start_holds_the_start_to_a_metre_and_a_vio_pair_to_its_relative_heading() {
    use rfslam::config::{EdgeGroup, LinkXyVariance};
    // Seed 27: 26 of its 29 loops lie in one 10 s stretch, all within 3 m of the truth. With the track
    // link as loose as a loop (the paper's var(d|s) of the two first fingerprints) they slid the
    // second user's start 0.7 m and turned its track. Measured: 1.174 times the raw odometry's RMSE
    // with that link, 1.091 now.
    let ds = simulate(&SimConfig {
        users: 2,
        duration: 120.0,
        seed: 27,
        ..Default::default()
    });
    let ratio = |xy: LinkXyVariance| {
        let mut config = Config::default();
        config.solver.backend = "rust".into();
        config.start.link_xy_variance = xy;
        let r = run(
            &ds,
            &PipelineOptions {
                config,
                ..Default::default()
            },
        )
        .unwrap();
        let a = r.evaluation.accuracy.as_ref().unwrap();
        (a.estimate.rmse / a.raw().rmse, r)
    };
    let (paper, _) = ratio(LinkXyVariance::Model);
    let (now, r) = ratio(LinkXyVariance::Fixed(1.0));
    println!("seed 27: RMSE / raw odometry's {paper:.3} with the model's link, {now:.3} now");
    assert!(paper > 1.1, "{paper}");
    assert!(now < 1.1, "{now}");
    // Both tracks are VIO tracks in one frame: the link holds their relative heading to 2.6 degrees.
    let g = &r.solve.graph;
    let link = g.group_id(EdgeGroup::TrackLink.name()).unwrap();
    let e = g.edges().iter().find(|e| e.group == link).unwrap();
    let info = e.information.matrix();
    assert!((info[(0, 0)] - 1.0).abs() < 1e-9, "{info}");
    assert!((info[(2, 2)] - 1.0 / 0.002).abs() < 1e-6, "{info}");
}
