//! A real single-node Slurm cluster on localhost for the batch tests (docs/BATCH.md's recipe): munged,
//! slurmctld and slurmd started in the foreground with state under a temporary folder, stopped by
//! their process ids when dropped; and what the tests compare.
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

extern "C" {
    fn geteuid() -> u32;
    fn kill(pid: i32, sig: i32) -> i32;
}

const BINARIES: [&str; 7] = [
    "/usr/sbin/munged",
    "/usr/sbin/mungekey",
    "/usr/sbin/slurmctld",
    "/usr/sbin/slurmd",
    "/usr/bin/sbatch",
    "/usr/bin/squeue",
    "/usr/bin/sinfo",
];

/// Why Slurm cannot be started here, if it cannot.
pub fn cannot_start() -> Option<String> {
    // SAFETY: geteuid has no preconditions.
    if unsafe { geteuid() } != 0 {
        return Some("not root (slurmd and munged run as root here)".into());
    }
    BINARIES
        .iter()
        .find(|b| !Path::new(b).exists())
        .map(|b| format!("{b} is missing (apt-get install slurm-wlm munge)"))
}

/// The daemons this test started; stopped by their process ids when dropped, even on a failure.
pub struct Cluster {
    /// The cluster's folder: its state, logs and whatever the test puts there.
    pub dir: PathBuf,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for (_, d) in self.daemons.iter_mut().rev() {
            // SAFETY: kill(2) on a child of ours not yet waited for.
            unsafe { kill(d.id() as i32, 15) };
            let until = Instant::now() + Duration::from_secs(10);
            while Instant::now() < until && matches!(d.try_wait(), Ok(None)) {
                std::thread::sleep(Duration::from_millis(50));
            }
            let _ = d.kill();
            let _ = d.wait();
        }
    }
}

impl Cluster {
    pub fn client(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    pub fn run(&self, program: &str, args: &[&str]) -> String {
        let o = self.client(program).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{program} {args:?}: {}{}",
            String::from_utf8_lossy(&o.stderr),
            self.logs()
        );
        String::from_utf8(o.stdout).unwrap()
    }

    pub fn logs(&self) -> String {
        ["slurmctld.log", "slurmd.log", "munged.log"]
            .iter()
            .map(|f| {
                let text = std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
                let tail: Vec<&str> = text.lines().rev().take(15).collect();
                format!("\n--- {f} (last lines) ---\n{}", tail.join("\n"))
            })
            .collect()
    }

    /// munged, slurmctld and slurmd in the foreground, state under `dir`; waits for the node to be idle.
    pub fn start(dir: &Path) -> Cluster {
        let _ = std::fs::remove_dir_all(dir);
        for d in ["state", "spool", "munge"] {
            std::fs::create_dir_all(dir.join(d)).unwrap();
        }
        let host = String::from_utf8(Command::new("hostname").arg("-s").output().unwrap().stdout)
            .unwrap()
            .trim()
            .to_string();
        let socket = dir.join("munge/socket");
        let key = dir.join("munge/munge.key");
        let ok = Command::new("/usr/sbin/mungekey")
            .args(["--create", "--keyfile"])
            .arg(&key)
            .status()
            .unwrap();
        assert!(ok.success(), "mungekey failed");
        // Ports of this process's own, so a cluster left by someone else cannot answer.
        let port = 20000 + (std::process::id() % 20000) as u16;
        let d = dir.display();
        let conf = dir.join("slurm.conf");
        std::fs::write(
            &conf,
            format!(
                "ClusterName=rfslamtest\nSlurmctldHost={host}\nSlurmctldPort={port}\nSlurmdPort={}\n\
                 AuthType=auth/munge\nAuthInfo=socket={}\nCredType=cred/munge\n\
                 SlurmUser=root\nSlurmdUser=root\n\
                 StateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
                 SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
                 SlurmctldLogFile={d}/slurmctld.log\nSlurmdLogFile={d}/slurmd.log\n\
                 ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n\
                 SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\n\
                 MpiDefault=none\nReturnToService=2\nJobCompType=jobcomp/none\n\
                 AccountingStorageType=accounting_storage/none\nJobAcctGatherType=jobacct_gather/none\n\
                 SchedulerType=sched/backfill\n\
                 NodeName={host} CPUs=2 State=UNKNOWN\n\
                 PartitionName=test Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
                port + 1,
                socket.display()
            ),
        )
        .unwrap();
        let mut cluster = Cluster {
            dir: dir.to_path_buf(),
            conf: conf.clone(),
            daemons: Vec::new(),
        };
        let munged = Command::new("/usr/sbin/munged")
            .args(["--foreground", "--force"])
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--key-file={}", key.display()))
            .arg(format!("--pid-file={d}/munge/munged.pid"))
            .arg(format!("--log-file={d}/munged.log"))
            .arg(format!("--seed-file={d}/munge/seed"))
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        cluster.daemons.push(("munged", munged));
        wait_for(&cluster, "munged's socket", || socket.exists());
        for daemon in ["/usr/sbin/slurmctld", "/usr/sbin/slurmd"] {
            let child = Command::new(daemon)
                .args(["-D", "-f"])
                .arg(&conf)
                .env("SLURM_CONF", &conf)
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            cluster.daemons.push((daemon, child));
        }
        wait_for(&cluster, "an idle node", || {
            cluster
                .client("/usr/bin/sinfo")
                .args(["-h", "-o", "%T"])
                .output()
                .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        cluster
    }
}

pub fn wait_for(cluster: &Cluster, what: &str, mut ready: impl FnMut() -> bool) {
    let start = Instant::now();
    while !ready() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "waited 120 s for {what}{}",
            cluster.logs()
        );
        std::thread::sleep(Duration::from_millis(200));
    }
}

/// Every trajectory file under `out`, by relative path.
pub fn trajectories(out: &Path, names: &[String]) -> Vec<(String, Vec<u8>)> {
    let mut v = Vec::new();
    for n in names {
        for e in std::fs::read_dir(out.join(n).join("trajectories")).unwrap() {
            let p = e.unwrap().path();
            let rel = format!("{n}/{}", p.file_name().unwrap().to_string_lossy());
            v.push((rel, std::fs::read(&p).unwrap()));
        }
    }
    v.sort();
    v
}

/// `summary.csv` without the columns of times and host.
pub fn summary_without_times(out: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(out.join("summary.csv")).unwrap();
    let header = r.headers().unwrap().clone();
    let keep: Vec<usize> = (0..header.len())
        .filter(|&i| !["seconds", "host", "started_at", "finished_at"].contains(&&header[i]))
        .collect();
    let mut rows = vec![keep.iter().map(|&i| header[i].to_string()).collect()];
    for rec in r.records() {
        let rec = rec.unwrap();
        rows.push(keep.iter().map(|&i| rec[i].to_string()).collect());
    }
    rows
}

/// `DIR/FILE`, a batch list of `NAME<TAB>PATH` lines.
pub fn write_list(dir: &Path, file: &str, entries: &[(String, PathBuf)]) -> PathBuf {
    let text: String = (entries.iter())
        .map(|(name, path)| format!("{name}\t{}\n", path.display()))
        .collect();
    let list = dir.join(file);
    std::fs::write(&list, text).unwrap();
    list
}

/// `DIR/shard.sh`, docs/BATCH.md's array task: `rfslam batch --list LIST --shard auto --out OUT
/// --resume` (the Rust backend).
pub fn shard_script(dir: &Path, list: &Path, out: &Path) -> PathBuf {
    let script = dir.join("shard.sh");
    std::fs::write(
        &script,
        format!(
            "#!/bin/sh\nexec {} batch --list {} --shard auto --out {} --resume --backend rust\n",
            super::rfslam_bin().display(),
            list.display(),
            out.display()
        ),
    )
    .unwrap();
    script
}

/// Skips (saying so) when Slurm cannot start here, unless `RFSLAM_REQUIRE_SLURM` is set (CI sets it):
/// then it is a failure.
pub fn or_skip(test: &str) -> bool {
    match cannot_start() {
        None => true,
        Some(why) => {
            assert!(
                std::env::var_os("RFSLAM_REQUIRE_SLURM").is_none(),
                "RFSLAM_REQUIRE_SLURM is set but Slurm cannot start: {why}"
            );
            eprintln!("SKIPPED {test}: {why}");
            false
        }
    }
}

/// `rfslam batch --list LIST --out OUT --backend rust` on this machine, outside Slurm: the reference
/// the cluster's trajectories are compared with.
pub fn local_batch(rfslam: &Path, list: &Path, out: &Path) -> std::process::Output {
    Command::new(rfslam)
        .args(["batch", "--list"])
        .arg(list)
        .arg("--out")
        .arg(out)
        .args(["--backend", "rust"])
        .output()
        .unwrap()
}
