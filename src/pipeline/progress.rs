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
