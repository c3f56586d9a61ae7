//! Graduated non-convexity (Yang, Antonante, Tzoumas, Carlone, "Graduated Non-Convexity for Robust
//! Spatial Perception", RA-L 2020): the weights of its Black–Rangarajan duality and its schedule of the
//! control parameter `mu`. Each round solves the graph with every GNC edge's information scaled by its
//! weight, then recomputes the weights from the new residuals `s = e^T Omega e` and moves `mu` towards
//! the loss itself. [`crate::optimizers::solve`] runs the rounds above any backend.
use serde::Serialize;

/// The default threshold `c2` on `s = e^T Omega e`: far above every true loop of the shared graphs at
/// their optimum (at most 2.3, CSAIL) and below Vertigo's false loops (thousands). At 11.345, the
/// chi-square 99 % quantile for 3 degrees of freedom, CSAIL without false loops loses a true loop
/// that its first (DCS) round rejected (docs/SOLVER.md).
pub const DEFAULT_THRESHOLD: f64 = 30.0;

/// `mu` is multiplied (TLS) or divided (GM) by this each round (the paper's 1.4).
pub const MU_FACTOR: f64 = 1.4;

/// The schedule starts no more convex than this: its first round is a robust (DCS) solve, not least
/// squares, and from the paper's `mu` (about `c2 / 2 s_max`, 5e-4 with 1000 random false loops on
/// M3500) the nearly convex first rounds let the false loops drag that solve 27 m off.
pub const WARM_START_MU_TLS: f64 = 1.0;
/// GM's counterpart of [`WARM_START_MU_TLS`].
pub const WARM_START_MU_GM: f64 = 4.0;

/// Rounds at most; the schedule usually ends far sooner (the summary counts them).
pub const MAX_ROUNDS: usize = 200;

/// A round's weights below this scale the information by it instead (a weight of 0 would make the
/// information singular): the edge then contributes less than 1e-9 of its chi2.
pub const MIN_WEIGHT: f64 = 1e-9;

/// Which GNC loss.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum GncKind {
    /// Truncated least squares, `rho(s) = min(s, c2)`.
    Tls,
    /// Geman–McClure, `rho(s) = c2 s / (c2 + s)`.
    Gm,
}

/// The schedule's state: `mu` and whether it has reached the loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Schedule {
    /// Which loss.
    pub kind: GncKind,
    /// The control parameter.
    pub mu: f64,
}

impl Schedule {
    /// The first `mu` from the largest residual `s_max` of the least-squares solve (all weights 1):
    /// TLS `c2 / (2 s_max - c2)`, GM `2 s_max / c2`. `None` when every residual is already within
    /// the threshold (the least-squares solve is the answer).
    pub fn start(kind: GncKind, c2: f64, s_max: f64) -> Option<Schedule> {
        if s_max <= c2 {
            return None;
        }
        let mu = match kind {
            GncKind::Tls => (c2 / (2.0 * s_max - c2)).max(WARM_START_MU_TLS),
            GncKind::Gm => (2.0 * s_max / c2).min(WARM_START_MU_GM),
        };
        Some(Schedule { kind, mu })
    }

    /// The next round's `mu`.
    pub fn advance(&mut self) {
        match self.kind {
            GncKind::Tls => self.mu *= MU_FACTOR,
            GncKind::Gm => self.mu = (self.mu / MU_FACTOR).max(1.0),
        }
    }

    /// Whether `mu` has reached the loss (GM: `mu = 1`; TLS never does, it stops when the weights are
    /// all 0 or 1).
    pub fn at_loss(&self) -> bool {
        self.kind == GncKind::Gm && self.mu <= 1.0
    }

    /// The weight of an edge with residual `s` and threshold `c2` at this `mu`.
    pub fn weight(&self, s: f64, c2: f64) -> f64 {
        let mu = self.mu;
        match self.kind {
            // TLS: 1 below mu / (mu + 1) c2, 0 above (mu + 1) / mu c2, between them
            // w = sqrt(c2 mu (mu + 1) / s) - mu.
            GncKind::Tls => {
                if s <= mu / (mu + 1.0) * c2 {
                    1.0
                } else if s >= (mu + 1.0) / mu * c2 {
                    0.0
                } else {
                    ((c2 * mu * (mu + 1.0) / s).sqrt() - mu).clamp(0.0, 1.0)
                }
            }
            // GM: w = (mu c2 / (s + mu c2))^2.
            GncKind::Gm => {
                let m = mu * c2;
                (m / (s + m)).powi(2)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tls_weights_are_continuous_and_binary_in_the_limit() {
        let s = Schedule {
            kind: GncKind::Tls,
            mu: 2.0,
        };
        let c2 = 9.0;
        assert_eq!(s.weight(5.9, c2), 1.0);
        assert_eq!(s.weight(13.6, c2), 0.0);
        // Continuous at both ends of the middle band.
        assert!((s.weight(6.0 + 1e-9, c2) - 1.0).abs() < 1e-6);
        assert!(s.weight(13.5 - 1e-9, c2).abs() < 1e-6);
        let big = Schedule {
            kind: GncKind::Tls,
            mu: 1e6,
        };
        assert_eq!(big.weight(8.99, c2), 1.0);
        assert_eq!(big.weight(9.01, c2), 0.0);
    }

    #[test]
    fn schedules_start_from_the_largest_residual() {
        assert_eq!(Schedule::start(GncKind::Tls, 9.0, 5.0), None);
        // The paper's mu (9 / 1809 here), raised to the warm start's.
        let t = Schedule::start(GncKind::Tls, 9.0, 909.0).unwrap();
        assert_eq!(t.mu, WARM_START_MU_TLS);
        let t = Schedule::start(GncKind::Tls, 9.0, 9.5).unwrap();
        assert!((t.mu - 9.0 / 10.0).abs() < 1e-15 || t.mu == WARM_START_MU_TLS);
        let mut g = Schedule::start(GncKind::Gm, 9.0, 90.0).unwrap();
        assert_eq!(g.mu, WARM_START_MU_GM);
        assert_eq!(Schedule::start(GncKind::Gm, 9.0, 13.5).unwrap().mu, 3.0);
        for _ in 0..20 {
            g.advance();
        }
        assert!(g.at_loss());
        assert_eq!(g.weight(9.0, 9.0), 0.25);
    }
}
