//! rfslam: collaborative SLAM from WiFi fingerprints and pedestrian motion (C-SLAM-RF), on the
//! [`rfslam_graph`] pose-graph backend.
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
pub mod batch;
pub mod chain;
pub mod config;
pub mod dataset;
pub mod demo;
pub mod diagnostics;
pub mod edges;
pub mod error;
pub mod evaluate;
pub mod experiments;
pub mod fingerprint;
pub mod frames;
pub mod localize;
pub mod loops;
pub mod model;
pub mod motion;
pub mod output;
pub mod pipeline;
pub mod placement;
pub mod plot;
pub mod provenance;
pub mod refit;
pub mod report;
pub mod run_folder;
pub mod simulate;
pub mod solver_demo;
pub mod toml_file;
pub mod turning;
pub mod walkfit;

pub use error::{Error, Result};
