//! The stage table: every timed stage is one row, which gives it its slot in `StageTimes` (and so its
//! key in report.json) and the name progress shows. Adding a stage is a row here, a file of its own and
//! its call in `run`.
use super::progress::{self, Stage};
use crate::config::Config;
use crate::pipeline::diagnostics::Diagnostics;
use serde::Serialize;
use std::time::Instant;

macro_rules! stage_table {
    ($($(#[$doc:meta])* $step:ident => $key:ident, $label:expr;)*) => {
        /// The timed stages, in the order they run.
        #[derive(Clone, Copy)]
        pub(super) enum Step {
            $($step,)*
        }

        /// Seconds per stage (the paper's "computational time" table has training, loop detection,
        /// turning matching and optimisation).
        #[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
        // A stage added later reads as 0 s from older reports.
        #[serde(default)]
        pub struct StageTimes {
            $($(#[$doc])* pub $key: f64,)*
            /// The whole run, s.
            pub total: f64,
        }

        impl Step {
            /// The name shown on a terminal and in logs; none for the stages too quick to show.
            fn label(self) -> Option<&'static str> {
                match self {
                    $(Step::$step => $label,)*
                }
            }

            fn slot(self, times: &mut StageTimes) -> &mut f64 {
                match self {
                    $(Step::$step => &mut times.$key,)*
                }
            }
        }
    };
}

stage_table! {
    /// Dead reckoning the walks into tracks, s.
    Motion => motion, Some("motion");
    /// Reading each node's fingerprint, s.
    Fingerprints => fingerprints, Some("fingerprints");
    /// Training the variance model (or taking the one given), s.
    Training => training, Some("model training");
    /// Aligning the tracks' frames (`frames.enabled`), s.
    Frames => frames, Some("frame alignment");
    /// Placing the walks (unknown starts), s.
    Placement => placement, Some("placement");
    /// Finding the loop candidates, s.
    LoopDetection => loop_detection, Some("loop detection");
    /// Detecting turns and making the candidates loops, turning or fingerprint ones, s.
    TurningMatching => turning_matching, Some("turning matching");
    /// Building the pose graph, s.
    Graph => graph, None;
    /// Solving the graph, s.
    Optimization => optimization, Some("optimization");
    /// Testing the solve on held-out loops (`trust.enabled`), s.
    Trust => trust, Some("trust check");
    /// Matching the walks on the floor plan and solving again (`floor_plan.path`), s.
    FloorPlan => floor_plan, Some("floor plan");
    /// The walk refit after the solve (`refit.enabled`), s.
    Refit => refit, Some("walk refit");
    /// Placing the walks with no waypoint on the anchored walks' map (`start.unanchored`), or under
    /// unknown starts those the pair offsets left out on the placed walks' map, s.
    Localization => localization, Some("localisation");
    /// Evaluating against the ground truth, s.
    Evaluation => evaluation, None;
}

/// Times the stages, shows each one's progress and collects the warnings, in the order they arise.
pub(super) struct Stages {
    progress: progress::Progress,
    times: StageTimes,
    started: Instant,
    pub warnings: Diagnostics,
}

impl Stages {
    pub fn start(progress: &progress::Progress) -> Self {
        Stages {
            progress: progress.clone(),
            times: StageTimes::default(),
            started: Instant::now(),
            warnings: Diagnostics::default(),
        }
    }

    /// Runs `f` as `step`: shown on a terminal, timed, given the warnings to add to.
    pub fn run<T>(&mut self, step: Step, f: impl FnOnce(&mut Diagnostics) -> T) -> T {
        let terminal = self.progress == progress::Progress::Terminal;
        let stage = step.label().map(|n| Stage::start(terminal, n));
        let t = Instant::now();
        let out = f(&mut self.warnings);
        let seconds = t.elapsed().as_secs_f64();
        *step.slot(&mut self.times) = seconds;
        if let Some(stage) = stage {
            stage.finish();
        }
        if let Some(name) = step.label() {
            self.progress.line(&format!("{name} {seconds:.3} s"));
        }
        out
    }

    /// Runs `f` as `step` when `on`: an optional stage.
    pub fn run_if<T>(
        &mut self,
        on: bool,
        step: Step,
        f: impl FnOnce(&mut Diagnostics) -> T,
    ) -> Option<T> {
        on.then(|| self.run(step, f))
    }

    /// With `-v` in logs: the solver's iteration table, a line per iteration.
    pub fn iterations(&self, summary: &rfslam_graph::optimizers::SolveSummary) {
        if self.progress.verbose() {
            for line in summary.iteration_table().lines() {
                self.progress.line(&format!("solver {line}"));
            }
        }
    }

    /// The seconds per stage and in all, and the notes and warnings (notes are what a stage the
    /// protocol turned on, not `given`, could not do).
    pub fn finish(self, given: &Config) -> (StageTimes, Vec<String>, Vec<String>) {
        let mut times = self.times;
        times.total = self.started.elapsed().as_secs_f64();
        let (notes, warnings) = self.warnings.split(given);
        (times, notes, warnings)
    }
}
