//! Builds the Ceres bridge (feature `ceres`): checks that Ceres 2.1+ and Eigen are installed, compiles
//! `cpp/bridge.cc` with cxx-build and links Ceres and glog.
use std::path::{Path, PathBuf};

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=CERES_INCLUDE_DIR");
    println!("cargo:rerun-if-env-changed=EIGEN_INCLUDE_DIR");
    if std::env::var_os("CARGO_FEATURE_CERES").is_none() {
        return;
    }
    let ceres_include = find_dir(
        "CERES_INCLUDE_DIR",
        &["/usr/include", "/usr/local/include"],
        "ceres/ceres.h",
    )
    .unwrap_or_else(|| missing("Ceres Solver headers (ceres/ceres.h)"));
    check_ceres_version(&ceres_include.join("ceres/version.h"));
    let eigen_include = find_dir(
        "EIGEN_INCLUDE_DIR",
        &["/usr/include/eigen3", "/usr/local/include/eigen3"],
        "Eigen/Core",
    )
    .unwrap_or_else(|| missing("Eigen 3 headers (Eigen/Core)"));

    for f in [
        "cpp/bridge.cc",
        "cpp/bridge.h",
        "cpp/rfslam/pose_graph_2d.h",
        "cpp/rfslam/pose_graph_3d.h",
        "src/ceres/mod.rs",
        "src/ceres/flatten.rs",
    ] {
        println!("cargo:rerun-if-changed={f}");
    }
    cxx_build::bridge("src/ceres/mod.rs")
        .file("cpp/bridge.cc")
        .include("cpp")
        .include(&ceres_include)
        .include(&eigen_include)
        .std("c++17")
        .flag_if_supported("-O2")
        .flag_if_supported("-Wno-unused-parameter")
        .define("GLOG_USE_GLOG_EXPORT", None)
        .compile("rfslam_ceres");
    // Debian's libceres names ATLAS's libf77blas.so.3 before CHOLMOD's libblas.so.3, so CHOLMOD's dgemm
    // bound to ATLAS even where the libblas.so.3 alternative is OpenBLAS. The bridge refers to dgemm_
    // (it reports the BLAS), and linking libblas.so.3 first puts the system's choice first in the
    // process's symbol scope: docs/SOLVER.md, "The Ceres backend's speed".
    println!("cargo:rustc-link-lib=blas");
    // The bridge's GOMP_parallel runs CHOLMOD's OpenMP regions inline during one-thread solves; CHOLMOD
    // binds to it only if the executable exports it (app/build.rs does the same for rfslam's binary).
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg=-Wl,--export-dynamic-symbol=GOMP_parallel");
    }
    println!("cargo:rustc-link-lib=ceres");
    println!("cargo:rustc-link-lib=glog");
}

fn find_dir(env: &str, defaults: &[&str], probe: &str) -> Option<PathBuf> {
    let mut candidates: Vec<PathBuf> = Vec::new();
    if let Some(v) = std::env::var_os(env) {
        candidates.push(PathBuf::from(v));
    }
    candidates.extend(defaults.iter().map(PathBuf::from));
    candidates.into_iter().find(|d| d.join(probe).is_file())
}

fn check_ceres_version(version_h: &Path) {
    let text = std::fs::read_to_string(version_h).unwrap_or_default();
    let get = |name: &str| -> Option<u32> {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("#define {name} ")))
            .and_then(|v| v.trim().parse().ok())
    };
    match (get("CERES_VERSION_MAJOR"), get("CERES_VERSION_MINOR")) {
        (Some(major), Some(minor)) if (major, minor) >= (2, 1) => {}
        (Some(major), Some(minor)) => panic!(
            "\n\nrfslam: found Ceres {major}.{minor}, but the `ceres` feature needs Ceres 2.1 or later (the Manifold API).\n\
             Install Debian's package:  sudo apt-get install libceres-dev\n\
             or build without the Ceres backend:  cargo build --no-default-features\n"
        ),
        _ => {}
    }
}

fn missing(what: &str) -> ! {
    panic!(
        "\n\nrfslam: the `ceres` feature (on by default) needs {what}, which were not found.\n\
         Install them with:  sudo apt-get install libceres-dev   (Ceres 2.1, SuiteSparse, Eigen, glog)\n\
         or point CERES_INCLUDE_DIR / EIGEN_INCLUDE_DIR at them,\n\
         or build without the Ceres backend:  cargo build --no-default-features\n"
    )
}
