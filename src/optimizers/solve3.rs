//! Solving a 3-D graph with any backend: the gauge, the initial guess (chordal, the 3-D LAGO) and the
//! summary, as [`super::solve`] does in 2-D. GNC's outer loop is 2-D only; every other loss applies.
use super::chordal::chordal;
use super::initialization::choose;
use super::plain_first::{solve_plain_first, Solves};
use super::solve::{prepare, Prepared};
use super::SolverOptions;
use super::{Analysis, Backend, InitSummary, Solution3};
use crate::error::{Error, Result};
use crate::graph::PoseGraph3;
use std::time::Instant;

/// Solves a 3-D graph: validates the options, fixes the gauge (the first vertex of every component
/// nothing anchors), starts from [`SolverOptions::init`] (`lago` means chordal initialisation here),
/// and checks the result is finite.
pub fn solve3(
    graph: &PoseGraph3,
    backend: &dyn Backend,
    options: &SolverOptions,
) -> Result<Solution3> {
    let start = Instant::now();
    if let Some(l) = options
        .robust
        .per_group(graph)
        .into_iter()
        .flatten()
        .find(|l| l.is_gnc())
    {
        return Err(Error::Options(format!(
            "{l} is not available for 3-D graphs: use dcs, cauchy or huber"
        )));
    }
    let Prepared {
        mut g,
        analysis,
        found,
    } = prepare(graph, backend, options)?;
    let given = g.poses();
    let start_of = |g: &PoseGraph3, o: &SolverOptions| {
        initial_poses(g, o, analysis.as_ref()).map_err(|message| Error::Solve {
            backend: backend.name(),
            message: format!("initial guess {}: {message}", o.init.name()),
        })
    };
    let solve_plain = |g: &PoseGraph3, o: &SolverOptions, analysed: bool| {
        backend.solve3_analysed(g, o, analysed.then(|| analysis.clone()).flatten())
    };
    let robust = |g: &mut PoseGraph3| {
        let (poses, init) = start_of(g, options)?;
        g.set_poses(&poses);
        Ok((
            backend.solve3_analysed(g, options, analysis.clone())?,
            None,
            init,
        ))
    };
    let solves = Solves {
        start: start_of,
        plain: solve_plain,
        robust,
    };
    solve_plain_first((&mut g, &given, start), found, backend, options, solves)
}

/// The start and what was done: the graph's own poses, or chordal initialisation (`auto` takes it
/// when no edge has a robust loss and its chi2 is lower).
fn initial_poses(
    g: &PoseGraph3,
    options: &SolverOptions,
    analysis: Option<&Analysis>,
) -> std::result::Result<(Vec<crate::Pose3>, InitSummary), String> {
    let t = Instant::now();
    let chordal = || chordal(g, options, analysis.map(|a| &a.0));
    let label = (
        "the chordal initialisation",
        "chordal",
        "as asked (chordal initialisation, the 3-D counterpart of LAGO)",
    );
    let (poses, mut s) = choose(g, options, label, chordal)?;
    s.seconds = t.elapsed().as_secs_f64();
    Ok((poses, s))
}
