//! The recipe of docs/BATCH.md on a real single-node Slurm cluster on localhost: an array of 3 shards
//! of `rfslam batch --shard auto --resume` over 6 generated datasets into one folder, then an
//! `afterany` job running `rfslam summarize`. The result must be what one local batch of the same list
//! gives: every trajectory byte for byte, `summary.csv` but for times and host.
//!
//! Needs root and Debian's `slurm-wlm` + `munge`; says SKIPPED otherwise, unless
//! `RFSLAM_REQUIRE_SLURM` is set (CI sets it, so CI cannot skip it).
mod common;

use common::slurm::{self, Cluster};

#[test]
fn an_array_job_of_shards_gives_what_one_batch_gives() {
    if !slurm::or_skip("an_array_job_of_shards_gives_what_one_batch_gives") {
        return;
    }
    // Short paths: munge's socket path must fit in a sockaddr_un.
    let dir = std::env::temp_dir().join(format!("rfslam-slurm-{}", std::process::id()));
    let cluster = Cluster::start(&dir);
    let data = dir.join("data");
    let names: Vec<String> = (0..6).map(|k| format!("floor{k}")).collect();
    for (k, n) in names.iter().enumerate() {
        let seed = (40 + k).to_string();
        let args = ["--seed", &seed, "--users", "3", "--duration", "200"];
        common::simulate(&data.join(n), &args);
    }
    let entries: Vec<_> = names.iter().map(|n| (n.clone(), data.join(n))).collect();
    let list_file = slurm::write_list(&dir, "datasets.list", &entries);

    let out = dir.join("out");
    let rfslam = common::rfslam_bin();
    let script = slurm::shard_script(&dir, &list_file, &out);
    let d = dir.display();
    let array = cluster.run(
        "/usr/bin/sbatch",
        &[
            "--parsable",
            "--array=0-2",
            "--cpus-per-task=1",
            &format!("--output={d}/shard-%a.log"),
            script.to_str().unwrap(),
        ],
    );
    let array = array.trim().split(';').next().unwrap().to_string();
    let summarize = format!("{} summarize {}", rfslam.display(), out.display());
    cluster.run(
        "/usr/bin/sbatch",
        &[
            "--wait",
            &format!("--dependency=afterany:{array}"),
            &format!("--output={d}/summarize.log"),
            "--wrap",
            &summarize,
        ],
    );
    let log = |f: &str| std::fs::read_to_string(dir.join(f)).unwrap_or_default();
    let shard_logs: String = (0..3).map(|k| log(&format!("shard-{k}.log"))).collect();
    // Each shard ran its own third, and nothing twice.
    assert_eq!(shard_logs.matches(" done\n").count(), 6, "{shard_logs}");
    for n in &names {
        assert!(
            out.join(n).join("report.json").is_file(),
            "{n}: {shard_logs}"
        );
    }
    assert!(
        out.join("summary.csv").is_file(),
        "{}",
        log("summarize.log")
    );

    let local = dir.join("local");
    let o = slurm::local_batch(&rfslam, &list_file, &local);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        slurm::trajectories(&out, &names),
        slurm::trajectories(&local, &names)
    );
    assert_eq!(
        slurm::summary_without_times(&out),
        slurm::summary_without_times(&local)
    );
    drop(cluster);
    std::fs::remove_dir_all(&dir).unwrap();
}
