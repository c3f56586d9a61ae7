//! Marginal covariances of the poses at an estimate: the 3x3 diagonal blocks of `(J^T J)^-1`, `J` the
//! whitened Jacobian with the robust losses' corrections (Triggs), as Ceres's `Covariance` computes them.
//! Under a common start they are relative to the gauge (the first pose, held fixed); under anchored
//! starts, absolute. They say how well the graph pins each pose given its noise model, not how far off
//! the pose is: a graph whose loops are wrong can be sure and wrong.
use super::normal_equations::{Linearization, Problem};
use super::SolverOptions;
use crate::error::{Error, Result};
use crate::graph::PoseGraph;
use crate::linear::{NormalSolver, SparseCholesky};
use nalgebra::Matrix3;
use std::time::Instant;

/// Per vertex (in vertex order), its pose's covariance (x, y, theta: m^2, m rad, rad^2); `None` for a
/// vertex held fixed.
#[derive(Clone, Debug, PartialEq)]
pub struct Marginals {
    /// Per vertex, its 3x3 covariance (x, y, theta); `None` for a fixed vertex.
    pub covariances: Vec<Option<Matrix3<f64>>>,
    /// Time taken, s.
    pub seconds: f64,
}

impl Marginals {
    /// The position part of vertex `v`'s covariance: `[xx, xy, yy]`.
    pub fn position(&self, v: usize) -> Option<[f64; 3]> {
        self.covariances[v].map(|c| [c[(0, 0)], c[(0, 1)], c[(1, 1)]])
    }
}

/// Columns of `(J^T J)^-1` solved at once: 3 per pose.
const POSES_PER_BATCH: usize = 64;

/// The Rust backend's marginals at the graph's poses (its fixed vertices are the gauge).
pub(super) fn rust_marginals(graph: &PoseGraph, options: &SolverOptions) -> Result<Marginals> {
    let start = Instant::now();
    let fail = |message: String| Error::Solve {
        backend: "rust",
        message,
    };
    let problem = Problem::new(graph, options);
    let mut lin = Linearization::new(&problem);
    if !lin.evaluate(&problem, &graph.poses(), &mut 0.0, &mut 0.0) {
        return Err(fail(
            "marginals: the residuals or Jacobians at the estimate are not finite".into(),
        ));
    }
    let mut chol = SparseCholesky::new(problem.pattern.clone(), options.threads, options.ordering)
        .map_err(fail)?;
    if !chol.factorize(&lin.h) {
        return Err(fail(
            "marginals: J^T J at the estimate is not positive definite: some pose is not pinned by its \
             edges (a direction no edge observes)"
                .into(),
        ));
    }
    let n = problem.dim();
    let mut covariances = vec![None; graph.vertices().len()];
    let blocks: Vec<usize> = (0..problem.free.len()).collect();
    let mut rhs = Vec::new();
    for batch in blocks.chunks(POSES_PER_BATCH) {
        let cols = 3 * batch.len();
        rhs.clear();
        rhs.resize(n * cols, 0.0);
        for (k, &b) in batch.iter().enumerate() {
            for d in 0..3 {
                rhs[(3 * k + d) * n + 3 * b + d] = 1.0;
            }
        }
        chol.solve_columns_in_place(&mut rhs, cols).map_err(fail)?;
        for (k, &b) in batch.iter().enumerate() {
            let c = Matrix3::from_fn(|r, d| rhs[(3 * k + d) * n + 3 * b + r]);
            // Symmetric by construction; averaged so that rounding does not make it otherwise.
            covariances[problem.free[b]] = Some((c + c.transpose()) * 0.5);
        }
    }
    Ok(Marginals {
        covariances,
        seconds: start.elapsed().as_secs_f64(),
    })
}

#[cfg(test)]
mod tests {
    use super::super::{marginals, RustBackend, SolverOptions};
    use crate::graph::{EdgeKind, PoseGraph};
    use crate::noise::Information;
    use crate::variables::Pose2;
    use nalgebra::Matrix3;

    /// Two odometry steps of 1 m east from a fixed start, each with variances (a, a, b): the second
    /// pose's covariance is the first step's carried by a 1 m lever arm plus the second step's,
    /// `[[2a, 0, 0], [0, 2a + b, b], [0, b, 2b]]` (a tree: the linearised propagation is exact).
    #[test]
    fn a_chain_matches_covariance_propagation() {
        let (a, b) = (0.04, 0.01);
        let info = Information::from_variances([a, a, b]).unwrap();
        let mut g = PoseGraph::new();
        for k in 0..3 {
            g.add_vertex(k, Pose2::new(k as f64, 0.0, 0.0)).unwrap();
        }
        for k in 0..2 {
            let z = Pose2::new(1.0, 0.0, 0.0);
            g.add_edge(Some(k), k + 1, z, info, EdgeKind::Odometry)
                .unwrap();
        }
        let m = marginals(&g, &g.poses(), &RustBackend, &SolverOptions::default()).unwrap();
        assert!(m.covariances[0].is_none(), "the gauge");
        let c1 = m.covariances[1].unwrap();
        let c2 = m.covariances[2].unwrap();
        let want1 = Matrix3::from_diagonal(&nalgebra::Vector3::new(a, a, b));
        let want2 = Matrix3::new(2.0 * a, 0.0, 0.0, 0.0, 2.0 * a + b, b, 0.0, b, 2.0 * b);
        assert!((c1 - want1).abs().max() < 1e-12, "{c1}");
        assert!((c2 - want2).abs().max() < 1e-12, "{c2}");
        let p = m.position(2).unwrap();
        assert!((p[0] - 2.0 * a).abs() + p[1].abs() + (p[2] - 2.0 * a - b).abs() < 1e-12);
    }

    /// A step turned by 90 degrees: its covariance in the world frame is the step's, rotated.
    #[test]
    fn a_turned_step_is_rotated_into_the_world() {
        let info = Information::from_variances([0.09, 0.01, 0.02]).unwrap();
        let mut g = PoseGraph::new();
        g.add_vertex(0, Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2))
            .unwrap();
        g.add_vertex(1, Pose2::new(0.0, 2.0, std::f64::consts::FRAC_PI_2))
            .unwrap();
        g.add_edge(
            Some(0),
            1,
            Pose2::new(2.0, 0.0, 0.0),
            info,
            EdgeKind::Odometry,
        )
        .unwrap();
        let m = marginals(&g, &g.poses(), &RustBackend, &SolverOptions::default()).unwrap();
        let c = m.covariances[1].unwrap();
        // Along the step (world y) 0.09, across it (world x) 0.01.
        let want = Matrix3::new(0.01, 0.0, 0.0, 0.0, 0.09, 0.0, 0.0, 0.0, 0.02);
        assert!((c - want).abs().max() < 1e-12, "{c}");
    }

    #[test]
    fn poses_that_do_not_fit_the_graph_are_an_error() {
        let mut g = PoseGraph::new();
        g.add_vertex(0, Pose2::new(0.0, 0.0, 0.0)).unwrap();
        g.add_vertex(1, Pose2::new(1.0, 0.0, 0.0)).unwrap();
        let info = Information::from_variances([1.0, 1.0, 1.0]).unwrap();
        g.add_edge(
            Some(0),
            1,
            Pose2::new(1.0, 0.0, 0.0),
            info,
            EdgeKind::Odometry,
        )
        .unwrap();
        let o = SolverOptions::default();
        let short = marginals(&g, &g.poses()[..1], &RustBackend, &o);
        assert!(short.unwrap_err().to_string().contains("one per vertex"));
        let nan = [Pose2::new(0.0, 0.0, 0.0), Pose2::new(f64::NAN, 0.0, 0.0)];
        assert!(marginals(&g, &nan, &RustBackend, &o).is_err());
    }
}
