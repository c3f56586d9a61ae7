//! Solving with one odometry scale per track estimated with the poses. A step counter's fixed step
//! length or a VIO tracker's scale error stretches a whole track by one factor; the relative-pose graph
//! can bend a track but not stretch it without paying on every odometry edge, so the error stays. Each
//! track's odometry translations are multiplied by its scale `s`, with a Gaussian prior
//! `(s - 1)^2 / sigma^2` on it (chi2 units, as the edges). The joint minimum over poses and scales is
//! found by alternation: solve the poses with the scales fixed (any backend), then each scale in closed
//! form with the poses fixed (the objective is quadratic in `s`). Plain alternation creeps (tens of
//! rounds), so each next scale is Anderson's extrapolation from the last rounds' updates; it stops when
//! an update would move no scale by more than the tolerance. A last solve of the rescaled graph from its
//! given poses makes the returned summary a plain solve.
use super::{require_positive, solve, Backend, InitialGuess, Solution, SolverOptions};
use crate::error::{Error, Result};
use crate::graph::{EdgeKind, PoseGraph};
use crate::variables::{wrap_angle, Pose2};
use nalgebra::{DMatrix, DVector, Vector3};
use serde::{Deserialize, Serialize};
use std::ops::Range;

/// How track scales are estimated.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScaleOptions {
    /// Standard deviation of the scale prior around 1 (e.g. 0.05: step lengths or VIO scale good to
    /// about 5 %).
    pub sigma: f64,
    /// Alternation rounds at most (each one pose solve and one scale update).
    pub max_rounds: usize,
    /// Stop when a round's closed-form update would move no scale by more than this.
    pub tolerance: f64,
    /// Hold the mean scale at 1 and estimate only the tracks' ratios. Right when nothing measures
    /// absolute positions: zero-transform loops from a common start are met as well by all tracks
    /// shrunk together, and loop noise then shrinks them.
    pub mean_fixed: bool,
}

impl Default for ScaleOptions {
    fn default() -> Self {
        ScaleOptions {
            sigma: 0.05,
            max_rounds: 50,
            tolerance: 1e-5,
            mean_fixed: true,
        }
    }
}

/// What the estimation found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScaleReport {
    /// Each track's scale, in the order the tracks were given.
    pub scales: Vec<f64>,
    /// Pose solves alternated with scale updates (the final solve of the rescaled graph not counted).
    pub rounds: usize,
    /// Whether the last round's update moved no scale by more than the tolerance.
    pub converged: bool,
    /// The largest change of a scale in the last round's update.
    pub last_change: f64,
}

impl ScaleReport {
    /// One line for a terminal: every track's scale when there are few, else their range and median.
    pub fn summary_line(&self, users: &[&str]) -> String {
        let state = if self.converged {
            "converged"
        } else {
            "not converged"
        };
        let mut s = format!("odometry scales ({} rounds, {state}): ", self.rounds);
        if self.scales.len() <= 8 {
            let each: Vec<String> = users
                .iter()
                .zip(&self.scales)
                .map(|(u, v)| format!("{u} {v:.4}"))
                .collect();
            s += &each.join(", ");
        } else {
            let mut v = self.scales.clone();
            v.sort_by(f64::total_cmp);
            s += &format!(
                "{} tracks, min {:.4}, median {:.4}, max {:.4}",
                v.len(),
                v[0],
                v[v.len() / 2],
                v[v.len() - 1]
            );
        }
        s
    }
}

/// Solves `graph` with one scale per track. `tracks[k]` is the range of edge indices holding track
/// `k`'s odometry edges. Returns the solution, the graph with its odometry rescaled (its poses the given
/// ones) and the report.
pub fn solve_estimating_scales(
    graph: &PoseGraph,
    tracks: &[Range<usize>],
    backend: &dyn Backend,
    options: &SolverOptions,
    sopts: &ScaleOptions,
) -> Result<(Solution, PoseGraph, ScaleReport)> {
    require_positive("odometry scale sigma", sopts.sigma)?;
    require_positive("odometry scale tolerance", sopts.tolerance)?;
    for (k, r) in tracks.iter().enumerate() {
        let bad = graph.edges().get(r.clone()).is_none_or(|es| {
            es.iter()
                .any(|e| e.kind != EdgeKind::Odometry || e.from.is_none())
        });
        if bad {
            return Err(Error::Invalid(format!(
                "track {k}: edges {r:?} are not all odometry edges of the graph"
            )));
        }
    }
    // Each round's closed-form update G(s) is a fixed-point map whose fixed point is the joint minimum;
    // plain iteration s <- G(s) creeps along the coupling of scales and poses (tens of rounds), so the
    // next iterate is Anderson's extrapolation from the last few rounds.
    let mut scales = vec![1.0; tracks.len()];
    let mut history: Vec<(DVector<f64>, DVector<f64>)> = Vec::new();
    let mut solution = solve(graph, backend, options)?;
    // A warm start is already better than any initial guess.
    let warm_options = SolverOptions {
        init: InitialGuess::Odometry,
        ..options.clone()
    };
    let mut rounds = 1;
    let last_change = loop {
        let best: Vec<(f64, f64)> = tracks
            .iter()
            .map(|r| best_scale(graph, r.clone(), &solution.poses, sopts.sigma))
            .collect();
        let shift = if sopts.mean_fixed {
            // The constrained minimum of sum den_k (s_k - best_k)^2 with mean s_k = 1.
            let excess: f64 = best.iter().map(|(s, _)| s - 1.0).sum();
            let spread: f64 = best.iter().map(|(_, den)| 1.0 / den).sum();
            excess / spread
        } else {
            0.0
        };
        let update: Vec<f64> = best.iter().map(|(b, den)| b - shift / den).collect();
        if let Some((k, v)) = update
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v > 0.0))
        {
            return Err(Error::Solve {
                backend: backend.name(),
                message: format!(
                    "odometry scale of track {k} went to {v}: its loops contradict its odometry (a tighter motion.scale_sigma keeps scales near 1)"
                ),
            });
        }
        let change = update
            .iter()
            .zip(&scales)
            .map(|(u, s)| (u - s).abs())
            .fold(0.0, f64::max);
        if change <= sopts.tolerance || rounds >= sopts.max_rounds {
            scales = update;
            break change;
        }
        history.push((
            DVector::from_vec(scales.clone()),
            DVector::from_vec(update.clone()),
        ));
        if history.len() > ANDERSON_DEPTH + 1 {
            history.remove(0);
        }
        scales = anderson(&history)
            .filter(|next| next.iter().all(|v| v.is_finite() && *v > 0.0))
            .unwrap_or(update);
        // Warm start: the next round begins where this one ended.
        let mut warm = rescaled(graph, tracks, &scales);
        warm.set_poses(&solution.poses);
        solution = solve(&warm, backend, &warm_options)?;
        rounds += 1;
    };
    let current = rescaled(graph, tracks, &scales);
    // The returned summary is a plain solve of the rescaled graph from its given poses.
    let solution = solve(&current, backend, options)?;
    let report = ScaleReport {
        converged: last_change <= sopts.tolerance,
        scales,
        rounds,
        last_change,
    };
    Ok((solution, current, report))
}

/// The scale minimising the track's odometry chi2 at `poses` plus the prior, in closed form: with
/// `e(s) = e0 - s g` (only the translation depends on `s`), `s = (sum g'W e0 + 1/sigma^2) /
/// (sum g'W g + 1/sigma^2)`.
/// Also returns the curvature `den` (the objective is `den (s - best)^2` plus a constant).
fn best_scale(graph: &PoseGraph, edges: Range<usize>, poses: &[Pose2], sigma: f64) -> (f64, f64) {
    let prior = 1.0 / (sigma * sigma);
    let (mut num, mut den) = (prior, prior);
    for e in &graph.edges()[edges] {
        let (xi, xj, z) = (
            &poses[e.from.expect("odometry edge")],
            &poses[e.to],
            &e.measurement,
        );
        let (si, ci) = xi.theta.sin_cos();
        let (sz, cz) = z.theta.sin_cos();
        let (dx, dy) = (xj.x - xi.x, xj.y - xi.y);
        let (ax, ay) = (ci * dx + si * dy, -si * dx + ci * dy);
        let rot = |x: f64, y: f64| (cz * x + sz * y, -sz * x + cz * y);
        let (a0, a1) = rot(ax, ay);
        let (b0, b1) = rot(z.x, z.y);
        let e0 = Vector3::new(a0, a1, wrap_angle(xj.theta - xi.theta - z.theta));
        let g = Vector3::new(b0, b1, 0.0);
        let w = e.information.matrix();
        num += g.dot(&(w * e0));
        den += g.dot(&(w * g));
    }
    (num / den, den)
}

/// Rounds of history Anderson's extrapolation uses.
const ANDERSON_DEPTH: usize = 3;

/// Anderson's extrapolation (type II) from iterates `s_i` and their updates `g_i = G(s_i)`: the affine
/// combination of the updates whose residuals `g_i - s_i` combine smallest. `None` with one round.
fn anderson(history: &[(DVector<f64>, DVector<f64>)]) -> Option<Vec<f64>> {
    let n = history.len();
    if n < 2 {
        return None;
    }
    let residual = |i: usize| &history[i].1 - &history[i].0;
    let dim = history[0].0.len();
    let mut df = DMatrix::zeros(dim, n - 1);
    let mut dg = DMatrix::zeros(dim, n - 1);
    for i in 0..n - 1 {
        df.set_column(i, &(residual(i + 1) - residual(i)));
        dg.set_column(i, &(&history[i + 1].1 - &history[i].1));
    }
    let gamma = df.svd(true, true).solve(&residual(n - 1), 1e-12).ok()?;
    let next = &history[n - 1].1 - dg * gamma;
    Some(next.iter().copied().collect())
}

/// `graph` with each track's odometry translations multiplied by its scale.
fn rescaled(graph: &PoseGraph, tracks: &[Range<usize>], scales: &[f64]) -> PoseGraph {
    let mut g = graph.clone();
    for (r, &s) in tracks.iter().zip(scales) {
        for k in r.clone() {
            let z = graph.edges()[k].measurement;
            g.set_measurement(k, Pose2::new(z.x * s, z.y * s, z.theta));
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optimizers::RustBackend;
    use crate::synth::stretched_tracks;

    fn weak_prior(mean_fixed: bool) -> ScaleOptions {
        ScaleOptions {
            sigma: 1.0,
            mean_fixed,
            tolerance: 1e-7,
            max_rounds: 200,
        }
    }

    /// Track B's odometry is 10 % long; with A anchored, A keeps scale 1 and B gets 1 / 1.1, and the
    /// rescaled graph then fits the loops exactly.
    #[test]
    fn recovers_a_stretched_track() {
        let (g, tracks) = stretched_tracks([1.0, 1.1], true);
        let options = SolverOptions::default();
        let (sol, rescaled, report) =
            solve_estimating_scales(&g, &tracks, &RustBackend, &options, &weak_prior(false))
                .unwrap();
        assert!(report.converged, "{report:?}");
        assert!((report.scales[0] - 1.0).abs() < 2e-3, "{report:?}");
        assert!((report.scales[1] - 1.0 / 1.1).abs() < 2e-3, "{report:?}");
        assert!(sol.summary.final_chi2 < 1e-2, "{}", sol.summary.final_chi2);
        let z = rescaled.edges()[tracks[1].start].measurement;
        assert!((z.x - 1.1 * report.scales[1]).abs() < 1e-12);
        // Without the scales the graph cannot fit: the stretch stays in the residuals.
        let plain = solve(&g, &RustBackend, &options).unwrap();
        assert!(plain.summary.final_chi2 > 100.0 * sol.summary.final_chi2);
        // Deterministic, bit for bit.
        let (_, _, again) =
            solve_estimating_scales(&g, &tracks, &RustBackend, &options, &weak_prior(false))
                .unwrap();
        assert_eq!(again, report);
    }

    /// From a common start nothing measures the common scale: the ratio is found, the mean held at 1.
    #[test]
    fn common_start_estimates_the_ratio_only() {
        let (g, tracks) = stretched_tracks([1.0, 1.1], false);
        let (_, _, report) = solve_estimating_scales(
            &g,
            &tracks,
            &RustBackend,
            &SolverOptions::default(),
            &weak_prior(true),
        )
        .unwrap();
        let [a, b] = [report.scales[0], report.scales[1]];
        assert!((b / a - 1.0 / 1.1).abs() < 2e-3, "{report:?}");
        assert!(((a + b) / 2.0 - 1.0).abs() < 1e-9, "{report:?}");
    }

    /// A tight prior keeps the scales near 1.
    #[test]
    fn the_prior_holds_scales_near_one() {
        let (g, tracks) = stretched_tracks([1.0, 1.1], true);
        let tight = ScaleOptions {
            sigma: 1e-4,
            mean_fixed: false,
            ..Default::default()
        };
        let (_, _, report) =
            solve_estimating_scales(&g, &tracks, &RustBackend, &SolverOptions::default(), &tight)
                .unwrap();
        assert!(
            report.scales.iter().all(|s| (s - 1.0).abs() < 1e-3),
            "{report:?}"
        );
    }

    /// On a slowly contracting linear map (rate 0.97) Anderson's extrapolation reaches the fixed point
    /// in a few rounds, where plain iteration needs hundreds.
    #[test]
    fn anderson_reaches_a_linear_fixed_point_quickly() {
        let map = |s: &DVector<f64>| {
            DVector::from_vec(vec![
                0.95 * s[0] + 0.02 * s[1] + 0.03,
                0.01 * s[0] + 0.96 * s[1] + 0.05,
            ])
        };
        let fixed = {
            // (I - A) x = c
            let a = DMatrix::from_row_slice(2, 2, &[0.05, -0.02, -0.01, 0.04]);
            a.lu().solve(&DVector::from_vec(vec![0.03, 0.05])).unwrap()
        };
        let mut s = DVector::from_vec(vec![1.0, 1.0]);
        let mut history = Vec::new();
        let mut rounds = 0;
        while (map(&s) - &s).amax() > 1e-10 {
            let g = map(&s);
            history.push((s.clone(), g.clone()));
            if history.len() > ANDERSON_DEPTH + 1 {
                history.remove(0);
            }
            s = DVector::from_vec(
                anderson(&history).unwrap_or_else(|| g.iter().copied().collect()),
            );
            rounds += 1;
            assert!(rounds < 10, "not converged: {s:?}");
        }
        assert!((s - fixed).amax() < 1e-8);
    }

    #[test]
    fn rejects_bad_input() {
        let (g, tracks) = stretched_tracks([1.0, 1.0], true);
        let o = SolverOptions::default();
        let bad_sigma = ScaleOptions {
            sigma: f64::NAN,
            ..Default::default()
        };
        assert!(solve_estimating_scales(&g, &tracks, &RustBackend, &o, &bad_sigma).is_err());
        // A range reaching past the odometry (into the loops) is refused.
        let wrong = vec![tracks[0].clone(), tracks[1].start..tracks[1].end + 1];
        let err = solve_estimating_scales(&g, &wrong, &RustBackend, &o, &ScaleOptions::default())
            .unwrap_err()
            .to_string();
        assert!(err.contains("not all odometry edges"), "{err}");
    }
}
