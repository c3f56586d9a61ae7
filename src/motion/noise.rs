//! The odometry noise model: how uncertain a relative motion is, from how far it went and how much it
//! turned. Variances grow linearly with distance and turn (random-walk drift):
//! `var_xy = sigma_xy0^2 + sigma_xy_per_m^2 * d`, `var_theta = sigma_th0^2 + sigma_th_per_rad^2 * |dth|
//! + sigma_th_per_m^2 * d`.
use crate::noise::Information;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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

    pub fn information(&self, distance: f64, turn: f64) -> Information {
        let d = distance.abs();
        let var_xy = self.sigma_xy0.powi(2) + self.sigma_xy_per_m.powi(2) * d;
        let var_th = self.sigma_theta0.powi(2)
            + self.sigma_theta_per_rad.powi(2) * turn.abs()
            + self.sigma_theta_per_m.powi(2) * d;
        Information::from_variances([var_xy, var_xy, var_th]).expect("variances are positive")
    }
}
