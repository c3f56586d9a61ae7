//! The odometry noise model: how uncertain a relative motion is, from how far it went and how much it
//! turned. Variances grow linearly with distance and turn (random-walk drift):
//! `var_xy = sigma_xy0^2 + sigma_xy_per_m^2 * d`, `var_theta = sigma_th0^2 + sigma_th_per_rad^2 * |dth|
//! + sigma_th_per_m^2 * d`.
use rfslam_graph::noise::Information;
use serde::{Deserialize, Serialize};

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

    /// The information of an edge that travelled `distance` and turned `turn`; `None` when either is not
    /// finite or the model gives no positive variance (a model `validate` rejects).
    pub fn information(&self, distance: f64, turn: f64) -> Option<Information> {
        let d = distance.abs();
        let var_xy = self.sigma_xy0.powi(2) + self.sigma_xy_per_m.powi(2) * d;
        let var_th = self.sigma_theta0.powi(2)
            + self.sigma_theta_per_rad.powi(2) * turn.abs()
            + self.sigma_theta_per_m.powi(2) * d;
        Information::from_variances([var_xy, var_xy, var_th]).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_without_constant_terms_or_with_nan_is_rejected() {
        assert!(MotionNoise::TANGO.validate().is_ok() && MotionNoise::PDR.validate().is_ok());
        let zero = MotionNoise {
            sigma_xy0: 0.0,
            ..MotionNoise::TANGO
        };
        assert!(zero.validate().unwrap_err().contains("sigma_xy0"));
        let nan = MotionNoise {
            sigma_theta_per_m: f64::NAN,
            ..MotionNoise::PDR
        };
        assert!(nan.validate().unwrap_err().contains("sigma_theta_per_m"));
    }

    #[test]
    fn an_infinite_motion_has_no_information() {
        assert!(MotionNoise::TANGO.information(1.0, 0.1).is_some());
        assert!(MotionNoise::TANGO.information(f64::INFINITY, 0.0).is_none());
    }
}
