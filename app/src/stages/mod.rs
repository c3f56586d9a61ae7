//! The method, one module per stage, in the order the pipeline runs them. Each takes its own section
//! of the configuration and knows nothing of the pipeline above it.
//! - [`motion`]: a track per walk, from Tango-style poses or the step counter (the paper's PDR);
//! - [`fingerprints`]: the RSS threshold theta_r and the cosine similarity;
//! - [`model`]: var(d|s) learned by binning (the paper's model training);
//! - [`frames`], [`placement`], [`chain`]: what joins walks before the loops (beyond the paper): a
//!   common frame for VIO tracks, walks placed under unknown starts, one phone's walks chained;
//! - [`loops`]: the loop candidates (the paper's theta_s gate, or the consensus for anchored walks);
//! - [`turning`]: turning detection and ICP matching;
//! - [`graph`]: the SE(2) pose graph of odometry, loops, anchors and links;
//! - [`trust`]: after the solve, whether it predicts loops it did not see better than dead reckoning does;
//! - [`refit`]: each walk moved whole to where its fingerprints agree (beyond the paper), on the
//!   kernel fit it shares with [`chain`] and [`localize`] ([`walkfit`]);
//! - [`localize`]: a walk placed on a radio map;
//! - [`seeded`]: the seed walks of seeded starts, and what their growth reports;
//! - [`floor_plan`]: the walkable area of a floor plan and walks matched on it (optional);
//! - [`evaluate`]: accuracy against ground truth.
pub mod chain;
pub mod evaluate;
pub mod fingerprints;
pub mod floor_plan;
pub mod frames;
pub mod graph;
pub mod localize;
pub mod loops;
pub mod model;
pub mod motion;
pub mod placement;
pub mod refit;
pub mod seeded;
pub mod trust;
pub mod turning;
pub mod walkfit;
