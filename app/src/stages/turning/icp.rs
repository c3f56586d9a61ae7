//! Point-to-point ICP in the plane: nearest neighbours from a k-d tree, and the closed-form least-squares
//! rigid alignment of the matched pairs (the 2D case of the SVD / Kabsch solution:
//! `theta = atan2(sum(px qy - py qx), sum(px qx + py qy))` over centred pairs).
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rfslam_graph::variables::Pose2;
use serde::{Deserialize, Serialize};

/// Source subsampling of the multi-start stage.
const COARSE_STRIDE: usize = 4;

/// The ICP's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Icp {
    /// Most iterations of one alignment (per initial rotation).
    pub max_iterations: usize,
    /// Stop when an iteration moves the transform by less than this (metres and radians).
    pub tolerance: f64,
}

impl Default for Icp {
    fn default() -> Self {
        Icp {
            max_iterations: 30,
            tolerance: 1e-4,
        }
    }
}

/// An ICP alignment of a source point set to a target.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcpResult {
    /// Maps source points into the target frame.
    pub transform: Pose2,
    /// Mean squared distance from each transformed source point to its nearest target point, m^2.
    pub fitness: f64,
    /// Iterations run, those of the coarse start that won included.
    pub iterations: usize,
    /// Whether the last alignment stopped by `tolerance` rather than at `max_iterations`.
    pub converged: bool,
}

/// The rigid transform minimising `sum |T p_i - q_i|^2` for matched pairs.
pub fn best_rigid_transform(p: &[[f64; 2]], q: &[[f64; 2]]) -> Pose2 {
    best_similarity(p, q, false).0
}

/// The similarity transform (rotation, translation and one scale) minimising `sum |s R p_i + t - q_i|^2`
/// (Umeyama 1991): the rigid part as a pose (`t`, the rotation) and the scale.
pub fn best_similarity_transform(p: &[[f64; 2]], q: &[[f64; 2]]) -> (Pose2, f64) {
    best_similarity(p, q, true)
}

fn best_similarity(p: &[[f64; 2]], q: &[[f64; 2]], scaled: bool) -> (Pose2, f64) {
    let n = p.len().min(q.len()) as f64;
    let (mut pc, mut qc) = ([0.0; 2], [0.0; 2]);
    for (a, b) in p.iter().zip(q) {
        pc[0] += a[0];
        pc[1] += a[1];
        qc[0] += b[0];
        qc[1] += b[1];
    }
    pc = [pc[0] / n, pc[1] / n];
    qc = [qc[0] / n, qc[1] / n];
    let (mut dot, mut cross, mut spread) = (0.0, 0.0, 0.0);
    for (a, b) in p.iter().zip(q) {
        let (px, py) = (a[0] - pc[0], a[1] - pc[1]);
        let (qx, qy) = (b[0] - qc[0], b[1] - qc[1]);
        dot += px * qx + py * qy;
        cross += px * qy - py * qx;
        spread += px * px + py * py;
    }
    let th = cross.atan2(dot);
    let scale = if scaled && spread > 0.0 {
        dot.hypot(cross) / spread
    } else {
        1.0
    };
    let (s, c) = th.sin_cos();
    let pose = Pose2::new(
        qc[0] - scale * (c * pc[0] - s * pc[1]),
        qc[1] - scale * (s * pc[0] + c * pc[1]),
        th,
    );
    (pose, scale)
}

impl Icp {
    /// Aligns from each of the initial rotations (about the origin) and keeps the best fitness: ICP only
    /// finds the nearest minimum, so a large rotation needs a start near it. The starts run on every
    /// `COARSE_STRIDE`-th source point; only the best is refined on all of them (most of the cost of a
    /// multi-start ICP is spent in the basins that lose).
    pub fn align_multi_start(
        &self,
        source: &[[f64; 2]],
        target: &[[f64; 2]],
        rotations: &[f64],
    ) -> Option<IcpResult> {
        if source.len() < 3 || target.len() < 3 {
            return None;
        }
        let tree: ImmutableKdTree<f64, 2> = ImmutableKdTree::new_from_slice(target);
        let coarse: Vec<[f64; 2]> = source.iter().step_by(COARSE_STRIDE).copied().collect();
        let starts = if coarse.len() >= 3 {
            &coarse[..]
        } else {
            source
        };
        let best = rotations
            .iter()
            .map(|&th| self.align_to_tree(starts, target, &tree, Pose2::new(0.0, 0.0, th)))
            .min_by(|x, y| x.fitness.total_cmp(&y.fitness))?;
        let mut refined = self.align_to_tree(source, target, &tree, best.transform);
        refined.iterations += best.iterations;
        Some(refined)
    }

    /// Aligns `source` to `target` from `initial`. Needs at least three points on each side.
    pub fn align(
        &self,
        source: &[[f64; 2]],
        target: &[[f64; 2]],
        initial: Pose2,
    ) -> Option<IcpResult> {
        if source.len() < 3 || target.len() < 3 {
            return None;
        }
        let tree: ImmutableKdTree<f64, 2> = ImmutableKdTree::new_from_slice(target);
        Some(self.align_to_tree(source, target, &tree, initial))
    }

    fn align_to_tree(
        &self,
        source: &[[f64; 2]],
        target: &[[f64; 2]],
        tree: &ImmutableKdTree<f64, 2>,
        initial: Pose2,
    ) -> IcpResult {
        let mut t = initial;
        let mut moved: Vec<[f64; 2]> = Vec::with_capacity(source.len());
        let mut matched: Vec<[f64; 2]> = Vec::with_capacity(source.len());
        let mut iterations = 0;
        let mut converged = false;
        while iterations < self.max_iterations {
            iterations += 1;
            matched.clear();
            for p in source {
                let nn = tree.nearest_one::<SquaredEuclidean>(&t.transform_point(*p));
                matched.push(target[nn.item as usize]);
            }
            let next = best_rigid_transform(source, &matched);
            let step = (next.x - t.x)
                .abs()
                .max((next.y - t.y).abs())
                .max(rfslam_graph::variables::wrap_angle(next.theta - t.theta).abs());
            t = next;
            if step < self.tolerance {
                converged = true;
                break;
            }
        }
        moved.clear();
        moved.extend(source.iter().map(|p| t.transform_point(*p)));
        let fitness = moved
            .iter()
            .map(|p| tree.nearest_one::<SquaredEuclidean>(p).distance)
            .sum::<f64>()
            / moved.len() as f64;
        IcpResult {
            transform: t,
            fitness,
            iterations,
            converged,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_recovers_an_exact_transform() {
        let p = [[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [-1.0, 0.5]];
        let t = Pose2::new(0.3, -1.2, 0.7);
        let q: Vec<[f64; 2]> = p.iter().map(|x| t.transform_point(*x)).collect();
        let est = best_rigid_transform(&p, &q);
        assert!(
            (est.x - t.x).abs() < 1e-12
                && (est.y - t.y).abs() < 1e-12
                && (est.theta - t.theta).abs() < 1e-12
        );
        // Scaled by 1.03 about the origin, then moved: the similarity recovers both, the rigid fit not.
        let q: Vec<[f64; 2]> = p
            .iter()
            .map(|x| t.transform_point([1.03 * x[0], 1.03 * x[1]]))
            .collect();
        let (est, scale) = best_similarity_transform(&p, &q);
        assert!((scale - 1.03).abs() < 1e-12, "{scale}");
        assert!((est.x - t.x).abs() < 1e-12 && (est.theta - t.theta).abs() < 1e-12);
    }
}
