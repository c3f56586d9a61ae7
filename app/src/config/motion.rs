//! The motion stage's settings (`[motion]` in the config): where tracks come from and how noisy they
//! are, and the beyond-the-paper building axes and odometry scales.
use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

/// Which motion source a user's track is built from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MotionSource {
    /// Tango-style odometry when the user has it, else the step counter.
    Auto,
    /// Tango-style odometry (`odometry.csv`).
    Tango,
    /// The step counter's PDR (accelerometer and compass).
    Step,
}

/// The `[motion]` section: where tracks come from and how noisy they are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct MotionConfig {
    /// Auto (tango when the user has odometry.csv, else step), tango or step.
    pub source: MotionSource,
    /// Step-counter step length: {model = "fixed", metres = 0.7} (paper) or {model = "weinberg", k,
    /// min, max}.
    pub step_length: StepLength,
    /// Odometry noise of Tango-style tracks: an edge that travelled d metres and turned dth radians
    /// has position variance sigma_xy0^2 + sigma_xy_per_m^2 d (m^2) and heading variance
    /// sigma_theta0^2 + sigma_theta_per_rad^2 |dth| + sigma_theta_per_m^2 d (rad^2).
    #[serde(deserialize_with = "tango_noise")]
    pub tango_noise: MotionNoise,
    /// Odometry noise of step-counter tracks, as tango_noise.
    #[serde(deserialize_with = "pdr_noise")]
    pub pdr_noise: MotionNoise,
    /// Estimate one odometry scale per track with the poses (beyond the paper: a step length or VIO
    /// scale error stretches a whole track, which odometry edges cannot express).
    pub estimate_scale: bool,
    /// Standard deviation of the per-track scale's prior around 1 (0.05: good to about 5 %).
    pub scale_sigma: f64,
    /// Step-counter PDR: learn the floor's four walking directions from all walks' steps and snap
    /// compass headings near one onto it (beyond the paper: removes the compass's bias and local
    /// disturbance along corridors; no map used).
    pub building_axes: Option<bool>,
    /// Building axes: a heading within this of a walking direction is snapped to it, rad (0.35: 20
    /// degrees).
    pub axis_gate: f64,
    /// Building axes: below this strength (the mean of exp(4i heading) over the steps, 1 for a
    /// perfectly rectilinear floor) headings are left as measured.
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
            axis_min_strength: 0.2,
        }
    }
}

/// How long a step is.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum StepLength {
    /// A fixed length in metres (the paper: the same for everybody, 0.7 m).
    Fixed {
        /// The step length, m.
        metres: f64,
    },
    /// Weinberg's model `K * (a_max - a_min)^(1/4)` from the magnitude's range over the step (m/s^2),
    /// clamped to `[min, max]` metres. `K` depends on the person and phone: calibrate it.
    Weinberg {
        /// Weinberg's `K`, m per (m/s^2)^(1/4).
        k: f64,
        /// The shortest step, m.
        min: f64,
        /// The longest step, m.
        max: f64,
    },
}

impl Default for StepLength {
    fn default() -> Self {
        StepLength::Fixed { metres: 0.7 }
    }
}

impl StepLength {
    /// A fixed length in [0.1, 3] m; Weinberg's `k` positive and `0.1 <= min <= max <= 3` m (no
    /// stride is longer, and no walker's step shorter).
    pub fn validate(&self) -> std::result::Result<(), String> {
        let step = |v: f64| (0.1..=3.0).contains(&v);
        match *self {
            StepLength::Fixed { metres } if !step(metres) => Err(format!(
                "metres must be in [0.1, 3] m (a fixed step length), got {metres}"
            )),
            StepLength::Weinberg { k, min, max }
                if !(k.is_finite() && k > 0.0 && step(min) && step(max) && min <= max) =>
            {
                Err(format!(
                    "Weinberg needs k > 0 and 0.1 <= min <= max <= 3 m, got k = {k}, min = {min}, max = {max}"
                ))
            }
            _ => Ok(()),
        }
    }
}

/// A noise table given in part keeps its default's other keys, as every section merges over the defaults.
fn merged<'de, D: serde::Deserializer<'de>>(
    base: MotionNoise,
    d: D,
) -> Result<MotionNoise, D::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Part {
        sigma_xy0: Option<f64>,
        sigma_xy_per_m: Option<f64>,
        sigma_theta0: Option<f64>,
        sigma_theta_per_rad: Option<f64>,
        sigma_theta_per_m: Option<f64>,
    }
    let p = Part::deserialize(d)?;
    Ok(MotionNoise {
        sigma_xy0: p.sigma_xy0.unwrap_or(base.sigma_xy0),
        sigma_xy_per_m: p.sigma_xy_per_m.unwrap_or(base.sigma_xy_per_m),
        sigma_theta0: p.sigma_theta0.unwrap_or(base.sigma_theta0),
        sigma_theta_per_rad: p.sigma_theta_per_rad.unwrap_or(base.sigma_theta_per_rad),
        sigma_theta_per_m: p.sigma_theta_per_m.unwrap_or(base.sigma_theta_per_m),
    })
}

fn tango_noise<'de, D: serde::Deserializer<'de>>(d: D) -> Result<MotionNoise, D::Error> {
    merged(MotionNoise::TANGO, d)
}

fn pdr_noise<'de, D: serde::Deserializer<'de>>(d: D) -> Result<MotionNoise, D::Error> {
    merged(MotionNoise::PDR, d)
}

/// The odometry noise model (`crate::stages::motion::noise`): variances grow linearly with distance and turn.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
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
            // Metres or radians: beyond this no edge constrains anything, and the variances overflow.
            if v > 1e3 {
                return Err(format!("{k} must be at most 1000, got {v}"));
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

rfslam_graph::names!(MotionSource, "motion source" { Auto => "auto", Tango => "tango", Step => "step" });
crate::value_enum!(MotionSource);

#[cfg(test)]
mod tests {
    use crate::config::Config;
    use std::path::Path;

    #[test]
    fn a_noise_table_given_in_part_keeps_its_defaults_other_keys() {
        let c = Config::parse(
            "[motion.tango_noise]\nsigma_xy0 = 0.5\n[motion.pdr_noise]\nsigma_theta0 = 0.1\n",
            Path::new("c.toml"),
        )
        .unwrap();
        let (t, p) = (c.motion.tango_noise, c.motion.pdr_noise);
        assert_eq!(t.sigma_xy0, 0.5);
        assert_eq!(t.sigma_xy_per_m, super::MotionNoise::TANGO.sigma_xy_per_m);
        assert_eq!(p.sigma_theta0, 0.1);
        assert_eq!(p.sigma_xy0, super::MotionNoise::PDR.sigma_xy0);
        let e = Config::parse("[motion.tango_noise]\nsigma_xy = 1\n", Path::new("c.toml"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("unknown field `sigma_xy`"), "{e}");
        let e = Config::parse(
            "[motion.pdr_noise]\nsigma_xy0 = 1e308\n",
            Path::new("c.toml"),
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("motion.pdr_noise: sigma_xy0 must be at most 1000"),
            "{e}"
        );
    }
}
