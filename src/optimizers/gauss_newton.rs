//! Gauss–Newton with a backtracking line search. Each iteration solves `(J^T J + mu D) dx = -g` (`D` the
//! clamped diagonal the dogleg regularises with, `mu = 1e-8`, raised tenfold while the factorisation
//! fails, as Ceres's dogleg does) and takes the first of `alpha = 1, 1/2, 1/4, ...` whose decrease is at
//! least `1e-4 alpha` of the linear prediction `-g^T dx` (Armijo). Near the optimum the full step is
//! always taken, so an iteration costs one linearisation, one factorisation and one cost evaluation.
//! The termination tests are the trust-region loop's, in its order.
use super::normal_equations::Tangent;
use super::trust_region::{
    free_distance, free_norm, plus, Core, Step, MAX_CONSECUTIVE_INVALID_STEPS,
};
use super::Termination;
use crate::error::Result;
use std::time::Instant;

const MIN_MU: f64 = super::MIN_GAUSS_NEWTON_MU;
const MAX_MU: f64 = 1.0;
const ARMIJO: f64 = 1e-4;
/// Halvings of the step before the line search gives up (the parameter tolerance usually stops it first).
const MAX_HALVINGS: usize = 30;

pub(super) fn minimize<P: Tangent<D>, const D: usize>(core: &mut Core<'_, P, D>) -> Result<()> {
    if !core.begin()? {
        return Ok(());
    }
    let n = core.p.dim();
    let mut a = vec![0.0; core.p.pattern.nnz()];
    let mut dx = vec![0.0; n];
    let mut scaled = vec![0.0; n];
    let mut candidate = core.x.clone();
    let (mut iteration, mut successful, mut invalid_steps) = (0, true, 0);
    let mut mu = MIN_MU;
    let mut alpha = 1.0;
    let minimizer_start = Instant::now();
    'outer: while core.can_continue(iteration, successful, f64::INFINITY) {
        iteration += 1;
        let it_start = Instant::now();
        let cost = core.lin.cost;
        let ls = Instant::now();
        let mut solved = false;
        while mu < MAX_MU {
            if core.damped_step(mu, &mut a, &mut dx).is_some() {
                solved = true;
                break;
            }
            mu *= 10.0;
        }
        core.summary.timings.linear_solver_seconds += ls.elapsed().as_secs_f64();
        let slope: f64 = -core.lin.g.iter().zip(&dx).map(|(g, d)| g * d).sum::<f64>();
        let model_change = solved.then(|| core.lin.model_cost_change(core.p, &dx));
        let Some(model_change) = model_change.filter(|m| *m > 0.0 && slope > 0.0) else {
            invalid_steps += 1;
            if invalid_steps >= MAX_CONSECUTIVE_INVALID_STEPS {
                return Err(core.fail(format!(
                    "{MAX_CONSECUTIVE_INVALID_STEPS} consecutive Gauss-Newton steps were invalid (the normal equations could not be solved, or gave no descent direction)"
                )));
            }
            mu *= 10.0;
            successful = false;
            core.log(iteration, Step::rejected(cost), alpha, it_start);
            continue;
        };
        invalid_steps = 0;
        // |J dx|^2 / 2, so the model's decrease at alpha is alpha slope - alpha^2 curvature.
        let curvature = slope - model_change;
        alpha = 1.0;
        for _ in 0..=MAX_HALVINGS {
            for (s, d) in scaled.iter_mut().zip(&dx) {
                *s = alpha * d;
            }
            plus(&core.x, &core.p.free, &scaled, &mut candidate);
            let candidate_cost = core.cost_at(&candidate);
            let step_norm = free_distance(&core.x, &candidate, &core.p.free);
            if core.parameter_tolerance_reached(step_norm) {
                break 'outer;
            }
            let cost_change = cost - candidate_cost;
            if core.function_tolerance_reached(cost, cost_change) {
                break 'outer;
            }
            if cost_change >= ARMIJO * alpha * slope {
                std::mem::swap(&mut core.x, &mut candidate);
                core.x_norm = free_norm(&core.x, &core.p.free);
                core.linearize()?;
                mu = MIN_MU.max(2.0 * mu / 10.0);
                successful = true;
                let step = Step {
                    cost: core.lin.cost,
                    cost_change,
                    step_norm,
                    relative_decrease: cost_change / (alpha * slope - alpha * alpha * curvature),
                    successful: true,
                };
                core.log(iteration, step, alpha, it_start);
                continue 'outer;
            }
            alpha *= 0.5;
        }
        core.converge(
            Termination::NoConvergence,
            format!(
                "Line search failed: no decrease along the Gauss-Newton direction after {MAX_HALVINGS} halvings of the step."
            ),
        );
        break;
    }
    core.finish(minimizer_start);
    Ok(())
}
