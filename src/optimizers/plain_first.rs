//! [`SolverOptions::plain_first`]: under losses that reject (DCS, GNC), plain least squares first,
//! kept when no edge is an outlier by its own loss. Two tests, in order:
//!
//! 1. Edge by edge: at the plain optimum no lossy edge's weight is below [`REJECTED_BELOW`] (nor at
//!    its start: false loops bend LAGO, and then the plain solve is not run at all).
//! 2. Together: a plain solve spreads a false loop's error over the cycle it closes, so a loop can pass
//!    the first test and still bend the graph. The robust solve then runs as without the option; if it
//!    rejects edges, the plain optimum stands only when leaving them out lowers chi2 by no more than
//!    the chi-square quantile for their degrees of freedom (a likelihood-ratio test of those edges
//!    against the rest).
use super::complete::{complete, edge_weights, Completion, Found};
use super::initialization::InitSummary;
use super::{Backend, PlainFirst, Solution, SolverOptions, Termination, REJECTED_BELOW};
use crate::error::Result;
use crate::graph::PoseGraph;
use crate::residuals::Residual;
use crate::robust::RobustPolicy;
use std::time::Instant;

/// The chi-square quantile of test 2: a rejected set of true edges passes it 999 times in 1000.
const LEFT_OUT_QUANTILE_Z: f64 = 3.0902;

/// The three solves a graph's solve is made of, for [`solve_plain_first`]: `start` (the initial guess
/// under given options), `plain` (a backend solve, with the graph's analysis when `true`) and `robust`
/// (the robust solve as without the option: its solution, GNC's weights, its start).
pub(crate) struct Solves<S, L, R> {
    pub(crate) start: S,
    pub(crate) plain: L,
    pub(crate) robust: R,
}

/// A graph's solve under [`SolverOptions::plain_first`], completed: the plain solve first (test 1),
/// the robust solve, then test 2, and [`complete`] on what stands.
pub(crate) fn solve_plain_first<P, S, L, R>(
    (g, given, started): (&mut PoseGraph<P>, &[P], Instant),
    found: Found,
    backend: &dyn Backend,
    options: &SolverOptions,
    solves: Solves<S, L, R>,
) -> Result<Solution<P>>
where
    P: Residual,
    S: Fn(&PoseGraph<P>, &SolverOptions) -> Result<(Vec<P>, InitSummary)>,
    L: Fn(&PoseGraph<P>, &SolverOptions, bool) -> Result<Solution<P>>,
    R: FnOnce(&mut PoseGraph<P>) -> Result<(Solution<P>, Option<Vec<f64>>, InitSummary)>,
{
    let Solves {
        start,
        plain,
        robust,
    } = solves;
    let first = plain_first(g, options, &start, |g, o| plain(g, o, true));
    let (consistent, mut outcome, mut seconds) = match first {
        FirstPlain::Consistent { plain, seconds } => (Some(plain), PlainFirst::NotRun, seconds),
        FirstPlain::Robust { outcome, seconds } => (None, outcome, seconds),
    };
    let robust_started = Instant::now();
    let (mut sol, gnc_weights, init) = robust(g)?;
    if let Some(kept) = consistent {
        let refit = |h: &PoseGraph<P>, o: &SolverOptions| plain(h, o, false);
        let gnc = gnc_weights.as_deref();
        match settle(g, options, &sol, gnc, &kept.0, refit, &mut seconds) {
            Settled::Plain(outcome) => {
                let extra = robust_started.elapsed().as_secs_f64();
                let at = (g, given, started);
                return complete_plain(*kept, outcome, extra, found, at, backend, options);
            }
            Settled::Robust(o) => outcome = o,
        }
    }
    sol.summary.plain_first = outcome;
    sol.summary.timings.solve_seconds += seconds;
    let completion = Completion {
        found,
        init,
        gnc_weights,
    };
    complete(sol, (g, given, started), backend, options, completion)
}

/// What [`plain_first`] found.
enum FirstPlain<P> {
    /// Not run, or not standing: the robust solve decides; the plain one took `seconds`.
    Robust { outcome: PlainFirst, seconds: f64 },
    /// Consistent edge by edge: [`settle`] compares it with the robust solve.
    Consistent {
        plain: Box<(Solution<P>, InitSummary)>,
        seconds: f64,
    },
}

/// Test 1: `solve` from `start`, both without losses. `g`'s poses are as given after.
fn plain_first<P: Residual>(
    g: &mut PoseGraph<P>,
    options: &SolverOptions,
    start: impl Fn(&PoseGraph<P>, &SolverOptions) -> Result<(Vec<P>, InitSummary)>,
    solve: impl FnOnce(&PoseGraph<P>, &SolverOptions) -> Result<Solution<P>>,
) -> FirstPlain<P> {
    if !options.plain_first || !options.robust.only_rejecting(g) {
        return FirstPlain::Robust {
            outcome: PlainFirst::NotRun,
            seconds: 0.0,
        };
    }
    let plain = plain_options(options);
    // Each lossy edge's weight under its loss there (no GNC weights: the loss's own `rho'`).
    let below = |g: &PoseGraph<P>, poses: &[P]| {
        let weights = edge_weights(g, poses, options, None);
        weights.iter().filter(|&&w| w < REJECTED_BELOW).count()
    };
    let given = g.poses();
    let t = Instant::now();
    let outcome = match start(g, &plain) {
        Err(_) => PlainFirst::Failed,
        Ok((poses, init)) => match below(g, &poses) {
            0 => {
                g.set_poses(&poses);
                let solved = solve(g, &plain);
                g.set_poses(&given);
                match solved {
                    Ok(sol) if sol.summary.termination == Some(Termination::Convergence) => {
                        match below(g, &sol.poses) {
                            0 => {
                                return FirstPlain::Consistent {
                                    plain: Box::new((sol, init)),
                                    seconds: t.elapsed().as_secs_f64(),
                                }
                            }
                            edges => PlainFirst::Rejected { edges },
                        }
                    }
                    _ => PlainFirst::Failed,
                }
            }
            edges => PlainFirst::RejectedAtStart { edges },
        },
    };
    FirstPlain::Robust {
        outcome,
        seconds: t.elapsed().as_secs_f64(),
    }
}

/// The options of the plain solves: the same without losses.
fn plain_options(options: &SolverOptions) -> SolverOptions {
    SolverOptions {
        robust: RobustPolicy::none(),
        ..options.clone()
    }
}

/// What test 2 decided.
enum Settled {
    /// The plain optimum stands.
    Plain(PlainFirst),
    /// The robust solution stands.
    Robust(PlainFirst),
}

/// Test 2, after the robust solve: the edges it rejected (`gnc` weights where GNC ran) left out, the
/// rest solved plainly from its solution by `refit` (no analysis: the pattern changed), and the drop
/// in chi2 tested. Leaving them out must not split the graph. `seconds` adds the refit's time.
fn settle<P: Residual>(
    g: &PoseGraph<P>,
    options: &SolverOptions,
    robust: &Solution<P>,
    gnc: Option<&[f64]>,
    plain: &Solution<P>,
    refit: impl FnOnce(&PoseGraph<P>, &SolverOptions) -> Result<Solution<P>>,
    seconds: &mut f64,
) -> Settled {
    let weights = edge_weights(g, &robust.poses, options, gnc);
    let left_out: Vec<bool> = weights.iter().map(|&w| w < REJECTED_BELOW).collect();
    let edges = left_out.iter().filter(|&&r| r).count();
    if edges == 0 {
        return Settled::Plain(PlainFirst::Kept { left_out: None });
    }
    let t = Instant::now();
    let mut rest = g.clone();
    rest.retain_edges(|k, _| !left_out[k]);
    rest.set_poses(&robust.poses);
    let split = rest.components().len() > g.components().len();
    let refit_options = SolverOptions {
        init: super::InitialGuess::Odometry,
        ..plain_options(options)
    };
    let refit = (!split).then(|| refit(&rest, &refit_options));
    *seconds += t.elapsed().as_secs_f64();
    let Some(Ok(refit)) = refit else {
        return Settled::Robust(PlainFirst::Failed);
    };
    if refit.summary.termination != Some(Termination::Convergence) {
        return Settled::Robust(PlainFirst::Failed);
    }
    let test = super::summary::LeftOut {
        edges,
        chi2_drop: g.chi2_at(&plain.poses) - rest.chi2_at(&refit.poses),
        bound: chi_square_quantile((edges * P::DOF) as f64, LEFT_OUT_QUANTILE_Z),
    };
    if test.chi2_drop <= test.bound {
        Settled::Plain(PlainFirst::Kept {
            left_out: Some(test),
        })
    } else {
        Settled::Robust(PlainFirst::Inconsistent { left_out: test })
    }
}

/// The chi-square quantile with `k` degrees of freedom at the normal quantile `z` (Wilson and
/// Hilferty 1931; at z = 3.09, 1.7 % high at 3 degrees of freedom, 0.2 % at 30).
fn chi_square_quantile(k: f64, z: f64) -> f64 {
    let a = 2.0 / (9.0 * k);
    k * (1.0 - a + z * a.sqrt()).powi(3)
}

/// [`complete`] for a plain optimum that stood: its summary says so, with the losses asked for.
/// `extra_seconds`: the robust solve and refit that also ran.
fn complete_plain<P: Residual>(
    (mut sol, init): (Solution<P>, InitSummary),
    outcome: PlainFirst,
    extra_seconds: f64,
    found: Found,
    at: (&mut PoseGraph<P>, &[P], Instant),
    backend: &dyn Backend,
    options: &SolverOptions,
) -> Result<Solution<P>> {
    sol.summary.plain_first = outcome;
    sol.summary.robust = options.robust.describe();
    sol.summary.timings.solve_seconds += extra_seconds;
    let completion = Completion {
        found,
        init,
        gnc_weights: None,
    };
    complete(sol, at, backend, options, completion)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chi_square_quantiles_match_the_tables() {
        // 99.9 % quantiles: 16.266 (3), 27.877 (9), 59.703 (30).
        for (k, q) in [(3.0, 16.266), (9.0, 27.877), (30.0, 59.703)] {
            let got = chi_square_quantile(k, LEFT_OUT_QUANTILE_Z);
            assert!((got - q).abs() / q < 0.02, "{k}: {got} against {q}");
        }
    }
}
