//! rfslam-graph's Ceres bridge defines GOMP_parallel (one-thread solves run CHOLMOD's OpenMP regions
//! inline); CHOLMOD binds to it only if the executable exports it, as the root build.rs does for its own.
fn main() {
    if std::env::var("CARGO_CFG_TARGET_OS").as_deref() == Ok("linux") {
        println!("cargo:rustc-link-arg=-Wl,--export-dynamic-symbol=GOMP_parallel");
    }
    println!("cargo:rerun-if-changed=build.rs");
}
