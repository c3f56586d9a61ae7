//! Variance-component estimation (Förstner 1979): how far off each group of edges' noise model is, from
//! the solved graph itself. For a group `g` of whitened residual rows, the variance factor is
//! `f_g = sum_g w r^2 / r_g`, with the redundancy `r_g = m_g - tr(A_g N^-1 A_g^T)` (`A_g` the group's
//! whitened Jacobian rows, `N = A^T W A` the normal matrix, `w` the robust loss's IRLS weight). A factor
//! above 1 means the group's variances were too small. Rows are split into position (whitened rows 0-1)
//! and heading (row 2), exact for information that is block-diagonal between position and heading, as
//! every edge the pipeline builds is. The trace is estimated with Hutchinson's estimator over seeded
//! Rademacher probes, so the estimate is deterministic.
use crate::graph::PoseGraph;
use crate::linear::{block_rows, BlockPattern, FillOrdering, NormalSolver, SparseCholesky};
use crate::residuals::edge_error_and_jacobians;
use crate::robust::RobustPolicy;
use crate::variables::Pose2;
use nalgebra::Matrix3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Which rows of an edge's whitened residual a group holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Part {
    /// Whitened rows 0-1: the position.
    Position,
    /// Whitened row 2: the heading.
    Heading,
}

impl Part {
    fn rows(self) -> std::ops::Range<usize> {
        match self {
            Part::Position => 0..2,
            Part::Heading => 2..3,
        }
    }

    /// `position` or `heading`.
    pub fn name(self) -> &'static str {
        match self {
            Part::Position => "position",
            Part::Heading => "heading",
        }
    }
}

/// A set of residual rows sharing one variance factor: one part of the residuals of one edge group.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct VarianceGroup {
    /// The edge group's name ([`crate::graph::Group::name`]).
    pub group: String,
    /// Which rows.
    pub part: Part,
}

/// One group's estimate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ComponentEstimate {
    /// The rows estimated.
    pub group: VarianceGroup,
    /// Residual rows in the group.
    pub rows: usize,
    /// `r_g`: how many of those rows the solution does not use up fitting the poses.
    pub redundancy: f64,
    /// `sum w r^2` over the group's whitened rows.
    pub weighted_squares: f64,
    /// `weighted_squares / redundancy`; `None` when the redundancy is too small to tell.
    pub factor: Option<f64>,
}

/// A group whose redundancy is below this many rows keeps its noise model.
pub const MIN_REDUNDANCY: f64 = 20.0;

/// Estimates each group's variance factor at `poses` (one pose per vertex). The gauge is fixed as the
/// solver fixes it. Fails when the normal matrix is not positive definite (a graph with an unobservable
/// direction).
pub fn estimate(
    graph: &PoseGraph,
    poses: &[Pose2],
    robust: &RobustPolicy,
    groups: &[VarianceGroup],
    probes: usize,
) -> Result<Vec<ComponentEstimate>, String> {
    let mut g = graph.clone();
    g.fix_gauge();
    let (pattern, block_of, _) = BlockPattern::of_free_poses(&g);
    let n = pattern.dim();
    // Whitened, IRLS-weighted Jacobian blocks and residuals per edge.
    let losses = robust.per_group(&g);
    let mut rows = Vec::with_capacity(g.edges().len());
    for e in g.edges() {
        let lin = edge_error_and_jacobians(e.from.map(|i| &poses[i]), &poses[e.to], &e.measurement);
        let u = e.information.sqrt_upper();
        let r = u * lin.e;
        let w = losses[e.group.index()].map_or(1.0, |l| l.evaluate(r.norm_squared())[1]);
        let sw = w.sqrt();
        rows.push((
            e.from.and_then(|i| block_of[i]),
            block_of[e.to],
            (u * lin.d_xi) * sw,
            (u * lin.d_xj) * sw,
            r * sw,
        ));
    }
    let mut h = vec![0.0; pattern.nnz()];
    for (bi, bj, ai, aj, _) in &rows {
        let mut add = |a: u32, b: u32, m: Matrix3<f64>| {
            let off = if a == b {
                pattern.diagonal_offset(a)
            } else {
                pattern
                    .off_diagonal_offset(a, b)
                    .expect("the pattern has every edge's block")
            };
            pattern.add_block(&mut h, a, b, off, &block_rows(&m));
        };
        if let Some(a) = *bi {
            add(a, a, ai.transpose() * ai);
        }
        if let Some(b) = *bj {
            add(b, b, aj.transpose() * aj);
        }
        if let (Some(a), Some(b)) = (*bi, *bj) {
            if a < b {
                add(a, b, ai.transpose() * aj);
            } else if b < a {
                add(b, a, aj.transpose() * ai);
            }
        }
    }
    let mut chol = SparseCholesky::new(pattern, 1, FillOrdering::Amd)?;
    if !chol.factorize(&h) {
        return Err("the normal matrix at the solution is not positive definite".into());
    }
    let probes = probes.max(1);
    let mut rng = ChaCha8Rng::seed_from_u64(0x0056_4345);
    let mut out = Vec::with_capacity(groups.len());
    for group in groups {
        let id = g.group_id(&group.group);
        let members: Vec<usize> = g
            .edges()
            .iter()
            .enumerate()
            .filter(|(_, e)| Some(e.group) == id)
            .map(|(k, _)| k)
            .collect();
        let part = group.part.rows();
        let m = members.len() * part.len();
        let weighted_squares: f64 = members
            .iter()
            .map(|&k| part.clone().map(|i| rows[k].4[i].powi(2)).sum::<f64>())
            .sum();
        // Hutchinson: tr(A_g N^-1 A_g^T) = E[b^T N^-1 b], b = A_g^T z.
        let mut trace = 0.0;
        if m > 0 {
            for _ in 0..probes {
                let mut b = vec![0.0; n];
                for &k in &members {
                    let (bi, bj, ai, aj, _) = &rows[k];
                    for i in part.clone() {
                        let z = if rng.random::<bool>() { 1.0 } else { -1.0 };
                        for (blk, a) in [(bi, ai), (bj, aj)] {
                            if let Some(blk) = *blk {
                                let o = 3 * blk as usize;
                                for c in 0..3 {
                                    b[o + c] += z * a[(i, c)];
                                }
                            }
                        }
                    }
                }
                let mut x = b.clone();
                chol.solve_in_place(&mut x);
                trace += b.iter().zip(&x).map(|(p, q)| p * q).sum::<f64>();
            }
            trace /= probes as f64;
        }
        let redundancy = (m as f64 - trace).max(0.0);
        let factor = (redundancy >= MIN_REDUNDANCY).then(|| weighted_squares / redundancy);
        out.push(ComponentEstimate {
            group: group.clone(),
            rows: m,
            redundancy,
            weighted_squares,
            factor,
        });
    }
    Ok(out)
}
