//! rfslam: collaborative SLAM from WiFi fingerprints and pedestrian motion.
//!
//! The pose-graph core: an SE(2) [`graph::PoseGraph`] with g2o's objective ([`residuals`]), g2o/TORO I/O
//! ([`io`]), and interchangeable solver backends behind [`optimizers::Backend`]: Ceres Solver through a
//! C++ bridge (feature `ceres`) and a pure-Rust Levenberg–Marquardt on faer's sparse Cholesky.
//!
//! ```no_run
//! use rfslam::{io, optimizers};
//! let loaded = io::read_graph("M3500.g2o".as_ref()).unwrap();
//! let backend = optimizers::backend_by_name("rust").unwrap();
//! let sol = optimizers::solve(&loaded.graph, backend.as_ref(), &Default::default()).unwrap();
//! println!("{}", sol.summary.full_report());
//! ```
//!
//! The whole C-SLAM-RF pipeline on a dataset folder (rfslam's format or an ILC 2.0 floor), with the
//! paper's parameters ([`config::Config`]'s defaults), and its outputs:
//!
//! ```no_run
//! use rfslam::dataset::{ilc::IlcOptions, Dataset};
//! use rfslam::pipeline::{self, PipelineOptions};
//! let ds = Dataset::open("site1/F4".as_ref(), &IlcOptions::default()).unwrap();
//! let opts = PipelineOptions::default();
//! let r = pipeline::run(&ds, &opts).unwrap();
//! print!("{}", r.full_report(&ds.name, None));
//! pipeline::outputs::write_outputs(&r, &ds, "F4-out".as_ref()).unwrap();
//! ```
pub mod batch;
#[cfg(feature = "ceres")]
pub mod ceres;
pub mod chain;
pub mod config;
pub mod dataset;
pub mod demo;
pub mod error;
pub mod evaluate;
pub mod fingerprint;
pub mod frames;
pub mod graph;
pub mod io;
pub mod linear;
pub mod localize;
pub mod loops;
pub mod model;
pub mod motion;
pub mod noise;
pub mod optimizers;
pub mod output;
pub mod pipeline;
pub mod placement;
pub mod plot;
pub mod refit;
pub mod report;
pub mod residuals;
pub mod robust;
pub mod simulate;
pub mod solver_demo;
pub mod sweep;
pub mod synth;
pub mod turning;
pub mod variables;

pub use error::{Error, Result};
pub use graph::{Edge, EdgeKind, PoseGraph, Vertex};
pub use noise::Information;
pub use optimizers::{Backend, Solution, SolveSummary, SolverOptions};
pub use variables::Pose2;
