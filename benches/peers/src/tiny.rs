//! tiny-solver's Gauss–Newton (its defaults) on g2o's objective, written as a tiny-solver factor
//! (its automatic differentiation gives the Jacobians):
//! `r = U [R(dth)^T (R_i^T (t_j - t_i) - dt) ; wrap(th_j - th_i - dth)]`, `U^T U = Omega`.
//! Fixed vertices are held with `fix_variable` (in 3-D by a stiff prior). In 3-D the factor is g2o's `EdgeSE3` on tiny-solver's
//! SE(3) manifold (parameters `[qx, qy, qz, qw, tx, ty, tz]`).
use crate::{timed, Outcome, Peer};
use rfslam_graph::{Pose2, Pose3, PoseGraph, PoseGraph3};
use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use tiny_solver::factors::Factor;
use tiny_solver::na;
use tiny_solver::{GaussNewtonOptimizer, Optimizer, Problem};

pub struct Tiny;

struct G2oEdge {
    prior: bool,
    z: [f64; 3],
    u: [[f64; 3]; 3],
    /// Counts the Jacobian evaluations (one per iteration) on one edge.
    jacobians: Option<Arc<AtomicUsize>>,
}

impl<T: na::RealField> Factor<T> for G2oEdge {
    fn residual_func(&self, params: &[na::DVector<T>]) -> na::DVector<T> {
        if let Some(c) = &self.jacobians {
            if std::any::type_name::<T>() != "f64" {
                c.fetch_add(1, Ordering::Relaxed);
            }
        }
        let c = |v: f64| T::from_f64(v).unwrap();
        let (xi, yi, ti, xj) = if self.prior {
            (c(0.0), c(0.0), c(0.0), &params[0])
        } else {
            let p = &params[0];
            (p[0].clone(), p[1].clone(), p[2].clone(), &params[1])
        };
        let (si, ci) = (ti.clone().sin(), ti.clone().cos());
        let dx = xj[0].clone() - xi;
        let dy = xj[1].clone() - yi;
        let ax = ci.clone() * dx.clone() + si.clone() * dy.clone() - c(self.z[0]);
        let ay = -si * dx + ci * dy - c(self.z[1]);
        let (sz, cz) = self.z[2].sin_cos();
        let d = xj[2].clone() - ti - c(self.z[2]);
        let e = [
            c(cz) * ax.clone() + c(sz) * ay.clone(),
            -c(sz) * ax + c(cz) * ay,
            d.clone().sin().atan2(d.cos()),
        ];
        na::DVector::from_fn(3, |r, _| {
            (0..3).fold(c(0.0), |acc, k| acc + c(self.u[r][k]) * e[k].clone())
        })
    }
}

/// g2o's `EdgeSE3`: `E = Z^-1 Xi^-1 Xj`, `r = U [t(E) ; s vec(q(E))]`, `s` making `w(E) >= 0`.
struct G2oEdge3 {
    prior: bool,
    /// `[qx, qy, qz, qw, tx, ty, tz]` of Z.
    z: [f64; 7],
    u: [[f64; 6]; 6],
    jacobians: Option<Arc<AtomicUsize>>,
}

/// `a b` for quaternions `[x, y, z, w]`.
fn qmul<T: na::RealField>(a: &[T; 4], b: &[T; 4]) -> [T; 4] {
    let [ax, ay, az, aw] = a.clone();
    let [bx, by, bz, bw] = b.clone();
    [
        aw.clone() * bx.clone() + ax.clone() * bw.clone() + ay.clone() * bz.clone()
            - az.clone() * by.clone(),
        aw.clone() * by.clone() - ax.clone() * bz.clone()
            + ay.clone() * bw.clone()
            + az.clone() * bx.clone(),
        aw.clone() * bz.clone() + ax.clone() * by.clone() - ay.clone() * bx.clone()
            + az.clone() * bw.clone(),
        aw * bw - ax * bx - ay * by - az * bz,
    ]
}

fn conj<T: na::RealField>(q: &[T; 4]) -> [T; 4] {
    [-q[0].clone(), -q[1].clone(), -q[2].clone(), q[3].clone()]
}

/// `q v q^-1` for a unit `q`.
fn rotate<T: na::RealField>(q: &[T; 4], v: [T; 3]) -> [T; 3] {
    let zero = T::zero();
    let r = qmul(
        &qmul(q, &[v[0].clone(), v[1].clone(), v[2].clone(), zero]),
        &conj(q),
    );
    [r[0].clone(), r[1].clone(), r[2].clone()]
}

fn unit<T: na::RealField>(q: [T; 4]) -> [T; 4] {
    let n = q
        .iter()
        .fold(T::zero(), |a, v| a + v.clone() * v.clone())
        .sqrt();
    q.map(|v| v / n.clone())
}

impl<T: na::RealField> Factor<T> for G2oEdge3 {
    fn residual_func(&self, params: &[na::DVector<T>]) -> na::DVector<T> {
        if let Some(c) = &self.jacobians {
            if std::any::type_name::<T>() != "f64" {
                c.fetch_add(1, Ordering::Relaxed);
            }
        }
        let c = |v: f64| T::from_f64(v).unwrap();
        let split = |p: &na::DVector<T>| {
            (
                unit([p[0].clone(), p[1].clone(), p[2].clone(), p[3].clone()]),
                [p[4].clone(), p[5].clone(), p[6].clone()],
            )
        };
        let (qi, ti) = if self.prior {
            ([c(0.0), c(0.0), c(0.0), c(1.0)], [c(0.0), c(0.0), c(0.0)])
        } else {
            split(&params[0])
        };
        let (qj, tj) = split(&params[if self.prior { 0 } else { 1 }]);
        let qz = unit([c(self.z[0]), c(self.z[1]), c(self.z[2]), c(self.z[3])]);
        let tz = [c(self.z[4]), c(self.z[5]), c(self.z[6])];
        let d = [
            tj[0].clone() - ti[0].clone(),
            tj[1].clone() - ti[1].clone(),
            tj[2].clone() - ti[2].clone(),
        ];
        let u = rotate(&conj(&qi), d);
        let et = rotate(
            &conj(&qz),
            [
                u[0].clone() - tz[0].clone(),
                u[1].clone() - tz[1].clone(),
                u[2].clone() - tz[2].clone(),
            ],
        );
        let qe = unit(qmul(&qmul(&conj(&qz), &conj(&qi)), &qj));
        let s = if qe[3] < T::zero() { c(-1.0) } else { c(1.0) };
        let e = [
            et[0].clone(),
            et[1].clone(),
            et[2].clone(),
            s.clone() * qe[0].clone(),
            s.clone() * qe[1].clone(),
            s * qe[2].clone(),
        ];
        na::DVector::from_fn(6, |r, _| {
            (0..6).fold(c(0.0), |acc, k| acc + c(self.u[r][k]) * e[k].clone())
        })
    }
}

/// tiny-solver's layout of a pose.
fn tiny_se3(p: &Pose3) -> [f64; 7] {
    let [x, y, z, qx, qy, qz, qw] = p.to_xyz_quat();
    [qx, qy, qz, qw, x, y, z]
}

/// The vertex's name in tiny-solver's problem.
fn name(i: usize) -> String {
    format!("x{i}")
}

/// Adds one edge's factor (a prior's on `to` alone).
fn add(
    problem: &mut Problem,
    dim: usize,
    from: Option<usize>,
    to: usize,
    f: Box<dyn tiny_solver::factors::FactorImpl + Send>,
) {
    let b = name(to);
    match from.map(name) {
        Some(a) => problem.add_residual_block(dim, &[&a, &b], f, None),
        None => problem.add_residual_block(dim, &[&b], f, None),
    };
}

/// Runs Gauss–Newton from `init`, timed, and reads every vertex back with `pose`.
fn run<P>(
    problem: &Problem,
    init: &HashMap<String, na::DVector<f64>>,
    n: usize,
    counter: &AtomicUsize,
    pose: impl Fn(&na::DVector<f64>) -> Result<P, String>,
) -> Result<Outcome<P>, String> {
    let optimizer = GaussNewtonOptimizer::new();
    let (result, seconds) = timed(|| optimizer.optimize(problem, init, None));
    let result = result.ok_or("the optimiser gave no result (a linear solve failed)")?;
    let poses = (0..n)
        .map(|i| {
            pose(
                result
                    .get(&name(i))
                    .ok_or("a pose is missing from the result")?,
            )
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(Outcome {
        poses,
        iterations: Some(counter.load(Ordering::Relaxed)),
        seconds,
    })
}

impl Peer for Tiny {
    fn name(&self) -> String {
        "tiny-solver GN (g2o objective)".into()
    }

    fn solve(&self, g: &PoseGraph) -> Result<Outcome, String> {
        let mut problem = Problem::new();
        let mut init: HashMap<String, na::DVector<f64>> = HashMap::new();
        for (i, v) in g.vertices().iter().enumerate() {
            init.insert(
                name(i),
                na::DVector::from_vec(vec![v.pose.x, v.pose.y, v.pose.theta]),
            );
            if v.fixed {
                for k in 0..3 {
                    problem.fix_variable(&name(i), k);
                }
            }
        }
        let counter = Arc::new(AtomicUsize::new(0));
        for (k, e) in g.edges().iter().enumerate() {
            let su = e.information.sqrt_upper();
            let factor = G2oEdge {
                prior: e.from.is_none(),
                z: e.measurement.to_array(),
                u: [0, 1, 2].map(|r| [0, 1, 2].map(|c| su[(r, c)])),
                jacobians: (k == 0).then(|| counter.clone()),
            };
            add(&mut problem, 3, e.from, e.to, Box::new(factor));
        }
        run(&problem, &init, g.vertices().len(), &counter, |p| {
            Ok(Pose2::new(p[0], p[1], p[2]))
        })
    }

    fn solve3(&self, g: &PoseGraph3) -> Option<Result<Outcome<Pose3>, String>> {
        let solve = || {
            let mut problem = Problem::new();
            let mut init: HashMap<String, na::DVector<f64>> = HashMap::new();
            let manifold = Arc::new(tiny_solver::manifold::se3::SE3Manifold);
            for (i, v) in g.vertices().iter().enumerate() {
                init.insert(name(i), na::DVector::from_vec(tiny_se3(&v.pose).to_vec()));
                problem.set_variable_manifold(&name(i), manifold.clone());
                if v.fixed {
                    // Fixing ambient entries leaves the tangent's columns in the system (singular):
                    // a stiff prior holds the pose instead.
                    let stiff = G2oEdge3 {
                        prior: true,
                        z: tiny_se3(&v.pose),
                        u: std::array::from_fn(|r| {
                            std::array::from_fn(|c| if r == c { 1e6 } else { 0.0 })
                        }),
                        jacobians: None,
                    };
                    problem.add_residual_block(6, &[&name(i)], Box::new(stiff), None);
                }
            }
            let counter = Arc::new(AtomicUsize::new(0));
            for (k, e) in g.edges().iter().enumerate() {
                let su = e.information.sqrt_upper();
                let factor = G2oEdge3 {
                    prior: e.from.is_none(),
                    z: tiny_se3(&e.measurement),
                    u: std::array::from_fn(|r| std::array::from_fn(|c| su[(r, c)])),
                    jacobians: (k == 0).then(|| counter.clone()),
                };
                add(&mut problem, 6, e.from, e.to, Box::new(factor));
            }
            run(&problem, &init, g.vertices().len(), &counter, |p| {
                Pose3::from_xyz_quat([p[4], p[5], p[6]], [p[0], p[1], p[2], p[3]])
                    .ok_or_else(|| "a zero quaternion in the result".to_string())
            })
        };
        Some(solve())
    }
}
