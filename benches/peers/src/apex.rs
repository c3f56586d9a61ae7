//! apex-solver (Gauss–Newton with its defaults, Levenberg–Marquardt with its 2-D pose-graph preset).
//! Its SE(2) `BetweenFactor` is the Lie-log error, as factrs's: a neighbouring function to g2o's.
//! Fixed vertices are held with `fix_variable`; a prior edge is a `PriorFactor`.
use crate::{timed, Outcome, Peer};
use apex_solver::core::problem::Problem;
use apex_solver::linalg::JacobianMode;
use apex_solver::{
    BetweenFactor, GaussNewton, LevenbergMarquardt, LevenbergMarquardtConfig, ManifoldType,
    NoiseModel, PriorFactor, SE2,
};
use nalgebra::{dvector, DMatrix};
use rfslam_graph::{Pose2, PoseGraph};

pub struct Apex {
    lm: bool,
}

impl Apex {
    pub fn gauss_newton() -> Self {
        Apex { lm: false }
    }
    pub fn levenberg_marquardt() -> Self {
        Apex { lm: true }
    }
}

fn se2(p: &Pose2) -> SE2 {
    SE2::from_xy_angle(p.x, p.y, p.theta)
}

impl Peer for Apex {
    fn name(&self) -> String {
        if self.lm {
            "apex-solver LM (2-D preset)"
        } else {
            "apex-solver GN"
        }
        .into()
    }

    fn solve(&self, g: &PoseGraph) -> Result<Outcome, String> {
        let mut problem = Problem::new(JacobianMode::Sparse);
        let keys: Vec<_> = g
            .vertices()
            .iter()
            .map(|v| {
                let k = problem.add_variable(
                    ManifoldType::SE2,
                    dvector![v.pose.x, v.pose.y, v.pose.theta],
                );
                if v.fixed {
                    for i in 0..3 {
                        problem.fix_variable(k, i);
                    }
                }
                k
            })
            .collect();
        for e in g.edges() {
            let omega = e.information.matrix();
            let noise = NoiseModel::from_information(DMatrix::from_fn(3, 3, |r, c| omega[(r, c)]))
                .map_err(|e| format!("{e:?}"))?;
            match e.from {
                Some(i) => problem.add_residual_block_with_noise(
                    &[keys[i], keys[e.to]],
                    Box::new(BetweenFactor::new(se2(&e.measurement))),
                    None,
                    noise,
                ),
                None => problem.add_residual_block_with_noise(
                    &[keys[e.to]],
                    Box::new(PriorFactor::new(se2(&e.measurement))),
                    None,
                    noise,
                ),
            };
        }
        let (result, seconds) = if self.lm {
            let mut solver =
                LevenbergMarquardt::with_config(LevenbergMarquardtConfig::for_2d_pose_graph());
            timed(|| solver.optimize(&mut problem))
        } else {
            let mut solver = GaussNewton::new();
            timed(|| solver.optimize(&mut problem))
        };
        let result = result.map_err(|e| e.to_string())?;
        let poses = keys
            .iter()
            .map(|&k| {
                let v = result
                    .parameters
                    .get(k)
                    .ok_or("a pose is missing from the result")?
                    .to_dvector();
                Ok(Pose2::new(v[0], v[1], v[2]))
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Outcome {
            poses,
            iterations: Some(result.iterations),
            seconds,
        })
    }
}
