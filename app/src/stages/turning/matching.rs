//! Turning matching: the segments of `w` poses around two candidate poses, each expressed relative to
//! its centre pose (the paper's `C-bar`), interpolated every `spacing` metres along the path and aligned
//! with ICP. The fitness (mean squared correspondence distance) below `theta_f` makes a turning loop.
//! ICP starts from four initial rotations (0, +-90, 180 degrees) so a turn walked in another direction
//! still aligns; the best fitness wins.
use super::icp::{Icp, IcpResult};
use rayon::prelude::*;
use rfslam_graph::variables::Pose2;
use serde::{Deserialize, Serialize};

/// A pose of a track: `(track index, pose index)`.
pub type TrackPose = (usize, usize);

/// Initial rotations tried by ICP.
pub const START_ROTATIONS: [f64; 4] = [
    0.0,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::PI,
    -std::f64::consts::FRAC_PI_2,
];

/// The turn matcher's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TurnMatcher {
    /// Window in poses (paper: 40, the same `w` as detection).
    pub window: usize,
    /// Fitness below this is a match, m^2 (paper: 0.5).
    pub fitness_threshold: f64,
    /// Interpolation step along the segment, metres.
    pub spacing: f64,
    /// How the segments are aligned.
    pub icp: Icp,
}

impl Default for TurnMatcher {
    fn default() -> Self {
        TurnMatcher {
            window: 40,
            fitness_threshold: 0.5,
            spacing: 0.2,
            icp: Icp::default(),
        }
    }
}

/// The comparison of two turn candidates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TurnMatch {
    /// The best alignment over the initial rotations.
    pub icp: IcpResult,
    /// Whether its fitness is below `fitness_threshold`: a turning loop.
    pub is_match: bool,
}

impl TurnMatcher {
    /// The segment around `centre`, relative to the centre pose, interpolated every `spacing` metres.
    pub fn segment(&self, poses: &[Pose2], centre: usize) -> Vec<[f64; 2]> {
        self.segment_at(poses, centre, self.spacing)
    }

    fn segment_at(&self, poses: &[Pose2], centre: usize, spacing: f64) -> Vec<[f64; 2]> {
        let half = self.window / 2;
        let lo = centre.saturating_sub(half);
        let hi = (centre + half + 1).min(poses.len());
        let c = poses[centre];
        let rel: Vec<[f64; 2]> = poses[lo..hi]
            .iter()
            .map(|p| {
                let r = c.between(p);
                [r.x, r.y]
            })
            .collect();
        densify(&rel, spacing)
    }

    /// Compares the turn at `a[i]` with the turn at `b[j]` (`b`'s segment is aligned onto `a`'s).
    pub fn compare(&self, a: &[Pose2], i: usize, b: &[Pose2], j: usize) -> Option<TurnMatch> {
        // The target four times denser than the source: point-to-point ICP on equally sampled lines
        // stalls up to half a spacing off; a finer target bounds that by an eighth.
        let target = self.segment_at(a, i, self.spacing / 4.0);
        let source = self.segment(b, j);
        let best = self
            .icp
            .align_multi_start(&source, &target, &START_ROTATIONS)?;
        Some(TurnMatch {
            icp: best,
            is_match: best.fitness < self.fitness_threshold,
        })
    }

    /// Compares many candidate pairs `((track a, pose i), (track b, pose j))` in parallel.
    pub fn compare_all(
        &self,
        tracks: &[Vec<Pose2>],
        pairs: &[(TrackPose, TrackPose)],
    ) -> Vec<Option<TurnMatch>> {
        pairs
            .par_iter()
            .map(|&((ta, i), (tb, j))| self.compare(&tracks[ta], i, &tracks[tb], j))
            .collect()
    }
}

/// Points every `spacing` metres along a polyline, ends included.
pub fn densify(poly: &[[f64; 2]], spacing: f64) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let Some(first) = poly.first() else {
        return out;
    };
    out.push(*first);
    let mut carry = 0.0;
    for w in poly.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let mut s = spacing - carry;
        while s <= len {
            let f = s / len;
            out.push([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]);
            s += spacing;
        }
        carry = (carry + len) % spacing;
    }
    let last = poly[poly.len() - 1];
    if out
        .last()
        .is_some_and(|p| (p[0] - last[0]).abs() + (p[1] - last[1]).abs() > 1e-9)
    {
        out.push(last);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::turning::detect::tests::legs;
    use std::f64::consts::FRAC_PI_2;

    /// Positions with noise, as a second walker's dead reckoning of the same place would have.
    fn l_turn(seed: u64, angle: f64) -> (Vec<Pose2>, usize) {
        let (mut poses, turns) = legs(&[(25, 0.0), (25, angle)], 0.05, seed);
        // Position noise: each pose jittered by ~0.15 m.
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed + 100);
        let n = Normal::new(0.0, 0.15).unwrap();
        for p in &mut poses {
            p.x += n.sample(&mut rng);
            p.y += n.sample(&mut rng);
        }
        (poses, turns[0])
    }

    #[test]
    fn densifies_at_the_spacing() {
        let d = densify(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]], 0.25);
        assert_eq!(d.len(), 9);
        assert_eq!(d[4], [1.0, 0.0]);
        assert_eq!(d[8], [1.0, 1.0]);
    }

    #[test]
    fn icp_recovers_known_rotations_and_translations() {
        let m = TurnMatcher::default();
        let (poses, turn) = l_turn(1, FRAC_PI_2);
        let target = m.segment_at(&poses, turn, m.spacing / 4.0);
        let sparse = m.segment(&poses, turn);
        for (k, t) in [
            Pose2::new(1.0, -0.5, 0.3),
            Pose2::new(-2.0, 1.5, -0.6),
            Pose2::new(0.5, 0.5, 1.2),
        ]
        .into_iter()
        .enumerate()
        {
            // Source = target moved by t^-1, so aligning it back needs t.
            let inv = t.inverse();
            let source: Vec<[f64; 2]> = sparse.iter().map(|p| inv.transform_point(*p)).collect();
            let r = m
                .icp
                .align_multi_start(&source, &target, &START_ROTATIONS)
                .unwrap();
            assert!(r.converged, "case {k}");
            let e = r.transform.between(&t);
            assert!(
                e.x.abs() < 0.08 && e.y.abs() < 0.08 && e.theta.abs() < 0.01,
                "case {k}: {:?} vs {t:?}",
                r.transform
            );
            assert!(r.fitness < 0.001, "{}", r.fitness);
        }
    }

    #[test]
    fn fitness_separates_matching_from_non_matching_turns() {
        let m = TurnMatcher::default();
        let (a, ia) = l_turn(1, FRAC_PI_2);
        let (b, ib) = l_turn(2, FRAC_PI_2);
        let same = m.compare(&a, ia, &b, ib).unwrap();
        assert!(same.is_match, "same turn: fitness {}", same.icp.fitness);
        for (seed, angle) in [(3, -FRAC_PI_2 * 0.0 + 0.0), (4, 2.4), (5, -2.4)] {
            let (c, ic) = l_turn(seed, angle);
            // A straight walk has no turn: use its middle pose.
            let ic = if angle == 0.0 { c.len() / 2 } else { ic };
            let other = m.compare(&a, ia, &c, ic).unwrap();
            assert!(
                !other.is_match,
                "90 deg turn vs {angle} rad: fitness {}",
                other.icp.fitness
            );
            assert!(other.icp.fitness > 2.0 * same.icp.fitness);
        }
    }
}
