//! Solving a graph with any backend: validation, the gauge, the analysis and the robust starts (2-D);
//! `complete.rs` fills the summary every solve shares.
use super::complete::Found;
use super::gnc;
use super::initialization::{self, InitSummary, InitialGuess};
use super::plain_first::{solve_plain_first, Solves};
use super::{Analysis, Backend, Solution, SolverOptions};
use crate::error::{Error, Result};
use crate::graph::PoseGraph;
use crate::residuals::Residual;
use crate::variables::Pose2;
use std::time::Instant;

/// A graph made ready for a backend: a copy with its gauge fixed, and what was found on the way.
pub(crate) struct Prepared<P: Residual> {
    pub(crate) g: PoseGraph<P>,
    pub(crate) analysis: Option<Analysis>,
    pub(crate) found: Found,
}

/// Validates the options, fixes the gauge (the first vertex of every component nothing anchors),
/// warns about disconnected graphs and analyses the normal equations once.
pub(crate) fn prepare<P: Residual>(
    graph: &PoseGraph<P>,
    backend: &dyn Backend,
    options: &SolverOptions,
) -> Result<Prepared<P>> {
    options.validate()?;
    if graph.vertices().is_empty() {
        return Err(Error::Invalid("the graph has no vertices".into()));
    }
    // Warned before the gauge is fixed: the components it holds are the ones in frames of their own.
    let warnings: Vec<String> = graph.components_warning().into_iter().collect();
    let mut g = graph.clone();
    let gauge = g.fix_gauge();
    let initial_chi2 = g.chi2();
    let analysis_start = Instant::now();
    let analysis = Analysis::of(&g, options).map_err(|message| Error::Solve {
        backend: backend.name(),
        message,
    })?;
    Ok(Prepared {
        g,
        analysis,
        found: Found {
            gauge,
            warnings,
            initial_chi2,
            analysis_seconds: analysis_start.elapsed().as_secs_f64(),
        },
    })
}

/// `sum rho(e^T Omega e)` over the edges, each with its group's loss (GNC's at the end of its
/// schedule): what a robust solve minimises, comparable between starts.
fn robust_objective<P: Residual>(g: &PoseGraph<P>, poses: &[P], options: &SolverOptions) -> f64 {
    let losses = options.robust.per_group(g);
    g.edges()
        .iter()
        .map(|e| {
            let s = crate::graph::edge_chi2(e, poses);
            losses[e.group.index()].map_or(s, |l| l.evaluate(s)[0])
        })
        .sum()
}

/// A GNC solve as a solution with its rounds counted, and its weights.
fn sol_rounds(r: gnc::GncSolve) -> (Solution, Option<Vec<f64>>) {
    let mut sol = r.solution;
    sol.summary.robust_rounds = r.rounds;
    (sol, Some(r.weights))
}

/// Solves a graph with any backend: validates the options, fixes the gauge (the first vertex of every
/// component nothing anchors), warns about disconnected graphs, and checks the result is finite.
pub fn solve(
    graph: &PoseGraph,
    backend: &dyn Backend,
    options: &SolverOptions,
) -> Result<Solution> {
    let start = Instant::now();
    let Prepared {
        mut g,
        analysis,
        found,
    } = prepare(graph, backend, options)?;
    let given = g.poses();
    let start_of = |g: &PoseGraph, o: &SolverOptions| {
        initialization::initial_poses(g, o, analysis.as_ref().map(|a| &a.0)).map_err(|message| {
            Error::Solve {
                backend: backend.name(),
                message: format!("initial guess {}: {message}", o.init.name()),
            }
        })
    };
    let solve_plain = |g: &PoseGraph, o: &SolverOptions, analysed: bool| {
        backend.solve_analysed(g, o, analysed.then(|| analysis.clone()).flatten())
    };
    let robust = |g: &mut PoseGraph| {
        let (start_poses, init) = start_of(g, options)?;
        let run = |g: &mut PoseGraph, start: &[Pose2], analysis: Option<Analysis>| {
            g.set_poses(start);
            if options.robust.has_gnc() {
                gnc::solve(g, backend, options, analysis).map(sol_rounds)
            } else {
                Ok((backend.solve_analysed(g, options, analysis)?, None))
            }
        };
        let (mut sol, mut gnc_weights) = run(g, &start_poses, analysis.clone())?;
        let mut init = init;
        if options.init == InitialGuess::Auto && !options.robust.is_empty() {
            // A second start, LAGO, which false loops can bend but which finds the basin the graph's
            // own poses can miss (FR079 from its odometry under DCS): the lower robust objective wins.
            g.set_poses(&given);
            let lago_options = SolverOptions {
                init: InitialGuess::Lago,
                ..options.clone()
            };
            let lago =
                initialization::initial_poses(g, &lago_options, analysis.as_ref().map(|a| &a.0));
            if let Ok((lago_poses, lago_init)) = lago {
                let (second, second_weights) = run(g, &lago_poses, analysis.clone())?;
                let own = robust_objective(g, &sol.poses, options);
                let other = robust_objective(g, &second.poses, options);
                let reason = format!(
                    "two starts under robust losses, the lower robust objective kept: LAGO's solve {other:.6e}, the graph's own poses' {own:.6e}"
                );
                // LAGO's only when clearly lower: two starts that reach one optimum keep the first,
                // on every backend alike.
                if other < own * (1.0 - 1e-6) {
                    let skipped = sol.summary.timings.solve_seconds;
                    sol = second;
                    gnc_weights = second_weights;
                    init = InitSummary {
                        requested: init.requested,
                        reason,
                        seconds: init.seconds + lago_init.seconds,
                        ..lago_init
                    };
                    sol.summary.timings.solve_seconds += skipped;
                } else {
                    sol.summary.timings.solve_seconds += second.summary.timings.solve_seconds;
                    init.reason = reason;
                    init.seconds += lago_init.seconds;
                }
            }
        }
        Ok((sol, gnc_weights, init))
    };
    let solves = Solves {
        start: start_of,
        plain: solve_plain,
        robust,
    };
    solve_plain_first((&mut g, &given, start), found, backend, options, solves)
}
