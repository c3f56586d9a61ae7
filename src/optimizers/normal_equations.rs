//! The normal equations `J^T J dx = -J^T r` of the whitened, robust-corrected residuals at a point:
//! the problem compiled onto the free poses' block pattern (3x3 blocks in 2-D, 6x6 in 3-D), and one
//! linearisation of it. Shared by the minimisers and the marginal covariances.
use super::SolverOptions;
use crate::graph::PoseGraph;
use crate::linear::BlockPattern;
use crate::noise::InformationOf;
use crate::residuals::{edge_error_and_jacobians, edge_error_and_jacobians3, Residual};
use crate::robust::RobustLoss;
use crate::variables::{wrap_angle, Pose, Pose2, Pose3};
use nalgebra::{SMatrix, SVector};
use std::time::Instant;

/// What the trust region needs of a pose type with a `D`-dimensional tangent space.
pub(crate) trait Tangent<const D: usize>:
    Residual + Pose<Information = InformationOf<D>>
{
    /// Whether an accepted step that did far better than its model is tried longer (see
    /// `trust_region::extend`). In 3-D, g2o's rotation error `vec(q)` saturates as an edge's
    /// rotation error grows, and graphs with large rotational residuals (tinyGrid3D) have directions
    /// where the model's curvature is many times the cost's: Gauss–Newton crawls there (234
    /// iterations to the optimum). 2-D keeps Ceres's loop step for step.
    const EXTEND_STEPS: bool;
    /// The edge's error and its Jacobians with respect to both poses' tangents.
    #[allow(clippy::type_complexity)]
    fn linearize(
        xi: Option<&Self>,
        xj: &Self,
        z: &Self,
    ) -> (SVector<f64, D>, SMatrix<f64, D, D>, SMatrix<f64, D, D>);
    /// The edge's error alone.
    fn error(xi: Option<&Self>, xj: &Self, z: &Self) -> SVector<f64, D>;
    /// `X + d`, `d` the `D` scalars of one block.
    fn retract(&self, d: &[f64]) -> Self;
    /// The squared norm of the ambient parameters (Ceres's `x_norm`).
    fn norm_sq(&self) -> f64;
    /// The squared ambient distance.
    fn distance_sq(&self, other: &Self) -> f64;
    /// `max |x - Plus(x, -g)|` over the ambient coordinates, `g` one block's gradient.
    fn gradient_max_norm(&self, g: &[f64]) -> f64;
}

impl Tangent<3> for Pose2 {
    const EXTEND_STEPS: bool = false;
    #[inline]
    fn linearize(
        xi: Option<&Self>,
        xj: &Self,
        z: &Self,
    ) -> (SVector<f64, 3>, SMatrix<f64, 3, 3>, SMatrix<f64, 3, 3>) {
        let l = edge_error_and_jacobians(xi, xj, z);
        (l.e, l.d_xi, l.d_xj)
    }
    #[inline]
    fn error(xi: Option<&Self>, xj: &Self, z: &Self) -> SVector<f64, 3> {
        edge_error_and_jacobians(xi, xj, z).e
    }
    /// Ceres's `Plus` for our manifold: Euclidean in x, y; the angle wrapped.
    #[inline]
    fn retract(&self, d: &[f64]) -> Self {
        Pose2::new(self.x + d[0], self.y + d[1], wrap_angle(self.theta + d[2]))
    }
    fn norm_sq(&self) -> f64 {
        self.x * self.x + self.y * self.y + self.theta * self.theta
    }
    fn distance_sq(&self, q: &Self) -> f64 {
        (self.x - q.x).powi(2) + (self.y - q.y).powi(2) + (self.theta - q.theta).powi(2)
    }
    fn gradient_max_norm(&self, g: &[f64]) -> f64 {
        let th = self.theta;
        g[0].abs()
            .max(g[1].abs())
            .max((th - wrap_angle(th - g[2])).abs())
    }
}

impl Tangent<6> for Pose3 {
    const EXTEND_STEPS: bool = true;
    #[inline]
    fn linearize(
        xi: Option<&Self>,
        xj: &Self,
        z: &Self,
    ) -> (SVector<f64, 6>, SMatrix<f64, 6, 6>, SMatrix<f64, 6, 6>) {
        let l = edge_error_and_jacobians3(xi, xj, z);
        (l.e, l.d_xi, l.d_xj)
    }
    #[inline]
    fn error(xi: Option<&Self>, xj: &Self, z: &Self) -> SVector<f64, 6> {
        crate::residuals::edge_error3(xi, xj, z)
    }
    #[inline]
    fn retract(&self, d: &[f64]) -> Self {
        self.plus(d.try_into().expect("a 3-D block has 6 scalars"))
    }
    fn norm_sq(&self) -> f64 {
        self.ambient_norm_sq()
    }
    fn distance_sq(&self, other: &Self) -> f64 {
        self.ambient_distance_sq(other)
    }
    fn gradient_max_norm(&self, g: &[f64]) -> f64 {
        let minus: [f64; 6] = std::array::from_fn(|k| -g[k]);
        let other = self.plus(&minus);
        (self.t - other.t)
            .abs()
            .max()
            .max((self.q.coords - other.q.coords).abs().max())
    }
}

/// One edge, resolved to free-block indices and pattern slots.
pub(crate) struct CompiledEdge<P, const D: usize> {
    vi: Option<usize>,
    vj: usize,
    bi: Option<u32>,
    bj: Option<u32>,
    /// Offset of block `(min, max)` of `(bi, bj)` in its columns, when both ends are free.
    off: Option<usize>,
    z: P,
    sqrt_info: SMatrix<f64, D, D>,
    loss: Option<RobustLoss>,
}

pub(crate) struct Problem<P = Pose2, const D: usize = 3> {
    edges: Vec<CompiledEdge<P, D>>,
    /// Free block -> vertex index.
    pub(crate) free: Vec<usize>,
    pub(crate) pattern: BlockPattern,
}

impl<P: Tangent<D>, const D: usize> Problem<P, D> {
    pub(crate) fn new(graph: &PoseGraph<P>, options: &SolverOptions) -> Self {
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
        D * self.free.len()
    }

    /// Ceres's cost `1/2 sum rho(|U e|^2)`; non-finite costs come back as `f64::MAX` (Ceres's convention
    /// for a candidate that cannot be evaluated).
    pub(crate) fn cost(&self, poses: &[P]) -> f64 {
        let mut c = 0.0;
        for e in &self.edges {
            let r = e.sqrt_info * P::error(e.vi.map(|i| &poses[i]), &poses[e.vj], &e.z);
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
pub(crate) struct Linearization<const D: usize = 3> {
    r: Vec<SVector<f64, D>>,
    ji: Vec<SMatrix<f64, D, D>>,
    jj: Vec<SMatrix<f64, D, D>>,
    pub(crate) h: Vec<f64>,
    pub(crate) g: Vec<f64>,
    pub(crate) cost: f64,
}

impl<const D: usize> Linearization<D> {
    pub(crate) fn new<P: Tangent<D>>(p: &Problem<P, D>) -> Self {
        let m = p.edges.len();
        Linearization {
            r: vec![SVector::zeros(); m],
            ji: vec![SMatrix::zeros(); m],
            jj: vec![SMatrix::zeros(); m],
            h: vec![0.0; p.pattern.nnz()],
            g: vec![0.0; p.dim()],
            cost: 0.0,
        }
    }

    /// Evaluates at `poses`; returns false when anything is non-finite.
    pub(crate) fn evaluate<P: Tangent<D>>(
        &mut self,
        p: &Problem<P, D>,
        poses: &[P],
        residual_secs: &mut f64,
        jacobian_secs: &mut f64,
    ) -> bool {
        let t0 = Instant::now();
        self.h.iter_mut().for_each(|v| *v = 0.0);
        self.g.iter_mut().for_each(|v| *v = 0.0);
        let mut cost = 0.0;
        for (k, e) in p.edges.iter().enumerate() {
            let (err, d_xi, d_xj) = P::linearize(e.vi.map(|i| &poses[i]), &poses[e.vj], &e.z);
            let mut r = e.sqrt_info * err;
            let mut ai = e.sqrt_info * d_xi;
            let mut aj = e.sqrt_info * d_xj;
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
                p.pattern.add_matrix(
                    &mut self.h,
                    b,
                    b,
                    p.pattern.diagonal_offset(b),
                    &(ai.transpose() * ai),
                );
            }
            if let Some(b) = e.bj {
                add_gradient(&mut self.g, b, aj, r);
                p.pattern.add_matrix(
                    &mut self.h,
                    b,
                    b,
                    p.pattern.diagonal_offset(b),
                    &(aj.transpose() * aj),
                );
            }
            if let (Some(a), Some(b), Some(off)) = (e.bi, e.bj, e.off) {
                if a < b {
                    p.pattern
                        .add_matrix(&mut self.h, a, b, off, &(ai.transpose() * aj));
                } else {
                    p.pattern
                        .add_matrix(&mut self.h, b, a, off, &(aj.transpose() * ai));
                }
            }
        }
        *jacobian_secs += t1.elapsed().as_secs_f64();
        self.cost = 0.5 * cost;
        self.cost.is_finite() && self.g.iter().all(|v| v.is_finite())
    }

    /// `J dx` per edge, and `-(J dx)^T (r + J dx / 2)`: the decrease the linear model predicts.
    pub(crate) fn model_cost_change<P: Tangent<D>>(&self, p: &Problem<P, D>, dx: &[f64]) -> f64 {
        let mut change = 0.0;
        for (k, e) in p.edges.iter().enumerate() {
            let mut m = SVector::<f64, D>::zeros();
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

impl<const D: usize> Linearization<D> {
    /// `|J v|^2`.
    pub(crate) fn jacobian_norm_squared<P: Tangent<D>>(&self, p: &Problem<P, D>, v: &[f64]) -> f64 {
        let mut sum = 0.0;
        for (k, e) in p.edges.iter().enumerate() {
            let mut m = SVector::<f64, D>::zeros();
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
fn apply_corrector<const D: usize>(
    rho: [f64; 3],
    s: f64,
    r: &mut SVector<f64, D>,
    ai: &mut SMatrix<f64, D, D>,
    aj: &mut SMatrix<f64, D, D>,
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
fn block<const D: usize>(v: &[f64], b: u32) -> SVector<f64, D> {
    let o = D * b as usize;
    SVector::from_fn(|k, _| v[o + k])
}

#[inline]
fn add_gradient<const D: usize>(
    g: &mut [f64],
    b: u32,
    a: &SMatrix<f64, D, D>,
    r: &SVector<f64, D>,
) {
    let v = a.transpose() * r;
    let o = D * b as usize;
    for k in 0..D {
        g[o + k] += v[k];
    }
}
