//! The walkable-area residual: a node's distance to the walkable area, zero inside,
//!
//! ```text
//!   r(p) = d_W(p) / sigma,   d_W(p) = min_{q in W} |p - q|,
//! ```
//!
//! linearised at the node's position as a prior. With `q` the nearest walkable point and
//! `n = (p - q) / |p - q|`, the Gauss–Newton model of `r` is `n . (p' - q) / sigma`: a prior at `q`
//! with information `n n^T / sigma^2`, stiff across the wall and free along it. Solving with these
//! priors, relinearising and solving again is Gauss–Newton on `r` with the rest of the graph solved
//! at each step; its fixed points are the stationary points of the objective with `r` in it. A node
//! inside contributes nothing (the hinge), so the active nodes are recomputed at every round.
use super::WalkableArea;
use rfslam_graph::noise::{Information, InformationError};

/// Information along a wall, and on the heading: about a kilometre's standard deviation, so the
/// prior's matrix stays positive definite while holding nothing but the distance.
const FREE: f64 = 1e-6;

/// The residual linearised at a node outside the area.
#[derive(Clone, Copy, Debug)]
pub struct WallPrior {
    /// The nearest walkable point `q`: the prior's position.
    pub target: [f64; 2],
    /// `n`, the unit normal from the area towards the node.
    pub normal: [f64; 2],
    /// `n n^T / sigma^2`, and next to nothing along the wall and on the heading.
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

/// The residual linearised at `p`, when `p` is outside the area (`None` inside, or with no walkable
/// cell).
pub fn linearise(
    area: &WalkableArea,
    p: [f64; 2],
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
    let m = nalgebra::Matrix3::new(
        w * nx * nx + FREE,
        w * nx * ny,
        0.0,
        w * nx * ny,
        w * ny * ny + FREE,
        0.0,
        0.0,
        0.0,
        FREE,
    );
    Some(Information::new(m).map(|information| WallPrior {
        target: q,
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
        assert!(linearise(&area, [5.0, 1.0], 0.1).is_none());
        let w = linearise(&area, [5.1, 4.0], 0.1).unwrap().unwrap();
        let (q, info) = (w.target, w.information);
        assert!(w.holds([5.0, 1.9]) && !w.holds([5.0, 1.8]));
        // Off the raster (its margin ends 0.75 m past the outline) it still finds the corridor.
        let far = linearise(&area, [-30.0, 1.0], 0.1).unwrap().unwrap();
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
}
