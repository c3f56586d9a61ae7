//! Build a pose graph in code: a robot drives a 10 m square twice, with odometry drift, and closes a
//! loop at every corner of its second lap, one of them wrong. The loops are a group of their own,
//! `corner_loop`, with a Cauchy loss; both backends solve it and print their summaries.
//!
//!   cargo run --release --example build_graph
use rfslam_graph::robust::{RobustLoss, RobustPolicy};
use rfslam_graph::{backends, optimizers, EdgeKind, Information, Pose2, PoseGraph, SolverOptions};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut graph = PoseGraph::new();
    // 1 m steps, a left turn every 10, measured by odometry that turns 3 % too far: the initial guess
    // is the drifted odometry composed.
    let step = |k: usize| {
        let turn = if (k + 1).is_multiple_of(10) {
            std::f64::consts::FRAC_PI_2
        } else {
            0.0
        };
        Pose2::new(1.0, 0.0, turn)
    };
    let odometry = Information::from_variances([0.01, 0.01, 0.002])?;
    let mut pose = Pose2::IDENTITY;
    graph.add_vertex(0, pose)?;
    for k in 0..80u64 {
        let z = step(k as usize);
        let drifted = Pose2::new(z.x, z.y, z.theta * 1.03);
        pose = pose.compose(&drifted);
        graph.add_vertex(k + 1, pose)?;
        graph.add_edge(Some(k), k + 1, drifted, odometry, EdgeKind::Odometry)?;
    }
    // Each lap ends where it began, and each corner of the second lap is where the first lap's was;
    // one more loop, joining corner 3 (vertex 30) to the start (vertex 80), is a mismatch, which the
    // Cauchy loss must shrug off.
    let loops = graph.add_group("corner_loop", EdgeKind::Loop)?;
    let place = Information::from_variances([0.25, 0.25, 0.01])?;
    for (a, b) in [(0, 40), (10, 50), (20, 60), (30, 70), (40, 80), (30, 80)] {
        graph.add_edge_in(loops, Some(a), b, Pose2::IDENTITY, place)?;
    }
    let mut robust = RobustPolicy::none();
    robust.set_group("corner_loop", Some(RobustLoss::Cauchy(1.0)));
    let options = SolverOptions {
        robust,
        ..Default::default()
    };
    for name in backends::available() {
        let backend = backends::by_name(name)?;
        let solution = optimizers::solve(&graph, backend.as_ref(), &options)?;
        println!("{}", solution.summary.full_report());
        // The truth ends at the origin facing x.
        let end = solution.poses[80];
        println!(
            "{name}: the last pose ends at ({:.3}, {:.3}), {:.4} rad; odometry alone: ({:.3}, {:.3})\n",
            end.x, end.y, end.theta, pose.x, pose.y
        );
    }
    Ok(())
}
