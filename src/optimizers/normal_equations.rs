//! The normal equations `J^T J dx = -J^T r` of the whitened, robust-corrected residuals at a point:
//! the problem compiled onto the free poses' 3x3 block pattern, and one linearisation of it. Shared
//! by the minimisers and the marginal covariances.
use super::SolverOptions;
use crate::graph::PoseGraph;
use crate::linear::{block_rows, BlockPattern};
use crate::residuals::edge_error_and_jacobians;
use crate::robust::RobustLoss;
use crate::variables::Pose2;
use nalgebra::{Matrix3, Vector3};
use std::time::Instant;

/// One edge, resolved to free-block indices and pattern slots.
pub(crate) struct CompiledEdge {
    vi: Option<usize>,
    vj: usize,
    bi: Option<u32>,
    bj: Option<u32>,
    /// Offset of block `(min, max)` of `(bi, bj)` in its columns, when both ends are free.
    off: Option<usize>,
    z: Pose2,
    sqrt_info: Matrix3<f64>,
    loss: Option<RobustLoss>,
}

pub(crate) struct Problem {
    edges: Vec<CompiledEdge>,
    /// Free block -> vertex index.
    pub(crate) free: Vec<usize>,
    pub(crate) pattern: BlockPattern,
}

impl Problem {
    pub(crate) fn new(graph: &PoseGraph, options: &SolverOptions) -> Self {
        let (pattern, block_of, free) = BlockPattern::of_free_poses(graph);
        let losses = options.robust.per_group(graph);
        let edges = graph
            .edges()
            .iter()
            .map(|e| {
                let bi = e.from.and_then(|i| block_of[i]);
                let bj = block_of[e.to];
                let off = match (bi, bj) {
                    (Some(a), Some(b)) => pattern.off_diagonal_offset(a.min(b), a.max(b)),
                    _ => None,
                };
                CompiledEdge {
                    vi: e.from,
                    vj: e.to,
                    bi,
                    bj,
                    off,
                    z: e.measurement,
                    sqrt_info: *e.information.sqrt_upper(),
                    loss: losses[e.group.index()],
                }
            })
            .collect();
        Problem {
            edges,
            free,
            pattern,
        }
    }

    pub(crate) fn num_edges(&self) -> usize {
        self.edges.len()
    }

    pub(crate) fn dim(&self) -> usize {
        3 * self.free.len()
    }

    /// Ceres's cost `1/2 sum rho(|U e|^2)`; non-finite costs come back as `f64::MAX` (Ceres's convention
    /// for a candidate that cannot be evaluated).
    pub(crate) fn cost(&self, poses: &[Pose2]) -> f64 {
        let mut c = 0.0;
        for e in &self.edges {
            let r = e.sqrt_info
                * edge_error_and_jacobians(e.vi.map(|i| &poses[i]), &poses[e.vj], &e.z).e;
            let s = r.norm_squared();
            c += match e.loss {
                Some(l) => l.evaluate(s)[0],
                None => s,
            };
        }
        let c = 0.5 * c;
        if c.is_finite() {
            c
        } else {
            f64::MAX
        }
    }
}

/// A linearisation: the (robust-corrected) whitened residuals and Jacobians per edge, `J^T J` in the
/// pattern's upper CSC values and the gradient `J^T r`.
pub(crate) struct Linearization {
    r: Vec<Vector3<f64>>,
    ji: Vec<Matrix3<f64>>,
    jj: Vec<Matrix3<f64>>,
    pub(crate) h: Vec<f64>,
    pub(crate) g: Vec<f64>,
    pub(crate) cost: f64,
}

impl Linearization {
    pub(crate) fn new(p: &Problem) -> Self {
        let m = p.edges.len();
        Linearization {
            r: vec![Vector3::zeros(); m],
            ji: vec![Matrix3::zeros(); m],
            jj: vec![Matrix3::zeros(); m],
            h: vec![0.0; p.pattern.nnz()],
            g: vec![0.0; p.dim()],
            cost: 0.0,
        }
    }

    /// Evaluates at `poses`; returns false when anything is non-finite.
    pub(crate) fn evaluate(
        &mut self,
        p: &Problem,
        poses: &[Pose2],
        residual_secs: &mut f64,
        jacobian_secs: &mut f64,
    ) -> bool {
        let t0 = Instant::now();
        self.h.iter_mut().for_each(|v| *v = 0.0);
        self.g.iter_mut().for_each(|v| *v = 0.0);
        let mut cost = 0.0;
        for (k, e) in p.edges.iter().enumerate() {
            let lin = edge_error_and_jacobians(e.vi.map(|i| &poses[i]), &poses[e.vj], &e.z);
            let mut r = e.sqrt_info * lin.e;
            let mut ai = e.sqrt_info * lin.d_xi;
            let mut aj = e.sqrt_info * lin.d_xj;
            let s = r.norm_squared();
            match e.loss {
                None => cost += s,
                Some(loss) => {
                    let rho = loss.evaluate(s);
                    cost += rho[0];
                    apply_corrector(rho, s, &mut r, &mut ai, &mut aj);
                }
            }
            self.r[k] = r;
            self.ji[k] = ai;
            self.jj[k] = aj;
        }
        *residual_secs += t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        for (k, e) in p.edges.iter().enumerate() {
            let (r, ai, aj) = (&self.r[k], &self.ji[k], &self.jj[k]);
            if let Some(b) = e.bi {
                add_gradient(&mut self.g, b, ai, r);
                p.pattern.add_block(
                    &mut self.h,
                    b,
                    b,
                    p.pattern.diagonal_offset(b),
                    &block_rows(&(ai.transpose() * ai)),
                );
            }
            if let Some(b) = e.bj {
                add_gradient(&mut self.g, b, aj, r);
                p.pattern.add_block(
                    &mut self.h,
                    b,
                    b,
                    p.pattern.diagonal_offset(b),
                    &block_rows(&(aj.transpose() * aj)),
                );
            }
            if let (Some(a), Some(b), Some(off)) = (e.bi, e.bj, e.off) {
                if a < b {
                    p.pattern.add_block(
                        &mut self.h,
                        a,
                        b,
                        off,
                        &block_rows(&(ai.transpose() * aj)),
                    );
                } else {
                    p.pattern.add_block(
                        &mut self.h,
                        b,
                        a,
                        off,
                        &block_rows(&(aj.transpose() * ai)),
                    );
                }
            }
        }
        *jacobian_secs += t1.elapsed().as_secs_f64();
        self.cost = 0.5 * cost;
        self.cost.is_finite() && self.g.iter().all(|v| v.is_finite())
    }

    /// `J dx` per edge, and `-(J dx)^T (r + J dx / 2)`: the decrease the linear model predicts.
    pub(crate) fn model_cost_change(&self, p: &Problem, dx: &[f64]) -> f64 {
        let mut change = 0.0;
        for (k, e) in p.edges.iter().enumerate() {
            let mut m = Vector3::zeros();
            if let Some(b) = e.bi {
                m += self.ji[k] * block(dx, b);
            }
            if let Some(b) = e.bj {
                m += self.jj[k] * block(dx, b);
            }
            change -= m.dot(&(self.r[k] + 0.5 * m));
        }
        change
    }
}

impl Linearization {
    /// `|J v|^2`.
    pub(crate) fn jacobian_norm_squared(&self, p: &Problem, v: &[f64]) -> f64 {
        let mut sum = 0.0;
        for (k, e) in p.edges.iter().enumerate() {
            let mut m = Vector3::zeros();
            if let Some(b) = e.bi {
                m += self.ji[k] * block(v, b);
            }
            if let Some(b) = e.bj {
                m += self.jj[k] * block(v, b);
            }
            sum += m.norm_squared();
        }
        sum
    }
}

/// Ceres's `Corrector`: rescales residual and Jacobians so the Gauss–Newton model matches the robustified
/// cost to second order (Triggs et al.).
fn apply_corrector(
    rho: [f64; 3],
    s: f64,
    r: &mut Vector3<f64>,
    ai: &mut Matrix3<f64>,
    aj: &mut Matrix3<f64>,
) {
    let sqrt_rho1 = rho[1].sqrt();
    let (residual_scaling, alpha_sq_norm) = if s == 0.0 || rho[2] <= 0.0 {
        (sqrt_rho1, 0.0)
    } else {
        let d = 1.0 + 2.0 * s * rho[2] / rho[1];
        let alpha = 1.0 - d.sqrt();
        (sqrt_rho1 / (1.0 - alpha), alpha / s)
    };
    for a in [ai, aj] {
        if alpha_sq_norm != 0.0 {
            let rt_a = r.transpose() * *a;
            *a -= alpha_sq_norm * (*r * rt_a);
        }
        *a *= sqrt_rho1;
    }
    *r *= residual_scaling;
}

#[inline]
fn block(v: &[f64], b: u32) -> Vector3<f64> {
    let o = 3 * b as usize;
    Vector3::new(v[o], v[o + 1], v[o + 2])
}

#[inline]
fn add_gradient(g: &mut [f64], b: u32, a: &Matrix3<f64>, r: &Vector3<f64>) {
    let v = a.transpose() * r;
    let o = 3 * b as usize;
    g[o] += v[0];
    g[o + 1] += v[1];
    g[o + 2] += v[2];
}
