//! Refactoring safety: `rfslam config --print` and the whole run folder of two small simulated runs
//! (a common start, and walks that start apart) are what they were, file for file. Numbers are compared
//! at 9 significant digits, so a CPU with other vector units cannot fail it; times are left out.
//! After a change meant to alter results, re-bless and say why in the commit:
//!   RFSLAM_BLESS=1 cargo test --release --test golden
mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

fn bless() -> bool {
    std::env::var_os("RFSLAM_BLESS").is_some()
}

fn rfslam(args: &[&str]) -> String {
    String::from_utf8(common::rfslam_ok(args).stdout).unwrap()
}

/// Compares `text` with the golden file `name`, or writes it when blessing.
fn check_text(name: &str, text: &str) {
    let path = golden_dir().join(name);
    if bless() {
        std::fs::create_dir_all(golden_dir()).unwrap();
        std::fs::write(&path, text).unwrap();
        return;
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let changed: Vec<&str> = text
        .lines()
        .filter(|l| !want.lines().any(|w| w == *l))
        .collect();
    assert!(
        text == want,
        "{name} differs from {} (re-bless if meant); changed lines: {changed:?}",
        path.display()
    );
}

#[test]
fn config_prints_are_unchanged() {
    check_text("config.toml", &rfslam(&["config", "--print"]));
    for p in ["common", "anchored", "unknown"] {
        check_text(
            &format!("config_{p}.toml"),
            &rfslam(&["config", "--print", "--protocol", p]),
        );
    }
}

/// FNV-1a, 64 bits.
fn fnv(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The file's tokens with numbers at 9 significant digits; JSON without times; text without its
/// `time (s)` line.
fn normalized(path: &Path, root: &Path) -> String {
    // The run names its input; where the checkout lives must not matter.
    let text = std::fs::read_to_string(path)
        .unwrap()
        .replace(root.to_str().unwrap(), "$ROOT");
    let text = if path.extension().is_some_and(|e| e == "json") {
        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        drop_times(&mut v);
        v.to_string()
    } else {
        text.lines()
            .filter(|l| !l.starts_with("time (s)"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    let mut out = String::new();
    let mut token = String::new();
    let flush = |token: &mut String, out: &mut String| {
        match token.parse::<f64>() {
            Ok(v) if token.chars().any(|c| c.is_ascii_digit()) => out.push_str(&format!("{v:.8e}")),
            _ => out.push_str(token),
        }
        token.clear();
    };
    for c in text.chars() {
        if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '+') {
            token.push(c);
        } else {
            flush(&mut token, &mut out);
            out.push(c);
        }
    }
    flush(&mut token, &mut out);
    out
}

fn drop_times(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            // Times, and what changes with the machine or the commit.
            m.retain(|k, _| {
                !(k.contains("seconds")
                    || ["times", "started_at", "finished_at", "host", "git_commit"]
                        .contains(&k.as_str()))
            });
            m.values_mut().for_each(drop_times);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(drop_times),
        _ => {}
    }
}

fn digests(dir: &Path, root: &Path) -> BTreeMap<String, u64> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                let rel = p.strip_prefix(dir).unwrap().to_string_lossy().into_owned();
                out.insert(rel, fnv(normalized(&p, root).into_bytes()));
            }
        }
    }
    out
}

fn check_run(name: &str, sim_args: &[&str]) {
    let dir = common::scratch(&format!("golden_{name}"));
    let data = dir.join("data");
    common::simulate(&data, sim_args);
    let out = dir.join("out");
    common::run_rust(&data, &out);
    let text: String = digests(&out, &dir)
        .iter()
        .map(|(f, h)| format!("{f} {h:016x}\n"))
        .collect();
    check_text(&format!("{name}.digests"), &text);
}

#[test]
fn a_common_start_run_is_unchanged() {
    check_run(
        "run_common",
        &["--seed", "3", "--users", "3", "--duration", "120"],
    );
}

#[test]
fn an_anchored_run_is_unchanged() {
    check_run(
        "run_anchored",
        &[
            "--seed",
            "4",
            "--users",
            "6",
            "--duration",
            "60",
            "--start-anywhere",
        ],
    );
}
