//! `rfslam batch` under faults: killed by SIGTERM or SIGKILL at several moments then resumed, it ends
//! with the uninterrupted run's results, redoing no finished dataset and losing none; two batches on one
//! folder at once leave it whole; a failed dataset exits 3 and leaves its error.
mod common;

use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Eight small generated buildings (walks of a few minutes), shared by the tests of this file.
fn datasets() -> (PathBuf, PathBuf) {
    static MADE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _made = MADE.lock().unwrap_or_else(|p| p.into_inner());
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("batch_datasets");
    let list = dir.join("list.txt");
    // Made once per test process: the simulator may have changed since an earlier build.
    static FRESH: std::sync::Once = std::sync::Once::new();
    FRESH.call_once(|| {
        let _ = std::fs::remove_file(&list);
    });
    if !list.is_file() {
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let mut text = String::new();
        for k in 0..8 {
            let name = format!("building{k}");
            common::simulate(
                &dir.join(&name),
                &[
                    "--seed",
                    &(k + 20).to_string(),
                    "--users",
                    "3",
                    "--duration",
                    "300",
                ],
            );
            text += &format!("{name}\n");
        }
        std::fs::write(&list, text).unwrap();
    }
    (dir, list)
}

fn batch(list: &Path, out: &Path, extra: &[&str]) -> Command {
    let mut c = Command::new(common::rfslam_bin());
    c.arg("batch")
        .arg("--list")
        .arg(list)
        .arg("--out")
        .arg(out)
        .args(["--backend", "rust"])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// The datasets done in `out` (their folders).
fn done(out: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(out)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .filter(|e| !e.file_name().to_string_lossy().starts_with('.'))
                .filter(|e| e.path().join("report.json").is_file())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Every trajectory file of every dataset, by relative path.
fn trajectories(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for d in done(out) {
        let t = out.join(&d).join("trajectories");
        for e in std::fs::read_dir(&t).unwrap() {
            let p = e.unwrap().path();
            v.push((
                format!("{d}/{}", p.file_name().unwrap().to_string_lossy()),
                std::fs::read(&p).unwrap(),
            ));
        }
    }
    v.sort();
    v
}

/// An uninterrupted batch of the list, run once per test process (never reused from an earlier build).
fn reference(list: &Path) -> PathBuf {
    static MADE: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    MADE.get_or_init(|| {
        let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("batch_reference");
        let _ = std::fs::remove_dir_all(&out);
        let o = batch(list, &out, &[]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        out
    })
    .clone()
}

/// Starts a batch, waits until `ready(out)` holds, sends `signal`; returns the exit status and stderr.
fn kill_when(
    list: &Path,
    out: &Path,
    signal: i32,
    ready: impl Fn(&Path) -> bool,
) -> (std::process::ExitStatus, String) {
    let mut child = batch(list, out, &[]).spawn().unwrap();
    let start = Instant::now();
    while !ready(out) {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "the moment never came"
        );
        if let Ok(Some(status)) = child.try_wait() {
            panic!("the batch ended before the moment: {status}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: kill(2) on a child we spawned and have not waited for.
    unsafe { libc_kill(child.id() as i32, signal) };
    let o = child.wait_with_output().unwrap();
    (o.status, String::from_utf8_lossy(&o.stderr).into_owned())
}

extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

const SIGKILL: i32 = 9;
const SIGTERM: i32 = 15;

fn in_flight(out: &Path) -> bool {
    std::fs::read_dir(out).is_ok_and(|r| {
        r.filter_map(|e| e.ok())
            .any(|e| e.file_name().to_string_lossy().contains(".partial"))
    })
}

#[test]
fn a_killed_batch_resumes_to_the_uninterrupted_result() {
    let (_, list) = datasets();
    let reference = reference(&list);
    let want = trajectories(&reference);
    assert_eq!(done(&reference).len(), 8);
    // Moments: after k datasets are done, and while one is being written.
    let moments: Vec<(i32, Option<usize>)> = vec![
        (SIGTERM, Some(1)),
        (SIGTERM, Some(5)),
        (SIGTERM, None),
        (SIGKILL, Some(2)),
        (SIGKILL, Some(6)),
        (SIGKILL, None),
    ];
    for (i, (signal, after)) in moments.into_iter().enumerate() {
        let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("batch_killed_{i}"));
        let _ = std::fs::remove_dir_all(&out);
        let (status, stderr) = kill_when(&list, &out, signal, |o| match after {
            Some(k) => done(o).len() >= k,
            None => done(o).len() >= 3 && in_flight(o),
        });
        match signal {
            SIGTERM => {
                assert_eq!(status.code(), Some(143), "{stderr}");
                assert!(stderr.contains("SIGTERM: stopping; finished:"), "{stderr}");
                assert!(
                    !in_flight(&out),
                    "a stopped batch leaves nothing half written"
                );
            }
            _ => assert_eq!(status.signal(), Some(SIGKILL)),
        }
        let before = done(&out);
        assert!(before.len() < 8, "killed too late: {before:?}");
        // Only whole datasets are there: each as the reference has it.
        for d in &before {
            assert!(
                out.join(d).join("summary.txt").is_file(),
                "{d} is not whole"
            );
        }
        let o = batch(&list, &out, &["--resume"]).output().unwrap();
        let log = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{log}");
        let skipped = log.matches("skipped: done with the same input").count();
        let started = log.matches(" started").count();
        assert_eq!(skipped, before.len(), "every finished dataset kept: {log}");
        assert_eq!(started, 8 - before.len(), "every other one run once: {log}");
        assert_eq!(trajectories(&out), want, "moment {i}");
        assert!(!in_flight(&out));
        assert!(out.join("summary.csv").is_file());
    }
}

#[test]
fn two_batches_on_one_folder_share_it() {
    let (_, list) = datasets();
    let want = trajectories(&reference(&list));
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("batch_twice");
    let _ = std::fs::remove_dir_all(&out);
    let a = batch(&list, &out, &["--resume"]).spawn().unwrap();
    let b = batch(&list, &out, &["--resume"]).spawn().unwrap();
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    let logs = format!(
        "{}{}",
        String::from_utf8_lossy(&a.stderr),
        String::from_utf8_lossy(&b.stderr)
    );
    assert!(a.status.success() && b.status.success(), "{logs}");
    // Each dataset run exactly once between them, the other skipping or leaving it.
    assert_eq!(logs.matches(" done\n").count(), 8, "{logs}");
    assert_eq!(trajectories(&out), want);
    assert!(!in_flight(&out));
}

#[test]
fn a_failed_dataset_exits_3_and_leaves_its_error() {
    let (dir, list) = datasets();
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("batch_failed");
    let _ = std::fs::remove_dir_all(&out);
    let bad = dir.join("empty_dataset");
    std::fs::create_dir_all(&bad).unwrap();
    let mixed = out.with_extension("list");
    std::fs::write(
        &mixed,
        format!(
            "{}\nbroken\t{}\n",
            dir.join("building0").display(),
            bad.display()
        ),
    )
    .unwrap();
    let o = batch(&mixed, &out, &[]).output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("1 of 2 datasets failed: broken"),
        "{stderr}"
    );
    let failed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("broken.failed.json")).unwrap())
            .unwrap();
    assert!(
        failed["error"].as_str().unwrap().contains("empty_dataset"),
        "{failed}"
    );
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(
        summary.contains("| broken | failed:") && summary.contains("1 done, 1 failed, 0 missing."),
        "{summary}"
    );
    // `summarize` says the same, and with a longer list names the missing.
    let longer = out.with_extension("long.list");
    std::fs::write(
        &longer,
        format!(
            "{}\nbroken\t{}\nnever\t/nowhere\n",
            dir.join("building0").display(),
            bad.display()
        ),
    )
    .unwrap();
    let s = Command::new(common::rfslam_bin())
        .args([
            "summarize",
            out.to_str().unwrap(),
            "--list",
            longer.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(s.status.code(), Some(3));
    let text = String::from_utf8_lossy(&s.stdout);
    assert!(
        text.contains("| never | missing") && text.contains("1 done, 1 failed, 1 missing."),
        "{text}"
    );
    // Shards of one list, run one after the other, write no summary and together do it all.
    let sharded = out.with_extension("shards");
    let _ = std::fs::remove_dir_all(&sharded);
    for k in 0..3 {
        let o = batch(&list, &sharded, &["--shard", &format!("{k}/3")])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(!sharded.join("summary.csv").exists());
        // The next shard would refuse a folder holding its own datasets' results, not the others'.
    }
    assert_eq!(done(&sharded).len(), 8);
}

#[test]
fn no_jobs_at_once_is_an_error_not_one() {
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("batch_no_jobs");
    let _ = std::fs::remove_dir_all(&out);
    let o = batch(Path::new("unused.list"), &out, &["--jobs", "0"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && !out.exists(), "{stderr}");
    assert!(
        stderr.contains("--jobs") && stderr.contains("at least 1"),
        "{stderr}"
    );
}
