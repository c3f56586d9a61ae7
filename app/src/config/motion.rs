//! The motion stage's settings (`[motion]` in the config): where tracks come from and how noisy they
//! are, and the beyond-the-paper building axes and odometry scales.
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
    /// (`crate::stages::motion::axes`; beyond the paper). `None`: the start protocol's default.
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

/// How long a step is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum StepLength {
    /// A fixed length in metres (the paper: the same for everybody, 0.7 m).
    Fixed { metres: f64 },
    /// Weinberg's model `K * (a_max - a_min)^(1/4)` from the magnitude's range over the step (m/s^2),
    /// clamped to `[min, max]` metres. `K` depends on the person and phone: calibrate it.
    Weinberg { k: f64, min: f64, max: f64 },
}

impl Default for StepLength {
    fn default() -> Self {
        StepLength::Fixed { metres: 0.7 }
    }
}

impl StepLength {
    /// A fixed length in (0, 3] m; Weinberg's `k` positive and `0 < min <= max <= 3` m (no stride is longer).
    pub fn validate(&self) -> std::result::Result<(), String> {
        let step = |v: f64| v.is_finite() && v > 0.0 && v <= 3.0;
        match *self {
            StepLength::Fixed { metres } if !step(metres) => Err(format!(
                "a fixed step length must be in (0, 3] m, got {metres}"
            )),
            StepLength::Weinberg { k, min, max }
                if !(k.is_finite() && k > 0.0 && step(min) && step(max) && min <= max) =>
            {
                Err(format!(
                    "Weinberg needs k > 0 and 0 < min <= max <= 3 m, got k = {k}, min = {min}, max = {max}"
                ))
            }
            _ => Ok(()),
        }
    }
}

/// The odometry noise model (`crate::stages::motion::noise`): variances grow linearly with distance and turn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionNoise {
    /// Position standard deviation of any edge, metres.
    pub sigma_xy0: f64,
    /// Position standard deviation added per square-root metre travelled.
    pub sigma_xy_per_m: f64,
    /// Heading standard deviation of any edge, radians.
    pub sigma_theta0: f64,
    /// Heading standard deviation added per square-root radian turned.
    pub sigma_theta_per_rad: f64,
    /// Heading standard deviation added per square-root metre travelled.
    pub sigma_theta_per_m: f64,
}

impl MotionNoise {
    /// A VIO (Tango-style) tracker: a few centimetres per metre.
    pub const TANGO: MotionNoise = MotionNoise {
        sigma_xy0: 0.02,
        sigma_xy_per_m: 0.05,
        sigma_theta0: 0.005,
        sigma_theta_per_rad: 0.02,
        sigma_theta_per_m: 0.005,
    };

    /// Step-counter PDR with a compass: step length and heading errors of 10 % and several degrees.
    pub const PDR: MotionNoise = MotionNoise {
        sigma_xy0: 0.1,
        sigma_xy_per_m: 0.15,
        sigma_theta0: 0.05,
        sigma_theta_per_rad: 0.1,
        sigma_theta_per_m: 0.02,
    };

    /// Every sigma finite and non-negative, and the two constant terms positive, so that every edge,
    /// however short, has a positive variance.
    pub fn validate(&self) -> Result<(), String> {
        for (k, v) in [
            ("sigma_xy0", self.sigma_xy0),
            ("sigma_xy_per_m", self.sigma_xy_per_m),
            ("sigma_theta0", self.sigma_theta0),
            ("sigma_theta_per_rad", self.sigma_theta_per_rad),
            ("sigma_theta_per_m", self.sigma_theta_per_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{k} must be finite and not negative, got {v}"));
            }
        }
        if !(self.sigma_xy0 > 0.0 && self.sigma_theta0 > 0.0) {
            return Err(format!(
                "sigma_xy0 and sigma_theta0 must be positive (an edge that did not move still has noise), got {} and {}",
                self.sigma_xy0, self.sigma_theta0
            ));
        }
        Ok(())
    }
}
