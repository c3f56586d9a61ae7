//! Turning detection: at pose `t`, the circular means of the headings over the half windows before and
//! after it (`w / 2` poses each, the paper's window `w`); a turn when they differ by more than the
//! threshold (`pi / 3`). A turn spans several consecutive poses: each run of detections keeps its pose of
//! largest change, and runs closer than `w / 4` poses with the same sense merge, so one turn is reported
//! once.
use rfslam_graph::variables::circular_mean;
use serde::{Deserialize, Serialize};

/// The turn detector's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TurnDetector {
    /// Window in poses (paper: 40).
    pub window: usize,
    /// Heading change that makes a turn, radians (paper: pi / 3).
    pub threshold: f64,
}

impl Default for TurnDetector {
    fn default() -> Self {
        TurnDetector {
            window: 40,
            threshold: std::f64::consts::FRAC_PI_3,
        }
    }
}

/// A detected turn at a pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Turn {
    /// Index of the pose at the turn's centre.
    pub index: usize,
    /// Signed heading change across the window, radians (positive: left).
    pub change: f64,
}

impl TurnDetector {
    /// The signed heading change at every pose (`None` where a half window has too few poses).
    pub fn changes(&self, headings: &[f64]) -> Vec<Option<f64>> {
        let half = (self.window / 2).max(1);
        let min_side = (self.window / 8).max(2);
        (0..headings.len())
            .map(|t| {
                let lo = t.saturating_sub(half);
                let hi = (t + half + 1).min(headings.len());
                if t + 1 - lo < min_side || hi - t < min_side {
                    return None;
                }
                let before = circular_mean(headings[lo..=t].iter().copied())?;
                let after = circular_mean(headings[t..hi].iter().copied())?;
                Some(rfslam_graph::variables::wrap_angle(after - before))
            })
            .collect()
    }

    /// The turns of a sequence of headings (one per pose).
    pub fn detect(&self, headings: &[f64]) -> Vec<Turn> {
        let changes = self.changes(headings);
        let mut turns: Vec<Turn> = Vec::new();
        let mut t = 0;
        while t < changes.len() {
            if !changes[t].is_some_and(|c| c.abs() > self.threshold) {
                t += 1;
                continue;
            }
            let mut best = Turn {
                index: t,
                change: changes[t].unwrap_or(0.0),
            };
            while t < changes.len() && changes[t].is_some_and(|c| c.abs() > self.threshold) {
                let c = changes[t].unwrap_or(0.0);
                if c.abs() > best.change.abs() {
                    best = Turn {
                        index: t,
                        change: c,
                    };
                }
                t += 1;
            }
            match turns.last_mut() {
                Some(prev)
                    if best.index - prev.index < (self.window / 4).max(1)
                        && prev.change.signum() == best.change.signum() =>
                {
                    if best.change.abs() > prev.change.abs() {
                        *prev = best;
                    }
                }
                _ => turns.push(best),
            }
        }
        turns
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    use rfslam_graph::variables::Pose2;
    use std::f64::consts::FRAC_PI_2;

    /// A walk of straight legs `(length m, turn rad before the leg)`, one pose per metre, with heading
    /// noise; returns the poses and the indices where the turns happen.
    pub(crate) fn legs(legs: &[(usize, f64)], noise: f64, seed: u64) -> (Vec<Pose2>, Vec<usize>) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let n = Normal::new(0.0, noise.max(1e-12)).unwrap();
        let mut poses = vec![Pose2::IDENTITY];
        let mut heading = 0.0;
        let mut turns = Vec::new();
        for (k, &(len, turn)) in legs.iter().enumerate() {
            if k > 0 {
                turns.push(poses.len() - 1);
            }
            heading += turn;
            for _ in 0..len {
                let last = *poses.last().unwrap();
                poses.push(Pose2::new(
                    last.x + heading.cos(),
                    last.y + heading.sin(),
                    heading + n.sample(&mut rng),
                ));
            }
        }
        (poses, turns)
    }

    fn check(legs_spec: &[(usize, f64)], seed: u64) {
        let (poses, truth) = legs(legs_spec, 0.15, seed);
        let h: Vec<f64> = poses.iter().map(|p| p.theta).collect();
        let found = TurnDetector::default().detect(&h);
        assert_eq!(
            found.len(),
            truth.len(),
            "{legs_spec:?}: {found:?} vs {truth:?}"
        );
        for (f, t) in found.iter().zip(&truth) {
            assert!(
                f.index.abs_diff(*t) <= 2,
                "turn at {} found at {}",
                t,
                f.index
            );
        }
    }

    #[test]
    fn finds_the_turns_of_l_u_and_square_walks() {
        check(&[(40, 0.0), (40, FRAC_PI_2)], 1);
        check(&[(40, 0.0), (30, FRAC_PI_2), (40, FRAC_PI_2)], 2);
        check(
            &[
                (35, 0.0),
                (35, -FRAC_PI_2),
                (35, -FRAC_PI_2),
                (35, -FRAC_PI_2),
                (35, -FRAC_PI_2),
            ],
            3,
        );
    }

    #[test]
    fn no_turns_on_straight_noisy_walks() {
        for seed in 0..5 {
            let (poses, _) = legs(&[(200, 0.3)], 0.3, seed);
            let h: Vec<f64> = poses.iter().map(|p| p.theta).collect();
            assert!(TurnDetector::default().detect(&h).is_empty(), "seed {seed}");
        }
    }
}
