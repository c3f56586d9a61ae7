//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod pipeline;
pub mod slurm;
use std::path::{Path, PathBuf};

/// The workspace root (the checkout), above this package's folder.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// `../shared/data` beside the checkout, if it is there.
pub fn shared_data() -> Option<PathBuf> {
    let p = root().join("../shared/data");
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

pub fn rfslam_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_rfslam"))
}

/// Runs `rfslam args`, asserting it succeeds (its stderr in the message otherwise).
pub fn rfslam_ok(args: &[&str]) -> std::process::Output {
    let o = std::process::Command::new(rfslam_bin())
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "rfslam {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// A fresh scratch directory under the target dir.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Copies the folder `from` (and its subfolders) to `to`.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let p = e.unwrap().path();
        let dest = to.join(p.file_name().unwrap());
        if p.is_dir() {
            copy_dir(&p, &dest);
        } else {
            std::fs::copy(&p, &dest).unwrap();
        }
    }
}

/// Runs `rfslam simulate` with `args` into `out` (which it creates), failing the test if it fails.
#[allow(dead_code)]
pub fn simulate(out: &Path, args: &[&str]) {
    let o = std::process::Command::new(rfslam_bin())
        .arg("simulate")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// `rfslam run DATA --out OUT --backend rust`, asserting it succeeds.
pub fn run_rust(data: &Path, out: &Path) {
    rfslam_ok(&[
        "run",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--backend",
        "rust",
    ]);
}

/// `rfslam ARGS FLAG CONFIG --out OUT`.
#[allow(dead_code)]
pub fn rfslam_with_config(
    args: &[&str],
    flag: &str,
    config: &std::path::Path,
    out: &std::path::Path,
) -> std::process::Output {
    std::process::Command::new(rfslam_bin())
        .args(args)
        .arg(flag)
        .arg(config)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

/// The simulation config a dataset records (`simulation.toml`).
#[allow(dead_code)]
pub fn recorded(dataset: &std::path::Path) -> rfslam::simulate::SimConfig {
    let text = std::fs::read_to_string(dataset.join("simulation.toml")).unwrap();
    toml::from_str(&text).unwrap()
}
