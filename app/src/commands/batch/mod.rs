//! `rfslam batch`: many datasets into one folder, a folder each (`OUT/NAME/`, as `rfslam run` writes
//! it), each written whole and renamed into place when done ([`store`]); killed at any moment, a batch
//! loses only the datasets in flight, and `--resume` skips those done with the same input, options and
//! version. Datasets come from paths or a list file, optionally one shard of it for array jobs
//! ([`list`]); the summary is rebuilt from whatever run folders the folder holds ([`summary`]).
pub mod list;
pub mod store;
pub mod summary;

pub use list::{entries, names, read_list, Entry, Shard};
pub use summary::{collect, Row, Status};

use crate::config::Config;
use crate::dataset::{ilc::IlcOptions, Dataset};
use crate::error::{Error, Result};
use crate::pipeline::provenance::{config_hash, input_fingerprint, Provenance};
use crate::pipeline::{self, progress::Progress, PipelineOptions};
use crate::run_folder::WriteOptions;
use crate::stages::model::VarianceModel;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

const SKIPPED: &str = "skipped: done with the same input, options and version";

/// What to run with.
#[derive(Clone, Debug, Default)]
pub struct BatchOptions {
    /// The configuration every dataset is run with.
    pub config: Config,
    /// One variance model for every dataset instead of training on each.
    pub model: Option<VarianceModel>,
    /// Datasets run at once (each run is parallel inside too); at least 1.
    pub jobs: usize,
    /// Skip datasets done with the same input, options and version; rerun the others.
    pub resume: bool,
    /// Count the datasets done on a terminal; without one, a line per dataset and stage.
    pub progress: bool,
    /// With lines: the solver's iterations too.
    pub verbose: bool,
    /// What each run folder holds.
    pub write: WriteOptions,
}

/// How a batch went.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outcome {
    /// Run here, in order of finishing.
    pub done: Vec<String>,
    /// Done before with the same input, options and version (`--resume`).
    pub skipped: Vec<String>,
    /// Failed here, with the error.
    pub failed: Vec<(String, String)>,
    /// Held by another process (another shard or batch on the same folder).
    pub busy: Vec<String>,
}

/// The provenance the work of `entry` under `opts` would have, as far as a resume compares it.
fn planned(entry: &Entry, opts: &BatchOptions) -> Result<Provenance> {
    Ok(Provenance {
        version: crate::pipeline::provenance::version().into(),
        options_hash: config_hash(&opts.config),
        input_fingerprint: input_fingerprint(&entry.input)?,
        ..Default::default()
    })
}

/// Whether `entry` is done in `out` as `opts` would do it now; `Some(differences)` when a report is
/// there but differs. `planned_work` caches the planned provenance: its input hash reads every file.
fn resume_state(
    out: &Path,
    entry: &Entry,
    opts: &BatchOptions,
    planned_work: &mut Option<Provenance>,
) -> Result<std::result::Result<(), Vec<&'static str>>> {
    let report = out.join(&entry.name).join("report.json");
    let Ok(text) = std::fs::read_to_string(&report) else {
        return Ok(Err(Vec::new()));
    };
    #[derive(serde::Deserialize)]
    struct Recorded {
        #[serde(default)]
        provenance: Provenance,
    }
    let recorded: Recorded = match serde_json::from_str(&text) {
        Ok(r) => r,
        Err(_) => return Ok(Err(vec!["report (unreadable)"])),
    };
    let now = match planned_work {
        Some(p) => p,
        None => planned_work.insert(planned(entry, opts)?),
    };
    Ok(if recorded.provenance.same_work(now) {
        Ok(())
    } else {
        Err(recorded.provenance.differences(now))
    })
}

/// Reads, runs and writes one dataset into `dir`; `planned` is its provenance when a resume check
/// computed it (so the input is not hashed twice).
fn run_one(
    entry: &Entry,
    dir: &Path,
    opts: &BatchOptions,
    planned: Option<&Provenance>,
) -> Result<()> {
    let ds = Dataset::open(&entry.input, &IlcOptions::default())?;
    let progress = if opts.progress {
        Progress::Quiet
    } else {
        Progress::Lines {
            label: entry.name.clone(),
            verbose: opts.verbose,
        }
    };
    let popts = PipelineOptions {
        config: opts.config.clone(),
        model: opts.model.clone(),
        progress,
        input_fingerprint: planned.map(|p| (entry.input.clone(), p.input_fingerprint.clone())),
        ..Default::default()
    };
    let r = pipeline::run(&ds, &popts)?;
    crate::run_folder::write_run_into(&r, &ds, dir, &opts.write)?;
    // What `rfslam run` prints to the terminal goes beside the outputs here.
    let warnings: Vec<&String> = ds.warnings.iter().chain(&r.warnings).collect();
    if !warnings.is_empty() {
        let path = dir.join("warnings.txt");
        let text: String = warnings.iter().map(|w| format!("{w}\n")).collect();
        std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    }
    Ok(())
}

/// The in-flight state a stop reads: which datasets are being written where.
#[derive(Default)]
struct State {
    in_flight: std::collections::BTreeMap<String, PathBuf>,
    stopping: bool,
    outcome: Outcome,
}

/// Stops a batch on SIGTERM or SIGINT: says what finished and what did not, removes the folders in
/// flight and exits with 128 + the signal (143, 130). Slurm sends SIGTERM at a job's time limit.
fn watch_signals(state: &'static Mutex<State>, all: Vec<String>) -> Result<()> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = signal_hook::iterator::Signals::new([SIGTERM, SIGINT])
        .map_err(|e| Error::Invalid(format!("cannot watch for signals: {e}")))?;
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let mut s = state.lock().unwrap_or_else(|p| p.into_inner());
            s.stopping = true;
            for dir in s.in_flight.values() {
                // Moved aside first, so its run, which may still be writing, cannot add to it.
                let mut aside = dir.clone().into_os_string();
                aside.push(".stopped");
                if std::fs::rename(dir, &aside).is_ok() {
                    let _ = std::fs::remove_dir_all(&aside);
                }
            }
            let finished: BTreeSet<&String> =
                s.outcome.done.iter().chain(&s.outcome.skipped).collect();
            let name = if sig == SIGTERM { "SIGTERM" } else { "SIGINT" };
            eprintln!(
                "rfslam: {name}: stopping; finished: {} of {}{}; not finished: {}",
                finished.len(),
                all.len(),
                if s.outcome.done.is_empty() {
                    String::new()
                } else {
                    format!(
                        " ({} run here: {})",
                        s.outcome.done.len(),
                        s.outcome.done.join(" ")
                    )
                },
                all.iter()
                    .filter(|n| !finished.contains(n))
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(" ")
            );
            std::process::exit(128 + sig);
        }
    });
    Ok(())
}

/// Runs `entries` into `out`. Without `resume`, `out` must hold none of their results. Fails only
/// when `out` cannot be used: a dataset's failure (or a panic in its run) is recorded as
/// `OUT/NAME.failed.json` and in the outcome.
pub fn run_batch(entries: &[Entry], opts: &BatchOptions, out: &Path) -> Result<Outcome> {
    if entries.is_empty() {
        return Err(Error::Invalid("batch: no dataset given".into()));
    }
    let store = store::Store::open(out)?;
    if !opts.resume {
        let there: Vec<&str> = entries
            .iter()
            .filter(|e| store.done_dir(&e.name).exists() || store.failed_file(&e.name).exists())
            .map(|e| e.name.as_str())
            .collect();
        if !there.is_empty() {
            return Err(Error::Invalid(format!(
                "{} already holds results of {} (give --resume to keep those done with the same input, options and version, or choose another --out)",
                out.display(),
                there.join(" ")
            )));
        }
    }
    for name in store.clean_up()? {
        eprintln!("rfslam: removed {name}'s unfinished results of a run that was stopped");
    }
    static STATE: std::sync::OnceLock<Mutex<State>> = std::sync::OnceLock::new();
    let state = STATE.get_or_init(Default::default);
    *state.lock().unwrap_or_else(|p| p.into_inner()) = State::default();
    watch_signals(state, entries.iter().map(|e| e.name.clone()).collect())?;
    let next = AtomicUsize::new(0);
    let counter = crate::pipeline::progress::Counter::start(opts.progress, "batch", entries.len());
    let log = |line: String| {
        if !opts.progress {
            eprintln!(
                "{} {line}",
                crate::pipeline::provenance::rfc3339(std::time::SystemTime::now())
            );
        }
    };
    // A dataset this process will not run: said, recorded in the outcome's `list`, counted.
    let settle = |name: &str, why: &str, list: fn(&mut Outcome) -> &mut Vec<String>| {
        log(format!("{name} {why}"));
        list(&mut state.lock().unwrap_or_else(|p| p.into_inner()).outcome).push(name.into());
        counter.tick();
    };
    let results: Vec<Result<()>> = std::thread::scope(|s| {
        let workers: Vec<_> = (0..opts.jobs.clamp(1, entries.len()))
            .map(|_| {
                s.spawn(|| -> Result<()> {
                    loop {
                        let k = next.fetch_add(1, Ordering::SeqCst);
                        if k >= entries.len() || state.lock().map(|s| s.stopping).unwrap_or(true) {
                            return Ok(());
                        }
                        let e = &entries[k];
                        let mut planned_work = None;
                        if opts.resume {
                            match resume_state(out, e, opts, &mut planned_work)? {
                                Ok(()) => {
                                    settle(&e.name, SKIPPED, |o| &mut o.skipped);
                                    continue;
                                }
                                Err(why) if !why.is_empty() => {
                                    log(format!(
                                        "{} rerun: its results differ in {}",
                                        e.name,
                                        why.join(", ")
                                    ));
                                }
                                Err(_) => {}
                            }
                        }
                        let Some(claim) = store.claim(&e.name)? else {
                            settle(&e.name, "left: another process is running it", |o| {
                                &mut o.busy
                            });
                            continue;
                        };
                        // Another process may have finished it between the check and the claim.
                        if opts.resume && resume_state(out, e, opts, &mut planned_work)?.is_ok() {
                            settle(&e.name, SKIPPED, |o| &mut o.skipped);
                            continue;
                        }
                        // Under the state's lock, so a stop sees the folder it must remove.
                        let dir = {
                            let mut st = state.lock().unwrap_or_else(|p| p.into_inner());
                            if st.stopping {
                                return Ok(());
                            }
                            let dir = claim.start()?;
                            st.in_flight.insert(e.name.clone(), dir.clone());
                            dir
                        };
                        log(format!("{} started", e.name));
                        let started = std::time::SystemTime::now();
                        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                            run_one(e, &dir, opts, planned_work.as_ref())
                        }))
                        .unwrap_or_else(|_| {
                            Err(Error::Invalid(format!(
                                "{}: internal error (a panic, please report it)",
                                e.input.display()
                            )))
                        });
                        // Committed under the state's lock, so a stop sees it either done or in flight.
                        let mut st = state.lock().unwrap_or_else(|p| p.into_inner());
                        if st.stopping {
                            return Ok(());
                        }
                        st.in_flight.remove(&e.name);
                        match result {
                            Ok(()) => {
                                claim.commit()?;
                                st.outcome.done.push(e.name.clone());
                                drop(st);
                                log(format!("{} done", e.name));
                            }
                            Err(err) => {
                                let failure = summary::Failure {
                                    name: e.name.clone(),
                                    input: e.input.display().to_string(),
                                    error: err.to_string(),
                                    provenance: Provenance {
                                        started_at: crate::pipeline::provenance::rfc3339(started),
                                        finished_at: crate::pipeline::provenance::rfc3339(
                                            std::time::SystemTime::now(),
                                        ),
                                        host: crate::pipeline::provenance::host(),
                                        backend: opts.config.solver.backend.clone(),
                                        git_commit: crate::pipeline::provenance::git_commit()
                                            .into(),
                                        ..match planned_work.clone() {
                                            Some(p) => p,
                                            None => planned(e, opts).unwrap_or_default(),
                                        }
                                    },
                                };
                                claim.fail(
                                    &serde_json::to_string_pretty(&failure)
                                        .expect("a failure serialises"),
                                )?;
                                st.outcome.failed.push((e.name.clone(), err.to_string()));
                                drop(st);
                                log(format!("{} failed: {err}", e.name));
                            }
                        }
                        counter.tick();
                    }
                })
            })
            .collect();
        workers
            .into_iter()
            .map(|w| {
                w.join()
                    .unwrap_or_else(|_| Err(Error::Invalid("batch: a worker panicked".into())))
            })
            .collect()
    });
    counter.finish();
    results.into_iter().collect::<Result<Vec<()>>>()?;
    let st = state.lock().unwrap_or_else(|p| p.into_inner());
    Ok(st.outcome.clone())
}
