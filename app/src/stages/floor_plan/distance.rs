//! The walkable-area residual: a node's distance to the walkable area, zero inside,
//!
//! ```text
//!   r(p) = d_W(p) / sigma,   d_W(p) = min_{q in W} |p - q|,
//! ```
//!
//! linearised at the node's position as a prior. With `q` the centre of the nearest walkable cell and
//! `n = (p - q) / |p - q|`, the Gauss–Newton model of `r` is `n . (p' - q) / sigma`: a prior at `q`
//! with information `n n^T / sigma^2` (in the world frame; the prior's own frame turns it), stiff
//! across the wall and free along it. Solving with these
//! priors, relinearising and solving again is Gauss–Newton on `r` with the rest of the graph solved
//! at each step. Inside, `r` is zero (the hinge); the pipeline keeps a term on a node that a solve
//! has put at its wall line until a solve moves it further in (an active set, [`WallPrior::holds`]).
use super::WalkableArea;
use rfslam_graph::noise::{Information, InformationError};

/// Information along a wall, and on the heading: about a kilometre's standard deviation, so the
/// prior's matrix stays positive definite while holding nothing but the distance.
const FREE: f64 = 1e-6;

/// The residual linearised at a node outside the area, as the pose prior `(target, heading)`.
#[derive(Clone, Copy, Debug)]
pub struct WallPrior {
    /// The nearest walkable cell's centre `q`: the prior's position.
    pub target: [f64; 2],
    /// The prior's heading: the node's at the linearisation. A prior's position error is in its
    /// measurement's frame, `R(heading)^T (p - q)`, so the information is turned by it.
    pub heading: f64,
    /// `n`, the unit normal from the area towards the node, in the world frame.
    pub normal: [f64; 2],
    /// `m m^T / sigma^2` with `m = R(heading)^T n`, and next to nothing along the wall and on the
    /// heading.
    pub information: Information,
}

impl WallPrior {
    /// Whether `p` is at or beyond the wall line through `q` (the term pushes it in): an active set
    /// keeps the term while this holds, so a node held at a wall is not let out again.
    pub fn holds(&self, p: [f64; 2]) -> bool {
        let [q, n] = [self.target, self.normal];
        (p[0] - q[0]) * n[0] + (p[1] - q[1]) * n[1] >= 0.0
    }
}

/// The residual linearised at a node at `p` with heading `heading`, when `p` is outside the area
/// (`None` inside, or with no walkable cell).
pub fn linearise(
    area: &WalkableArea,
    p: [f64; 2],
    heading: f64,
    sigma: f64,
) -> Option<Result<WallPrior, InformationError>> {
    if area.contains(p) {
        return None;
    }
    let q = area.nearest(p)?;
    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
    let d = dx.hypot(dy);
    if d == 0.0 {
        return None;
    }
    let (nx, ny, w) = (dx / d, dy / d, sigma.powi(-2));
    let (s, c) = heading.sin_cos();
    let (mx, my) = (c * nx + s * ny, -s * nx + c * ny);
    let m = nalgebra::Matrix3::new(
        w * mx * mx + FREE,
        w * mx * my,
        0.0,
        w * mx * my,
        w * my * my + FREE,
        0.0,
        0.0,
        0.0,
        FREE,
    );
    Some(Information::new(m).map(|information| WallPrior {
        target: q,
        heading,
        normal: [nx, ny],
        information,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::floor_plan::{PlanAreas, Polygon};

    fn corridor() -> WalkableArea {
        let outline = Polygon {
            name: String::new(),
            walkable: true,
            rings: vec![vec![[0.0, 0.0], [20.0, 0.0], [20.0, 2.0], [0.0, 2.0]]],
        };
        let plan = PlanAreas {
            outline,
            rooms: vec![],
        };
        WalkableArea::new(&plan, 0.25, 0.5)
    }

    #[test]
    fn the_prior_holds_the_distance_across_the_wall_and_nothing_along_it() {
        let area = corridor();
        assert!(linearise(&area, [5.0, 1.0], 0.0, 0.1).is_none());
        let w = linearise(&area, [5.1, 4.0], 0.0, 0.1).unwrap().unwrap();
        let (q, info) = (w.target, w.information);
        assert!(w.holds([5.0, 1.9]) && !w.holds([5.0, 1.8]));
        // Off the raster (its margin ends 0.75 m past the outline) it still finds the corridor.
        let far = linearise(&area, [-30.0, 1.0], 0.0, 0.1).unwrap().unwrap();
        assert!(
            (far.target[0] - 0.125).abs() < 1e-12 && far.normal[0] < -0.99,
            "{far:?}"
        );
        // The nearest inside cell centre is the top row's, straight below.
        assert!(
            (q[1] - 1.875).abs() < 1e-12 && (q[0] - 5.125).abs() < 1e-12,
            "{q:?}"
        );
        let m = info.matrix();
        // Across the wall (y) nearly 1/sigma^2; along it (x) and on the heading free.
        assert!((m[(1, 1)] - 100.0).abs() < 0.1, "{m}");
        assert!(m[(0, 0)] < 0.05 && m[(2, 2)] < 1e-5, "{m}");
    }

    #[test]
    fn a_node_heading_along_the_y_axis_is_still_held_across_the_wall() {
        use rfslam_graph::graph::{EdgeKind, PoseGraph};
        use rfslam_graph::optimizers::{solve, RustBackend, SolverOptions};
        use rfslam_graph::variables::Pose2;
        let area = corridor();
        let theta = std::f64::consts::FRAC_PI_2;
        // Straight above a cell centre, so the wall line is level.
        let w = linearise(&area, [5.125, 4.0], theta, 0.1).unwrap().unwrap();
        // One node above the corridor, heading +y, pulled 1 m along x by a prior in world axes (free
        // in y): the wall prior must bring it down to the corridor (y) and leave x to the pull.
        let mut g = PoseGraph::new();
        g.add_vertex(0, Pose2::new(5.125, 4.0, theta)).unwrap();
        let loose = Information::from_variances([1.0, 1e4, 1.0]).unwrap();
        let pull = g.add_group("pull", EdgeKind::Prior).unwrap();
        (g.add_edge_in(pull, None, 0, Pose2::new(6.125, 4.0, 0.0), loose)).unwrap();
        let wall = g.add_group("wall", EdgeKind::Prior).unwrap();
        let z = Pose2::new(w.target[0], w.target[1], w.heading);
        g.add_edge_in(wall, None, 0, z, w.information).unwrap();
        let p = solve(&g, &RustBackend, &SolverOptions::default())
            .unwrap()
            .poses[0];
        assert!((p.y - 1.875).abs() < 1e-3, "held across the wall: {p:?}");
        assert!((p.x - 6.125).abs() < 1e-3, "free along it: {p:?}");
    }
}
