//! The odometry noise model: how uncertain a relative motion is, from how far it went and how much it
//! turned. Variances grow linearly with distance and turn (random-walk drift):
//! `var_xy = sigma_xy0^2 + sigma_xy_per_m^2 * d`, `var_theta = sigma_th0^2 + sigma_th_per_rad^2 * |dth|
//! + sigma_th_per_m^2 * d`.
use crate::config::MotionNoise;
use rfslam_graph::noise::Information;

impl MotionNoise {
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
