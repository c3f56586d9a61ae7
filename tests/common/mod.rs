//! Helpers shared by the integration tests.
#![allow(dead_code)]
use std::path::PathBuf;

/// `../shared/data` beside the checkout, if it is there.
pub fn shared_data() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    p.is_dir().then_some(p)
}

/// The shared folder `sub`, or `None` after saying plainly that the test is skipped.
pub fn shared_or_skip(sub: &str, test: &str) -> Option<PathBuf> {
    match shared_data().map(|d| d.join(sub)).filter(|d| d.exists()) {
        Some(d) => Some(d),
        None => {
            eprintln!("SKIPPED {test}: ../shared/data/{sub} is not present");
            None
        }
    }
}

/// The reference chi2 values from the table in `../shared/data/README.md`, by file name.
pub fn reference_chi2(readme: &str) -> Vec<(String, f64)> {
    readme
        .lines()
        .filter(|l| l.starts_with('|') && l.contains(".g2o"))
        .filter_map(|l| {
            let cells: Vec<&str> = l.split('|').map(str::trim).collect();
            let name = cells.get(1)?.to_string();
            let chi2: f64 = cells.get(cells.len().checked_sub(2)?)?.parse().ok()?;
            Some((name, chi2))
        })
        .collect()
}

/// A fresh scratch directory under the target dir.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Compiles `cpp/examples/NAME.cc` against Debian's Ceres into `dir`.
pub fn compile_cpp_example(name: &str, dir: &std::path::Path) -> PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let exe = dir.join(name);
    let cxx = std::env::var("CXX").unwrap_or_else(|_| "c++".into());
    let out = std::process::Command::new(&cxx)
        .args(["-std=c++17", "-O2", "-I"])
        .arg(format!("{root}/cpp"))
        .args(["-I", "/usr/include/eigen3"])
        .arg(format!("{root}/cpp/examples/{name}.cc"))
        .args(["-lceres", "-lglog", "-o"])
        .arg(&exe)
        .output()
        .expect("a C++ compiler is installed");
    assert!(
        out.status.success(),
        "compiling {name} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    exe
}
