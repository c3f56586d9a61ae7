//! Both backends reach g2o's optimum of every standard 3-D benchmark in ../shared/data/posegraph3d from
//! the default settings (chordal initialisation, the dogleg), and agree with each other.
mod common;

use rfslam_graph::optimizers::{self, InitialGuess, SolverOptions, Termination};

/// g2o's chi2 per file, from the 3-D table of the shared README (the first number of the last cell).
fn references(readme: &str) -> Vec<(String, f64)> {
    let section = readme
        .split("## posegraph3d/")
        .nth(1)
        .expect("the README has a posegraph3d section");
    section
        .lines()
        .take_while(|l| !l.starts_with("## "))
        .filter(|l| l.starts_with('|') && l.contains(".g2o"))
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let last = cells.get(cells.len().checked_sub(2)?)?;
            Some((
                cells[1].to_string(),
                last.split_whitespace().next()?.parse().ok()?,
            ))
        })
        .collect()
}

/// torus3D's minimum from the chordal start, as measured (docs/SOLVER.md).
const TORUS_FROM_CHORDAL: f64 = 14574.7469;

fn shared_3d() -> Option<(std::path::PathBuf, Vec<(String, f64)>)> {
    let dir = common::shared_or_skip("posegraph3d", "reference_optima3d")?;
    let readme = std::fs::read_to_string(dir.join("../README.md")).unwrap();
    let refs = references(&readme);
    assert!(refs.len() >= 5, "3-D reference table not found: {refs:?}");
    Some((dir, refs))
}

fn solve(
    backend: &str,
    file: &std::path::Path,
    options: &SolverOptions,
) -> rfslam_graph::optimizers::Solution3 {
    let loaded = rfslam_graph::io::read_graph3(file).unwrap();
    let b = rfslam_graph::backends::by_name(backend).unwrap();
    optimizers::solve3(&loaded.graph, b.as_ref(), options).unwrap()
}

/// The defaults with tolerances that let both backends finish: tinyGrid3D's rotation errors of up to
/// 100 degrees leave directions where Gauss–Newton's model is many times too curved, and Ceres's
/// dogleg stops there by its function tolerance (1e-6) at rel 2e-5 above the optimum.
fn tight() -> SolverOptions {
    SolverOptions {
        function_tolerance: 1e-10,
        max_iterations: 1000,
        ..Default::default()
    }
}

fn check_backend(name: &str, options: &SolverOptions) {
    let Some((dir, refs)) = shared_3d() else {
        return;
    };
    for (file, reference) in &refs {
        let sol = solve(name, &dir.join(file), options);
        let rel = (sol.summary.final_chi2 - reference) / reference;
        eprintln!(
            "{name:5} {file:20} chi2 {:.6} (g2o {reference}, rel {rel:.1e}) in {} iterations from {}, {:.3} s",
            sol.summary.final_chi2,
            sol.summary.iterations,
            sol.summary.init.used,
            sol.summary.timings.total_seconds
        );
        assert!(
            rel <= 1e-5,
            "{name} on {file}: chi2 {} vs g2o's {reference}",
            sol.summary.final_chi2
        );
        if rel < -1e-5 {
            // Below g2o's: only torus3D, where g2o's value is the minimum it reaches from the file's
            // odometry; from the chordal start both backends reach a lower one (docs/SOLVER.md).
            assert_eq!(
                file, "torus3D.g2o",
                "{name}: chi2 {}",
                sol.summary.final_chi2
            );
            assert!(
                (sol.summary.final_chi2 - TORUS_FROM_CHORDAL).abs() / TORUS_FROM_CHORDAL <= 1e-5
            );
        }
        assert_eq!(
            sol.summary.termination,
            Some(Termination::Convergence),
            "{file}"
        );
    }
}

#[test]
fn rust_backend_reaches_g2o_optima_from_defaults() {
    check_backend("rust", &SolverOptions::default());
}

#[test]
fn rust_backend_reaches_g2o_optima_with_tight_tolerances() {
    check_backend("rust", &tight());
}

#[cfg(feature = "ceres")]
#[test]
fn ceres_backend_reaches_g2o_optima_with_tight_tolerances() {
    check_backend("ceres", &tight());
}

/// Three Ceres solves at once (a sweep's or a batch's threads) give what one alone gives, bit for bit.
/// With Debian's serial OpenBLAS under CHOLMOD they did not (invalid steps, then an error), so rfslam
/// installs its pthread build and runs it on one thread during a one-thread solve.
#[cfg(feature = "ceres")]
#[test]
fn concurrent_ceres_solves_match_a_solve_alone() {
    let Some((dir, _)) = shared_3d() else {
        return;
    };
    let file = dir.join("sphere2500.g2o");
    let o = SolverOptions::default();
    let alone = solve("ceres", &file, &o);
    let together: Vec<_> = std::thread::scope(|s| {
        let runs: Vec<_> = (0..3)
            .map(|_| s.spawn(|| solve("ceres", &file, &o)))
            .collect();
        runs.into_iter().map(|r| r.join().unwrap()).collect()
    });
    for sol in &together {
        assert_eq!(sol.summary.final_chi2, alone.summary.final_chi2);
        assert_eq!(sol.poses, alone.poses);
    }
}

/// From the odometry alone sphere2500 is the classic failure: the summary must still say why it stopped.
#[test]
fn sphere_from_odometry_says_why_it_stopped() {
    let Some((dir, _)) = shared_3d() else {
        return;
    };
    let o = SolverOptions {
        init: InitialGuess::Odometry,
        ..Default::default()
    };
    let sol = solve("rust", &dir.join("sphere2500.g2o"), &o);
    eprintln!(
        "sphere2500 from odometry: chi2 {:.6}, {}",
        sol.summary.final_chi2, sol.summary.message
    );
    assert_eq!(sol.summary.termination, Some(Termination::Convergence));
    assert!(
        sol.summary
            .message
            .starts_with("Function tolerance reached"),
        "{}",
        sol.summary.message
    );
    assert_eq!(sol.summary.init.used, "odometry");
    // g2o's optimum (the shared README), reached from the odometry by the dogleg.
    assert!((sol.summary.final_chi2 - 727.149247).abs() / 727.149247 < 1e-5);
}

#[cfg(feature = "ceres")]
#[test]
fn backends_agree_on_every_3d_graph() {
    let Some((dir, refs)) = shared_3d() else {
        return;
    };
    for (file, _) in &refs {
        let a = solve("rust", &dir.join(file), &tight());
        let b = solve("ceres", &dir.join(file), &tight());
        let rel = (a.summary.final_chi2 - b.summary.final_chi2).abs() / b.summary.final_chi2;
        assert!(
            rel <= 1e-6,
            "{file}: rust {} vs ceres {}",
            a.summary.final_chi2,
            b.summary.final_chi2
        );
    }
}
