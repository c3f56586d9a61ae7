//! Records the git commit rfslam is built from (when built from a checkout) for the run reports'
//! provenance: `RFSLAM_GIT_COMMIT`, empty otherwise.
use std::process::Command;

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let commit = Command::new("git")
        .args(["describe", "--always", "--dirty", "--abbrev=12"])
        .current_dir(&root)
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=RFSLAM_GIT_COMMIT={commit}");
    for f in [".git/HEAD", ".git/index"] {
        let p = root.join(f);
        if p.exists() {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
    // rfslam-graph's Ceres bridge defines GOMP_parallel (one-thread solves run CHOLMOD's OpenMP regions
    // inline); CHOLMOD binds to it only if the executable exports it.
    if std::env::var_os("CARGO_FEATURE_CERES").is_some()
        && std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux")
    {
        println!("cargo:rustc-link-arg=-Wl,--export-dynamic-symbol=GOMP_parallel");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
