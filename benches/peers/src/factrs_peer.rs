//! factrs (Gauss–Newton and Levenberg–Marquardt with their defaults). Its `BetweenResidual` is the SE(2)
//! Lie-log error `Log(Z^-1 Xi^-1 Xj)`, not g2o's `toVector(Z^-1 Xi^-1 Xj)`: the two differ by the
//! SE(2) left Jacobian, so factrs minimises a neighbouring function. Fixed vertices are pinned by a
//! prior of covariance 1e-9 (factrs has no constant variables); a prior edge is a `PriorResidual`.
//! In 3-D its tangent is `(rotation, translation)` and its rotation error the angle, where g2o's is
//! `vec(q)`, half of it: the information is reordered and its rotation part scaled to match.
use crate::{timed, Outcome, Peer};
use factrs::core::{
    assign_symbols, fac, BetweenResidual, GaussNewton, GaussianNoise, Graph, LevenMarquardt,
    PriorResidual, Values, SE2, SE3, SO3,
};
use factrs::linalg::{Matrix3, Matrix6, Vector3};
use factrs::optimizers::{OptError, OptObserver};
use factrs::traits::Optimizer;
use rfslam_graph::{Pose2, Pose3, PoseGraph, PoseGraph3};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

assign_symbols!(X: SE2; Y: SE3);

pub struct Factrs {
    lm: bool,
}

impl Factrs {
    pub fn gauss_newton() -> Self {
        Factrs { lm: false }
    }
    pub fn levenberg_marquardt() -> Self {
        Factrs { lm: true }
    }
}

/// factrs orders (theta, x, y); g2o's information is over (x, y, theta).
fn noise(omega: &nalgebra::Matrix3<f64>) -> Result<GaussianNoise<3>, String> {
    let p = [2, 0, 1];
    let m = Matrix3::from_fn(|r, c| omega[(p[r], p[c])]);
    GaussianNoise::from_matrix_inf(m.as_view())
        .ok_or_else(|| "an information matrix is not positive definite".into())
}

fn se2(p: &Pose2) -> SE2 {
    SE2::new(p.theta, p.x, p.y)
}

fn build(g: &PoseGraph) -> Result<(Graph, Values), String> {
    let mut graph = Graph::new();
    let mut values = Values::new();
    for (i, v) in g.vertices().iter().enumerate() {
        values.insert(X(i as u32), se2(&v.pose));
        if v.fixed {
            graph.add_factor(fac![
                PriorResidual::new(se2(&v.pose)),
                X(i as u32),
                1e-9 as cov
            ]);
        }
    }
    for e in g.edges() {
        let n = noise(e.information.matrix())?;
        let z = se2(&e.measurement);
        match e.from {
            Some(i) => graph.add_factor(fac![
                BetweenResidual::new(z),
                (X(i as u32), X(e.to as u32)),
                n
            ]),
            None => graph.add_factor(fac![PriorResidual::new(z), X(e.to as u32), n]),
        }
    }
    Ok((graph, values))
}

/// g2o's 6x6 information over `(t, vec(q))` as factrs's over `(w, t)`, `w ~ 2 vec(q)`.
fn noise6(omega: &nalgebra::Matrix6<f64>) -> Result<GaussianNoise<6>, String> {
    // factrs coordinate k is g2o coordinate src[k], times scale[k].
    let src = [3, 4, 5, 0, 1, 2];
    let scale = [0.5, 0.5, 0.5, 1.0, 1.0, 1.0];
    let m = Matrix6::from_fn(|r, c| omega[(src[r], src[c])] * scale[r] * scale[c]);
    GaussianNoise::from_matrix_inf(m.as_view())
        .ok_or_else(|| "an information matrix is not positive definite".into())
}

fn se3(p: &Pose3) -> SE3 {
    let q = p.q.quaternion();
    SE3::from_rot_trans(
        SO3::from_xyzw(q.i, q.j, q.k, q.w),
        Vector3::new(p.t.x, p.t.y, p.t.z),
    )
}

fn build3(g: &PoseGraph3) -> Result<(Graph, Values), String> {
    let mut graph = Graph::new();
    let mut values = Values::new();
    for (i, v) in g.vertices().iter().enumerate() {
        values.insert(Y(i as u32), se3(&v.pose));
        if v.fixed {
            graph.add_factor(fac![
                PriorResidual::new(se3(&v.pose)),
                Y(i as u32),
                1e-9 as cov
            ]);
        }
    }
    for e in g.edges() {
        let n = noise6(e.information.matrix())?;
        let z = se3(&e.measurement);
        match e.from {
            Some(i) => graph.add_factor(fac![
                BetweenResidual::new(z),
                (Y(i as u32), Y(e.to as u32)),
                n
            ]),
            None => graph.add_factor(fac![PriorResidual::new(z), Y(e.to as u32), n]),
        }
    }
    Ok((graph, values))
}

/// Runs the chosen optimiser, counting its steps.
fn optimize(lm: bool, graph: Graph, values: Values) -> Result<(Values, usize, f64), String> {
    let count = Arc::new(AtomicUsize::new(0));
    let (result, seconds) = if lm {
        let mut opt: LevenMarquardt = LevenMarquardt::new_default(graph);
        opt.observers_mut().add(Count(count.clone()));
        timed(|| opt.optimize(values))
    } else {
        let mut opt: GaussNewton = GaussNewton::new_default(graph);
        opt.observers_mut().add(Count(count.clone()));
        timed(|| opt.optimize(values))
    };
    let values = match result {
        Ok(v) | Err(OptError::MaxIterations(v)) => v,
        Err(e) => return Err(format!("{e:?}")),
    };
    Ok((values, count.load(Ordering::Relaxed), seconds))
}

struct Count(Arc<AtomicUsize>);

impl OptObserver for Count {
    fn on_step(&self, _: &Values, _: i64) {
        self.0.fetch_add(1, Ordering::Relaxed);
    }
}

impl Peer for Factrs {
    fn name(&self) -> String {
        if self.lm { "factrs LM" } else { "factrs GN" }.into()
    }

    fn solve(&self, g: &PoseGraph) -> Result<Outcome, String> {
        let (graph, values) = build(g)?;
        let (values, iterations, seconds) = optimize(self.lm, graph, values)?;
        let poses = (0..g.vertices().len())
            .map(|i| {
                let p: &SE2 = values
                    .get(X(i as u32))
                    .ok_or("a pose is missing from the result")?;
                Ok(Pose2::new(p.x(), p.y(), p.theta()))
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Outcome {
            poses,
            iterations: Some(iterations),
            seconds,
        })
    }

    fn solve3(&self, g: &PoseGraph3) -> Option<Result<Outcome<Pose3>, String>> {
        let run = || {
            let (graph, values) = build3(g)?;
            let (values, iterations, seconds) = optimize(self.lm, graph, values)?;
            let poses = (0..g.vertices().len())
                .map(|i| {
                    let p: &SE3 = values
                        .get(Y(i as u32))
                        .ok_or("a pose is missing from the result")?;
                    let (r, t) = (p.rot(), p.xyz());
                    Pose3::from_xyz_quat([t[0], t[1], t[2]], [r.x(), r.y(), r.z(), r.w()])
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
