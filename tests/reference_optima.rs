//! Both backends reach the reference chi2 of every standard benchmark in ../shared/data/posegraph: from
//! the default settings (LAGO's initial guess, the dogleg, the default iteration limit), and as Ceres
//! solves them (Levenberg–Marquardt from the file's own initial guess, CSAIL's composed odometry).
//!
//! MITb's reference (770.664) is the minimum g2o and Ceres reach from its odometry; from LAGO's start
//! both backends reach a lower one (41.1633), so "reached" means within 1e-5 of the reference or below.
mod common;

use rfslam_graph::optimizers::{self, InitialGuess, Minimizer, SolverOptions};

/// MITb's minimum from LAGO's start, as measured (docs/SOLVER.md).
const MITB_FROM_LAGO: f64 = 41.1633;

fn check_backend(name: &str, options: &SolverOptions, label: &str) {
    let Some(dir) = common::shared_or_skip("posegraph", "reference_optima") else {
        return;
    };
    let readme = std::fs::read_to_string(dir.join("../README.md")).unwrap();
    let refs = common::reference_chi2(&readme);
    assert!(
        refs.len() >= 6,
        "reference table not found in the README: {refs:?}"
    );
    let backend = rfslam_graph::backends::by_name(name).unwrap();
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "g2o"))
        .collect();
    files.sort();
    assert!(!files.is_empty());
    for file in files {
        let fname = file.file_name().unwrap().to_string_lossy().to_string();
        let reference = refs
            .iter()
            .find(|(n, _)| *n == fname)
            .unwrap_or_else(|| panic!("{fname} has no reference value in the README"))
            .1;
        let loaded = rfslam_graph::io::read_graph(&file).unwrap();
        let sol = optimizers::solve(&loaded.graph, backend.as_ref(), options).unwrap();
        let rel = (sol.summary.final_chi2 - reference) / reference;
        eprintln!(
            "{name:5} {label:9} {fname:16} chi2 {:.6} (reference {reference}, rel {rel:.1e}) in {} iterations from {}",
            sol.summary.final_chi2, sol.summary.iterations, sol.summary.init.used
        );
        assert!(
            rel <= 1e-5,
            "{name} ({label}) on {fname}: chi2 {} vs reference {reference}",
            sol.summary.final_chi2
        );
        if rel < -1e-5 {
            // Below the reference: only MITb, where the reference is the odometry start's minimum.
            assert_eq!(
                fname, "MITb.g2o",
                "{name} ({label}): chi2 {}",
                sol.summary.final_chi2
            );
            let rel_lago = (sol.summary.final_chi2 - MITB_FROM_LAGO).abs() / MITB_FROM_LAGO;
            assert!(
                rel_lago <= 1e-5,
                "{name} ({label}) on MITb: {}",
                sol.summary.final_chi2
            );
        }
        assert_eq!(
            sol.summary.termination,
            Some(optimizers::Termination::Convergence),
            "{fname}"
        );
        if fname == "ais2klinik.g2o" && label == "defaults" {
            // Gauss-Newton's pace (factrs and apex-solver take 6 to 7), not a crawl to the tolerance.
            assert!(
                sol.summary.iterations <= 8,
                "{name} on ais2klinik: {} iterations",
                sol.summary.iterations
            );
        }
    }
}

fn as_ceres() -> SolverOptions {
    SolverOptions {
        minimizer: Minimizer::LevenbergMarquardt,
        init: InitialGuess::Odometry,
        max_iterations: 1000,
        ..Default::default()
    }
}

#[test]
fn rust_backend_reaches_reference_optima_from_defaults() {
    check_backend("rust", &SolverOptions::default(), "defaults");
}

#[test]
fn rust_backend_reaches_reference_optima_with_every_minimizer() {
    for m in [Minimizer::GaussNewton, Minimizer::LevenbergMarquardt] {
        let o = SolverOptions {
            minimizer: m,
            ..Default::default()
        };
        check_backend("rust", &o, m.name());
    }
}

#[test]
fn rust_backend_reaches_reference_optima_as_ceres_does() {
    check_backend("rust", &as_ceres(), "lm, odom");
}

#[cfg(feature = "ceres")]
#[test]
fn ceres_backend_reaches_reference_optima_from_defaults() {
    check_backend("ceres", &SolverOptions::default(), "defaults");
}

#[cfg(feature = "ceres")]
#[test]
fn ceres_backend_reaches_reference_optima_as_ceres_does() {
    check_backend("ceres", &as_ceres(), "lm, odom");
}

/// Levenberg–Marquardt from the file's poses takes as many iterations as before the dogleg, Gauss–Newton
/// and LAGO were added (measured then, both backends): the refactoring kept it step for step.
#[test]
fn levenberg_marquardt_iterations_are_unchanged() {
    let Some(dir) = common::shared_or_skip("posegraph", "levenberg_marquardt_iterations") else {
        return;
    };
    let expected = [
        ("CSAIL", 18),
        ("FR079", 11),
        ("M3500", 26),
        ("MITb", 373),
        ("city10000", 10),
        ("intel", 7),
    ];
    for backend in rfslam_graph::backends::available() {
        let b = rfslam_graph::backends::by_name(backend).unwrap();
        for (name, iterations) in expected {
            let loaded = rfslam_graph::io::read_graph(&dir.join(format!("{name}.g2o"))).unwrap();
            let sol = optimizers::solve(&loaded.graph, b.as_ref(), &as_ceres()).unwrap();
            assert_eq!(sol.summary.iterations, iterations, "{backend} on {name}");
        }
    }
}
