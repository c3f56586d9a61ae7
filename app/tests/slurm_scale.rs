//! docs/BATCH.md's Slurm recipe at the scale it is for (issue 36): 120 generated buildings, small and
//! degenerate (one walk, no loops, no WiFi at all, no ground truth, and a few large ones), through a
//! real single-node Slurm array of 4 `rfslam batch --shard auto --resume` tasks. One task is cancelled
//! while it runs, the array is submitted again, and an `afterany` job runs `rfslam summarize`. Every
//! building must be done exactly once (or, without WiFi, fail with its cause), and the trajectories
//! must be what one local batch writes, byte for byte.
//!
//! Needs root and Debian's `slurm-wlm` + `munge`; says SKIPPED otherwise, unless
//! `RFSLAM_REQUIRE_SLURM` is set (CI sets it).
mod common;

use common::slurm::{self, Cluster};
use std::path::Path;
use std::time::{Duration, Instant};

/// What a generated building is.
#[derive(Clone, Copy, PartialEq, Debug)]
enum Kind {
    Small,
    OneWalk,
    /// Every reading of every user has a BSSID of its own: no two scans are alike, so no loop.
    NoLoops,
    /// No user heard any WiFi: a failure record naming the cause, not a run.
    NoWifi,
    NoGroundTruth,
    /// Four users for 15 minutes: slow enough that the task holding them is cancelled mid-run.
    Large,
}

/// Rewrites `user`'s `wifi.csv` (header `t,bssid,rss_dbm`), keeping its rows if `keep`, the BSSID of
/// row `k` made `f(bssid, k)`.
fn rewrite_wifi(user: &Path, keep: bool, f: impl Fn(&str, usize) -> String) {
    let path = user.join("wifi.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for (k, l) in lines.filter(|_| keep).enumerate() {
        let mut cols: Vec<String> = l.split(',').map(str::to_string).collect();
        cols[1] = f(&cols[1], k);
        out += &format!("{}\n", cols.join(","));
    }
    std::fs::write(&path, out).unwrap();
}

fn generate(dir: &Path, kind: Kind, seed: u64) {
    let seed = seed.to_string();
    let (users, duration) = match kind {
        Kind::OneWalk => ("1", "120"),
        Kind::Large => ("4", "900"),
        _ => ("2", "120"),
    };
    common::simulate(
        dir,
        &["--seed", &seed, "--users", users, "--duration", duration],
    );
    match kind {
        Kind::NoLoops => {
            for u in ["user1", "user2"] {
                rewrite_wifi(&dir.join(u), true, |_, k| {
                    format!(
                        "06:{:02x}:{:02x}:{:02x}:00:0{}",
                        k >> 16,
                        (k >> 8) & 255,
                        k & 255,
                        &u[4..]
                    )
                });
            }
        }
        Kind::NoWifi => {
            for u in ["user1", "user2"] {
                rewrite_wifi(&dir.join(u), false, |b, _| b.to_string());
            }
        }
        Kind::NoGroundTruth => {
            for u in ["user1", "user2"] {
                std::fs::remove_file(dir.join(u).join("ground_truth.csv")).unwrap();
            }
        }
        Kind::Small | Kind::OneWalk | Kind::Large => {}
    }
}

/// The 120 buildings in list order: the 4 large ones at positions 1, 5, 9, 13, so shard 1 of 4
/// (interleaved) holds them all.
fn buildings() -> Vec<(String, Kind)> {
    let mut rest: Vec<Kind> = [
        (Kind::OneWalk, 8),
        (Kind::NoLoops, 6),
        (Kind::NoWifi, 4),
        (Kind::NoGroundTruth, 2),
        (Kind::Small, 96),
    ]
    .iter()
    .flat_map(|&(k, n)| std::iter::repeat_n(k, n))
    .collect();
    let mut out = Vec::new();
    for i in 0..120 {
        let kind = if i % 4 == 1 && i < 16 {
            Kind::Large
        } else {
            rest.remove(0)
        };
        out.push((format!("b{i:03}"), kind));
    }
    out
}

#[test]
fn a_hundred_small_and_degenerate_buildings_end_once_each_through_a_cancelled_and_resubmitted_array(
) {
    if !slurm::or_skip("a_hundred_small_and_degenerate_buildings") {
        return;
    }
    let dir = std::env::temp_dir().join(format!("rfslam-scale-{}", std::process::id()));
    let cluster = Cluster::start(&dir);
    let data = dir.join("data");
    let list: Vec<(String, Kind)> = buildings();
    for (seed, (name, kind)) in list.iter().enumerate() {
        generate(&data.join(name), *kind, 1 + seed as u64);
    }
    let entries: Vec<_> = list
        .iter()
        .map(|(n, _)| (n.clone(), data.join(n)))
        .collect();
    let list_file = slurm::write_list(&dir, "buildings.list", &entries);

    let out = dir.join("out");
    let rfslam = common::rfslam_bin();
    let script = slurm::shard_script(&dir, &list_file, &out);
    let d = dir.display();
    let submit = |round: usize| {
        let id = cluster.run(
            "/usr/bin/sbatch",
            &[
                "--parsable",
                "--array=0-3",
                "--cpus-per-task=1",
                &format!("--output={d}/round{round}-shard-%a.log"),
                script.to_str().unwrap(),
            ],
        );
        id.trim().split(';').next().unwrap().to_string()
    };
    let log = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_default();

    // Round 1: cancel shard 1 (the large buildings) once it has finished one building and not all.
    let first = submit(1);
    let started = Instant::now();
    while log("round1-shard-1.log").matches(" done\n").count() == 0 {
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "shard 1 did not start: {}",
            cluster.logs()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    cluster.run("/usr/bin/scancel", &[&format!("{first}_1")]);
    // Wait for the whole first array to leave the queue.
    slurm::wait_for(&cluster, "the first array to end", || {
        cluster
            .client("/usr/bin/squeue")
            .args(["-h", "-j", &first])
            .output()
            .is_ok_and(|o| o.stdout.iter().all(|b| b.is_ascii_whitespace()))
    });
    let cut_short = log("round1-shard-1.log").matches(" done\n").count();
    assert!(
        cut_short < 30,
        "shard 1 was not cut short: {cut_short} done"
    );

    // Round 2: the same array again, then the summary after it.
    let second = submit(2);
    let summarize = format!("{} summarize {}", rfslam.display(), out.display());
    let waited = cluster
        .client("/usr/bin/sbatch")
        .args(["--wait", &format!("--dependency=afterany:{second}")])
        .arg(format!("--output={d}/summarize.log"))
        .args(["--wrap", &summarize])
        .output()
        .unwrap();
    // sbatch --wait exits with the job's status: summarize's 3, as some buildings failed.
    assert_eq!(
        waited.status.code(),
        Some(3),
        "{}{}",
        log("summarize.log"),
        cluster.logs()
    );
    let logs: String = (1..=2)
        .flat_map(|r| (0..4).map(move |k| format!("round{r}-shard-{k}.log")))
        .map(|f| log(&f))
        .collect();
    // Each building was done exactly once over both rounds. One with no WiFi fails in every round
    // (a resume retries failures: they may be passing, like a full disk) and is never done.
    for (name, kind) in &list {
        let done = logs.matches(&format!(" {name} done\n")).count();
        let failed = logs.matches(&format!(" {name} failed: ")).count();
        match kind {
            Kind::NoWifi => assert!(
                done == 0 && failed >= 1,
                "{name}: {done} done, {failed} failed"
            ),
            _ => assert_eq!((done, failed), (1, 0), "{name} ({kind:?}): done, failed"),
        }
    }
    assert_eq!(logs.matches(" done\n").count(), 116, "{logs}");

    // The summary read every report back: 116 ok, the 4 without WiFi failed with their cause.
    assert!(
        out.join("summary.csv").is_file(),
        "{}",
        log("summarize.log")
    );
    let mut r = csv::Reader::from_path(out.join("summary.csv")).unwrap();
    let header = r.headers().unwrap().clone();
    let col = |n: &str| header.iter().position(|h| h == n).unwrap();
    let rows: Vec<csv::StringRecord> = r.records().map(|x| x.unwrap()).collect();
    assert_eq!(rows.len(), 120);
    for (row, (name, kind)) in rows.iter().zip(&list) {
        assert_eq!(&row[col("dataset")], name);
        match kind {
            Kind::NoWifi => {
                assert_eq!(&row[col("status")], "failed");
                assert!(row[col("error")].contains("WiFi"), "{:?}", row);
            }
            _ => assert_eq!(&row[col("status")], "ok", "{name} ({kind:?}): {row:?}"),
        }
        if *kind == Kind::NoLoops {
            let loops = (&row[col("fingerprint_loops")], &row[col("turning_loops")]);
            assert_eq!(loops, ("0", "0"), "{name}");
        }
        if *kind == Kind::NoGroundTruth {
            assert_eq!(&row[col("estimate_rmse")], "", "{name}");
        }
    }
    // The lock files stay, empty and hidden: removing one that another process may have opened would
    // let two processes hold "the" lock of one building (docs/BATCH.md).
    for (name, _) in &list {
        let lock = out.join(format!(".{name}.lock"));
        assert_eq!(
            std::fs::metadata(&lock).map(|m| m.len()).ok(),
            Some(0),
            "{name}"
        );
    }

    // One local batch of the same list writes the same trajectories.
    let local = dir.join("local");
    let o = slurm::local_batch(&rfslam, &list_file, &local);
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let done: Vec<String> = (list.iter())
        .filter(|(_, k)| *k != Kind::NoWifi)
        .map(|(n, _)| n.clone())
        .collect();
    let (slurm, local) = (
        slurm::trajectories(&out, &done),
        slurm::trajectories(&local, &done),
    );
    assert_eq!(slurm.len(), local.len());
    for (a, b) in slurm.iter().zip(&local) {
        assert!(a == b, "{} differs from the local batch's", a.0);
    }
    assert_eq!(
        slurm::summary_without_times(&out),
        slurm::summary_without_times(&dir.join("local"))
    );
    drop(cluster);
    std::fs::remove_dir_all(&dir).unwrap();
}
