//! rfslam: collaborative SLAM from WiFi fingerprints and pedestrian motion (C-SLAM-RF), on the
//! [`rfslam_graph`] pose-graph backend.
//!
//! The crate by layer, each using only the ones above it in this list:
//! - [`error`], [`io`]: errors, and writing and reading files safely;
//! - [`dataset`]: the phone logs a run reads (rfslam's format, ILC 2.0, floor plans);
//! - [`config`]: every parameter, one section per stage;
//! - [`stages`]: the method, one module per stage (motion, fingerprints, the variance model, loops,
//!   turning matching, the graph, the refit, localisation, evaluation);
//! - [`pipeline`]: runs the stages in order, a glue file per stage;
//! - [`run_folder`]: what a run writes, and reads back; [`plot`]: the SVG charts;
//! - [`simulate`]: a simulated building to run on; [`commands`]: batches, the demo and experiments.
//!
//! The whole pipeline on a dataset folder (rfslam's format or an ILC 2.0 floor), with the paper's
//! parameters ([`config::Config`]'s defaults), and its outputs:
//!
//! ```no_run
//! use rfslam::dataset::{ilc::IlcOptions, Dataset};
//! use rfslam::pipeline::{self, PipelineOptions};
//! let ds = Dataset::open("site1/F4".as_ref(), &IlcOptions::default()).unwrap();
//! let opts = PipelineOptions::default();
//! let r = pipeline::run(&ds, &opts).unwrap();
//! print!("{}", r.full_report(&ds.name, None));
//! rfslam::run_folder::write_run(&r, &ds, "F4-out".as_ref(), &Default::default()).unwrap();
//! ```
#![warn(missing_docs)]

pub mod commands;
pub mod config;
pub mod dataset;
pub mod error;
pub mod io;
pub mod pipeline;
pub mod plot;
pub mod run_folder;
pub mod simulate;
pub mod stages;

pub use error::{Error, Result};
