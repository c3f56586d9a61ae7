//! apex-solver (Gauss–Newton with its defaults, Levenberg–Marquardt with its 2-D pose-graph preset, in
//! 3-D its large-3-D one).
//! Its SE(2) `BetweenFactor` is the Lie-log error, as factrs's: a neighbouring function to g2o's.
//! Fixed vertices are held with `fix_variable`; a prior edge is a `PriorFactor`. In 3-D its tangent is
//! `(translation, rotation)` and its rotation error the angle, twice g2o's `vec(q)`: the information's
//! rotation part is scaled to match.
use crate::{timed, Outcome, Peer};
use apex_solver::core::problem::Problem;
use apex_solver::core::VarKey;
use apex_solver::linalg::JacobianMode;
use apex_solver::{
    BetweenFactor, GaussNewton, LevenbergMarquardt, LevenbergMarquardtConfig, ManifoldType,
    NoiseModel, PriorFactor, SE2, SE3,
};
use nalgebra::{dvector, DMatrix, Quaternion, Vector3};
use rfslam_graph::{Pose2, Pose3, PoseGraph, PoseGraph3};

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

fn se3(p: &Pose3) -> SE3 {
    let q = p.q.quaternion();
    SE3::from_translation_quaternion(
        Vector3::new(p.t.x, p.t.y, p.t.z),
        Quaternion::new(q.w, q.i, q.j, q.k),
    )
}

/// Every edge as a `BetweenFactor` (a prior as a `PriorFactor`) with its information as `info` gives it.
fn add_edges<P: rfslam_graph::Pose, G: apex_solver::LieGroup + Clone + Send + Sync + 'static>(
    problem: &mut Problem,
    keys: &[VarKey],
    g: &rfslam_graph::PoseGraph<P>,
    group: impl Fn(&P) -> G,
    info: impl Fn(&P::Information) -> DMatrix<f64>,
) -> Result<(), String>
where
{
    for e in g.edges() {
        let noise =
            NoiseModel::from_information(info(&e.information)).map_err(|e| format!("{e:?}"))?;
        match e.from {
            Some(i) => problem.add_residual_block_with_noise(
                &[keys[i], keys[e.to]],
                Box::new(BetweenFactor::new(group(&e.measurement))),
                None,
                noise,
            ),
            None => problem.add_residual_block_with_noise(
                &[keys[e.to]],
                Box::new(PriorFactor::new(group(&e.measurement))),
                None,
                noise,
            ),
        };
    }
    Ok(())
}

fn se2(p: &Pose2) -> SE2 {
    SE2::from_xy_angle(p.x, p.y, p.theta)
}

impl Peer for Apex {
    fn name(&self) -> String {
        if self.lm {
            "apex-solver LM (its pose-graph preset)"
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
        add_edges(&mut problem, &keys, g, se2, |info| {
            let omega = info.matrix();
            DMatrix::from_fn(3, 3, |r, c| omega[(r, c)])
        })?;
        let (params, iterations, seconds) = self.optimize(&mut problem, &keys, false)?;
        let poses = params
            .iter()
            .map(|v| Pose2::new(v[0], v[1], v[2]))
            .collect();
        Ok(Outcome {
            poses,
            iterations: Some(iterations),
            seconds,
        })
    }

    fn solve3(&self, g: &PoseGraph3) -> Option<Result<Outcome<Pose3>, String>> {
        let run = || {
            let mut problem = Problem::new(JacobianMode::Sparse);
            let keys: Vec<_> = g
                .vertices()
                .iter()
                .map(|v| {
                    let [x, y, z, qx, qy, qz, qw] = v.pose.to_xyz_quat();
                    let k =
                        problem.add_variable(ManifoldType::SE3, dvector![x, y, z, qw, qx, qy, qz]);
                    if v.fixed {
                        for i in 0..6 {
                            problem.fix_variable(k, i);
                        }
                    }
                    k
                })
                .collect();
            // apex's rotation error is the angle, g2o's vec(q) half of it.
            let scale = |k: usize| if k < 3 { 1.0 } else { 0.5 };
            add_edges(&mut problem, &keys, g, se3, |info| {
                let omega = info.matrix();
                DMatrix::from_fn(6, 6, |r, c| omega[(r, c)] * scale(r) * scale(c))
            })?;
            let (params, iterations, seconds) = self.optimize(&mut problem, &keys, true)?;
            let poses = params
                .iter()
                .map(|v| {
                    Pose3::from_xyz_quat([v[0], v[1], v[2]], [v[4], v[5], v[6], v[3]])
                        .ok_or_else(|| "a zero quaternion in the result".to_string())
                })
                .collect::<Result<Vec<_>, String>>()?;
            Ok(Outcome {
                poses,
                iterations: Some(iterations),
                seconds,
            })
        };
        Some(run())
    }
}

impl Apex {
    /// Optimises with the chosen solver (LM with the 2-D preset in 2-D, its 3-D preset in 3-D); the
    /// keys' parameters, the iterations and the optimise call's time.
    fn optimize(
        &self,
        problem: &mut Problem,
        keys: &[VarKey],
        three_d: bool,
    ) -> Result<(Vec<nalgebra::DVector<f64>>, usize, f64), String> {
        let (result, seconds) = if self.lm {
            let config = if three_d {
                LevenbergMarquardtConfig::for_large_3d_pose_graph()
            } else {
                LevenbergMarquardtConfig::for_2d_pose_graph()
            };
            let mut solver = LevenbergMarquardt::with_config(config);
            timed(|| solver.optimize(problem))
        } else {
            let mut solver = GaussNewton::new();
            timed(|| solver.optimize(problem))
        };
        let result = result.map_err(|e| e.to_string())?;
        let params = keys
            .iter()
            .map(|&k| {
                Ok(result
                    .parameters
                    .get(k)
                    .ok_or("a pose is missing from the result")?
                    .to_dvector())
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok((params, result.iterations, seconds))
    }
}
