//! Both backends reach the reference chi2 of every standard benchmark in ../shared/data/posegraph, from
//! the file's own initial guess (CSAIL: composed odometry).
mod common;

use rfslam_graph::optimizers::{self, SolverOptions};

fn check_backend(name: &str) {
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
    let options = SolverOptions {
        max_iterations: 1000,
        ..Default::default()
    };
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
        let sol = optimizers::solve(&loaded.graph, backend.as_ref(), &options).unwrap();
        let rel = (sol.summary.final_chi2 - reference).abs() / reference;
        eprintln!(
            "{name:5} {fname:16} chi2 {:.6} (reference {reference}, rel {rel:.1e}) in {} iterations",
            sol.summary.final_chi2, sol.summary.iterations
        );
        assert!(
            rel <= 1e-5,
            "{name} on {fname}: chi2 {} vs reference {reference}",
            sol.summary.final_chi2
        );
        assert_eq!(
            sol.summary.termination,
            Some(optimizers::Termination::Convergence),
            "{fname}"
        );
    }
}

#[test]
fn rust_backend_reaches_reference_optima() {
    check_backend("rust");
}

#[cfg(feature = "ceres")]
#[test]
fn ceres_backend_reaches_reference_optima() {
    check_backend("ceres");
}
