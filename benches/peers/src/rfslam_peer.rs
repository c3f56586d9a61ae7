//! rfslam-graph itself: `optimizers::solve` (or `solve3`) timed whole (validation, gauge, initial guess,
//! minimiser).
use crate::{timed, Outcome, Peer};
use rfslam_graph::optimizers::{self, InitialGuess, Minimizer, SolverOptions};
use rfslam_graph::{Pose3, PoseGraph, PoseGraph3};

pub struct Rfslam {
    backend: &'static str,
    label: &'static str,
    options: SolverOptions,
}

impl Rfslam {
    /// The defaults a plain `rfslam solve` uses.
    pub fn rust_defaults() -> Self {
        Rfslam {
            backend: "rust",
            label: "rfslam-rust (defaults)",
            options: SolverOptions::default(),
        }
    }

    /// Ceres's choices: Levenberg–Marquardt from the file's poses (iterations allowed to 1000).
    pub fn rust_lm_odometry() -> Self {
        Rfslam {
            backend: "rust",
            label: "rfslam-rust (lm, odometry init)",
            options: SolverOptions {
                minimizer: Minimizer::LevenbergMarquardt,
                init: InitialGuess::Odometry,
                max_iterations: 1000,
                ..Default::default()
            },
        }
    }

    #[cfg(feature = "ceres")]
    pub fn ceres_defaults() -> Self {
        Rfslam {
            backend: "ceres",
            label: "rfslam-ceres (defaults)",
            options: SolverOptions::default(),
        }
    }
}

impl Peer for Rfslam {
    fn name(&self) -> String {
        self.label.into()
    }

    fn solve(&self, graph: &PoseGraph) -> Result<Outcome, String> {
        let backend = rfslam_graph::backends::by_name(self.backend).map_err(|e| e.to_string())?;
        let (sol, seconds) = timed(|| optimizers::solve(graph, backend.as_ref(), &self.options));
        let sol = sol.map_err(|e| e.to_string())?;
        Ok(Outcome {
            poses: sol.poses,
            iterations: Some(sol.summary.iterations),
            seconds,
        })
    }

    fn solve3(&self, graph: &PoseGraph3) -> Option<Result<Outcome<Pose3>, String>> {
        let run = || {
            let backend =
                rfslam_graph::backends::by_name(self.backend).map_err(|e| e.to_string())?;
            let (sol, seconds) =
                timed(|| optimizers::solve3(graph, backend.as_ref(), &self.options));
            let sol = sol.map_err(|e| e.to_string())?;
            Ok(Outcome {
                poses: sol.poses,
                iterations: Some(sol.summary.iterations),
                seconds,
            })
        };
        Some(run())
    }
}
