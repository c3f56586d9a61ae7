//! Progress per stage on a terminal; silent otherwise (indicatif draws nothing when stderr is not a tty).
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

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
