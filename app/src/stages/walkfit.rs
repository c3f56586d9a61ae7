//! What the walk fits share (the refit after the solve, the walk chains and localisation on a map): a
//! walk moved whole, a node tied to a place, and the kernel by which a fingerprint match supports a
//! position.
use rfslam_graph::variables::Pose2;
use serde::Serialize;

/// How one walk was moved: rotated by `rotation` and scaled by `scale` about its first node, then moved
/// by `translation`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct WalkMove {
    /// The rotation about the walk's first node, rad.
    pub rotation: f64,
    /// The scale about the walk's first node (1 keeps its length).
    pub scale: f64,
    /// The shift applied after the rotation and scaling, [x, y] m.
    pub translation: [f64; 2],
}

impl WalkMove {
    /// The move that leaves a walk where it is.
    pub const IDENTITY: WalkMove = WalkMove {
        rotation: 0.0,
        scale: 1.0,
        translation: [0.0, 0.0],
    };

    /// The pose `p` moved: rotated and scaled about `pivot` (the walk's first node), then translated.
    pub fn apply(&self, pivot: [f64; 2], p: &Pose2) -> Pose2 {
        let (s, c) = self.rotation.sin_cos();
        let (x, y) = (p.x - pivot[0], p.y - pivot[1]);
        Pose2::new(
            pivot[0] + self.translation[0] + self.scale * (c * x - s * y),
            pivot[1] + self.translation[1] + self.scale * (s * x + c * y),
            p.theta + self.rotation,
        )
    }

    /// The move `fraction` of the way from the identity.
    pub fn part(&self, fraction: f64) -> WalkMove {
        WalkMove {
            rotation: fraction * self.rotation,
            scale: 1.0 + fraction * (self.scale - 1.0),
            translation: [
                fraction * self.translation[0],
                fraction * self.translation[1],
            ],
        }
    }
}

/// A node of a walk held near a place of another walk by a Gaussian (a chain link, `crate::stages::chain`):
/// node `node` of the refitted walk, node `other_node` of walk `other`, standard deviation `sigma`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tie {
    /// The index of the refitted walk's node that is held.
    pub node: usize,
    /// The index of the other walk.
    pub other: usize,
    /// The index of the node of walk `other` it is held near.
    pub other_node: usize,
    /// The tie's position standard deviation, m.
    pub sigma: f64,
}

/// A node with no support costs `ln(SUPPORT_FLOOR)` in a fit: the bound that keeps a few wrong matches
/// from pulling a walk; below it a node gets no prior.
pub const SUPPORT_FLOOR: f64 = 1e-3;

/// How much a match supports a position: a fingerprint of similarity `s` at squared distance `d2`
/// counts `s^similarity_power * exp(-d2 / (2 sigma^2))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernel {
    /// The spatial kernel's standard deviation, m.
    pub sigma: f64,
    /// The exponent on the similarity (0 counts every match alike).
    pub similarity_power: f64,
    /// Convolve the spatial kernel with each map position's covariance, when the map has them.
    pub map_uncertainty: bool,
}

impl Kernel {
    /// The support of a match of similarity `s` at squared distance `d2` (m^2): the similarity's part
    /// times the distance's.
    pub fn weight(&self, s: f64, d2: f64) -> f64 {
        self.similarity_weight(s) * self.spatial(d2)
    }

    /// The kernel convolved with a position's uncertainty `c = [xx, xy, yy]` taken isotropic
    /// (`v = (xx + yy) / 2`): `sigma^2 / (sigma^2 + v) * exp(-d2 / (2 (sigma^2 + v)))`, an uncertain
    /// place supporting a wider area, less; [`Kernel::spatial`] where `c` is zero.
    pub fn spatial_uncertain(&self, d2: f64, c: [f64; 3]) -> f64 {
        let s2 = self.sigma * self.sigma;
        let t = s2 + 0.5 * (c[0] + c[2]);
        s2 / t * (-d2 / (2.0 * t)).exp()
    }

    /// The similarity's part, `s^similarity_power`: the same for a match wherever the walk is moved, so
    /// the fits compute it once per match.
    pub fn similarity_weight(&self, s: f64) -> f64 {
        s.max(0.0).powf(self.similarity_power)
    }

    /// The distance's part, `exp(-d2 / (2 sigma^2))`.
    pub fn spatial(&self, d2: f64) -> f64 {
        (-d2 / (2.0 * self.sigma * self.sigma)).exp()
    }
}
