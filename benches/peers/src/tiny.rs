//! tiny-solver's Gauss–Newton (its defaults) on g2o's objective, written as a tiny-solver factor
//! (its automatic differentiation gives the Jacobians):
//! `r = U [R(dth)^T (R_i^T (t_j - t_i) - dt) ; wrap(th_j - th_i - dth)]`, `U^T U = Omega`.
//! Fixed vertices are held with `fix_variable`.
use crate::{timed, Outcome, Peer};
use rfslam_graph::{Pose2, PoseGraph};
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

impl Peer for Tiny {
    fn name(&self) -> String {
        "tiny-solver GN (g2o objective)".into()
    }

    fn solve(&self, g: &PoseGraph) -> Result<Outcome, String> {
        let mut problem = Problem::new();
        let mut init: HashMap<String, na::DVector<f64>> = HashMap::new();
        let name = |i: usize| format!("x{i}");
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
            let (a, b) = (e.from.map(name), name(e.to));
            match &a {
                Some(a) => problem.add_residual_block(3, &[a, &b], Box::new(factor), None),
                None => problem.add_residual_block(3, &[&b], Box::new(factor), None),
            };
        }
        let optimizer = GaussNewtonOptimizer::new();
        let (result, seconds) = timed(|| optimizer.optimize(&problem, &init, None));
        let result = result.ok_or("the optimiser gave no result (a linear solve failed)")?;
        let poses = (0..g.vertices().len())
            .map(|i| {
                let p = result
                    .get(&name(i))
                    .ok_or("a pose is missing from the result")?;
                Ok(Pose2::new(p[0], p[1], p[2]))
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Outcome {
            poses,
            iterations: Some(counter.load(Ordering::Relaxed)),
            seconds,
        })
    }
}
