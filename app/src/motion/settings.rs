//! The motion stage's settings (`[motion]` in the config): where tracks come from and how noisy they
//! are, and the beyond-the-paper building axes and odometry scales.
use super::{MotionNoise, StepLength};
use serde::{Deserialize, Serialize};

/// Which motion source a user's track is built from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionSource {
    /// Tango-style odometry when the user has it, else the step counter.
    Auto,
    Tango,
    Step,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    pub source: MotionSource,
    pub step_length: StepLength,
    pub tango_noise: MotionNoise,
    pub pdr_noise: MotionNoise,
    /// Estimate one odometry scale per track with the poses (beyond the paper).
    pub estimate_scale: bool,
    /// Standard deviation of the scale prior around 1.
    pub scale_sigma: f64,
    /// Snap step-counter headings to the floor's walking directions, learned from all walks' steps
    /// (`crate::motion::axes`; beyond the paper). `None`: the start protocol's default.
    pub building_axes: Option<bool>,
    /// A heading within this of a walking direction is snapped to it, rad.
    pub axis_gate: f64,
    /// Below this strength of the learned directions, headings are left as measured.
    pub axis_min_strength: f64,
}

impl MotionConfig {
    /// `building_axes`, else off (as read alone; `Config::for_protocol` gives the protocol's default).
    pub fn snaps_to_axes(&self) -> bool {
        self.building_axes.unwrap_or(false)
    }
}

impl Default for MotionConfig {
    fn default() -> Self {
        MotionConfig {
            source: MotionSource::Auto,
            step_length: StepLength::default(),
            tango_noise: MotionNoise::TANGO,
            pdr_noise: MotionNoise::PDR,
            estimate_scale: false,
            scale_sigma: 0.05,
            building_axes: None,
            axis_gate: 0.35,
            axis_min_strength: 0.3,
        }
    }
}
