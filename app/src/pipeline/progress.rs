//! Progress per stage: bars on a terminal, or one line per stage for logs (under Slurm, nohup or a
//! pipe), or nothing.
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How a run shows its progress.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum Progress {
    /// Nothing.
    #[default]
    Quiet,
    /// A spinner per stage on a terminal.
    Terminal,
    /// One line per stage on stderr, `TIME LABEL STAGE SECONDS s`; `verbose` adds the solver's
    /// iterations.
    Lines {
        /// What each line names the run by.
        label: String,
        /// Also log the solver's iterations.
        verbose: bool,
    },
}

impl Progress {
    /// Bars on a terminal, else lines labelled `label`.
    pub fn for_stderr(label: &str, verbose: bool) -> Self {
        use std::io::IsTerminal;
        if std::io::stderr().is_terminal() {
            Progress::Terminal
        } else {
            Progress::Lines {
                label: label.to_string(),
                verbose,
            }
        }
    }

    /// Logs one line (in `Lines` mode): `TIME LABEL WHAT`.
    pub fn line(&self, what: &str) {
        if let Progress::Lines { label, .. } = self {
            eprintln!(
                "{} {label} {what}",
                crate::pipeline::provenance::rfc3339(std::time::SystemTime::now())
            );
        }
    }

    /// Shows a step between stages, such as a seeded run's round: a line on a terminal too.
    pub fn step(&self, what: &str) {
        match self {
            Progress::Quiet => {}
            Progress::Terminal => eprintln!("{what}"),
            Progress::Lines { .. } => self.line(what),
        }
    }

    /// Whether the solver's iterations are wanted.
    pub fn verbose(&self) -> bool {
        matches!(self, Progress::Lines { verbose: true, .. })
    }
}

pub(crate) struct Stage {
    bar: Option<ProgressBar>,
}

impl Stage {
    pub fn start(show: bool, name: &str) -> Self {
        if !show {
            return Stage { bar: None };
        }
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg} {elapsed_precise}")
                .expect("valid template"),
        );
        bar.set_message(name.to_string());
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        Stage { bar: Some(bar) }
    }

    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish();
        }
    }
}

/// Items finished out of a total (`done/total`, elapsed, estimated time left) on a terminal; nothing
/// otherwise. Ticks may come from any thread.
pub(crate) struct Counter {
    bar: Option<ProgressBar>,
}

impl Counter {
    pub fn start(show: bool, name: &str, total: usize) -> Self {
        if !show {
            return Counter { bar: None };
        }
        let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{msg} {bar:30} {pos}/{len} {elapsed_precise} (eta {eta})",
            )
            .expect("valid template"),
        );
        bar.set_message(name.to_string());
        Counter { bar: Some(bar) }
    }

    pub fn tick(&self) {
        if let Some(b) = &self.bar {
            b.inc(1);
        }
    }

    pub fn finish(self) {
        if let Some(b) = self.bar {
            b.finish();
        }
    }
}
