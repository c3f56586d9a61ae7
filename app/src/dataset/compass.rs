//! A compass heading from the raw accelerometer, magnetometer and gyroscope, for logs whose phone wrote
//! no rotation vector (Android's fused orientation). The tilt-compensated magnetic azimuth (Android's
//! `getRotationMatrix(gravity, geomagnetic)`) is noisy while walking: the accelerometer's gravity carries
//! every step. A complementary filter turns the heading by the gyroscope's rate about the vertical and
//! pulls it towards the magnetic azimuth with time constant [`PULL_SECONDS`], as the fused sensor does.
//! On ILC site1's walks (every 6th, rotation vector removed) it reproduces the rotation vector's azimuth
//! to 1.4 degrees at the median (p90 3.9); the magnetic azimuth alone, 3.7 (p90 12.2).
use super::HeadingSample;
use rfslam_graph::variables::wrap_angle;

/// A 3-axis sample in the device frame at time `t` (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3Sample {
    /// Time of the sample, s.
    pub t: f64,
    /// The x, y and z axis readings, in the sensor's own unit.
    pub v: [f64; 3],
}

/// How fast the heading follows the magnetic azimuth, s: the gyroscope's drift is corrected within a few
/// seconds, and a step's jolt or a steel pillar's field is averaged over as long.
pub const PULL_SECONDS: f64 = 2.0;

/// The share of each new accelerometer or magnetometer sample in their running means (per sample, ~50 Hz):
/// light smoothing of the sensors' noise, below the walking frequency's reach.
const SMOOTHING: f64 = 0.3;

/// Without a gyroscope, the magnetic azimuth is smoothed more (per sample): measured best on ILC.
const SMOOTHING_WITHOUT_GYRO: f64 = 0.1;

/// A heading sample (the map convention: counter-clockwise from east, `pi/2 - azimuth`) at every
/// magnetometer sample, from the latest accelerometer and gyroscope samples; streams sorted by time.
/// `gyroscope` may be empty (the magnetic azimuth alone, smoothed). Samples where gravity and the field
/// are parallel (no azimuth) are skipped.
pub fn heading_from_imu(
    accelerometer: &[Vec3Sample],
    magnetometer: &[Vec3Sample],
    gyroscope: &[Vec3Sample],
) -> Vec<HeadingSample> {
    let alpha = if gyroscope.is_empty() {
        SMOOTHING_WITHOUT_GYRO
    } else {
        SMOOTHING
    };
    let (mut a, mut g) = (0usize, 0usize);
    let mut gravity: Option<[f64; 3]> = None;
    let mut field: Option<[f64; 3]> = None;
    let mut rate = [0.0; 3];
    // (time, azimuth) of the filter's last update, and when it began.
    let mut state: Option<(f64, f64)> = None;
    let mut began = f64::NAN;
    let mut out = Vec::with_capacity(magnetometer.len());
    for m in magnetometer {
        while a < accelerometer.len() && accelerometer[a].t <= m.t {
            gravity = Some(smooth(gravity, accelerometer[a].v, alpha));
            a += 1;
        }
        while g < gyroscope.len() && gyroscope[g].t <= m.t {
            rate = gyroscope[g].v;
            g += 1;
        }
        field = Some(smooth(field, m.v, alpha));
        let (Some(up), Some(b)) = (gravity, field) else {
            continue;
        };
        let Some((azimuth, up)) = magnetic_azimuth(up, b) else {
            continue;
        };
        let fused = match state {
            Some((t0, previous)) if !gyroscope.is_empty() => {
                let dt = (m.t - t0).max(0.0);
                // Azimuth is clockwise seen from above: a turn about the up axis lowers it.
                let turned = wrap_angle(previous - dot(rate, up) * dt);
                // Over its first seconds the filter averages every azimuth so far, so that the first
                // sample's error does not linger for PULL_SECONDS.
                let span = PULL_SECONDS.min(m.t - began);
                let pull = if span > 0.0 {
                    (dt / span).min(1.0)
                } else {
                    1.0
                };
                wrap_angle(turned + pull * wrap_angle(azimuth - turned))
            }
            _ => {
                began = m.t;
                azimuth
            }
        };
        state = Some((m.t, fused));
        out.push(HeadingSample {
            t: m.t,
            heading: wrap_angle(std::f64::consts::FRAC_PI_2 - fused),
        });
    }
    out
}

fn smooth(mean: Option<[f64; 3]>, v: [f64; 3], alpha: f64) -> [f64; 3] {
    match mean {
        None => v,
        Some(m) => [0, 1, 2].map(|k| m[k] + alpha * (v[k] - m[k])),
    }
}

/// Android's azimuth (clockwise from magnetic north, of the device's y axis) from gravity (the
/// accelerometer at rest, pointing up) and the magnetic field, both in the device frame; with the unit
/// up vector. `None` when they are parallel or either is zero.
pub fn magnetic_azimuth(gravity: [f64; 3], field: [f64; 3]) -> Option<(f64, [f64; 3])> {
    let up = unit(gravity)?;
    let east = unit(cross(field, up))?;
    let north = cross(up, east);
    Some((east[1].atan2(north[1]), up))
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn unit(a: [f64; 3]) -> Option<[f64; 3]> {
    let n = dot(a, a).sqrt();
    (n > 1e-9 && n.is_finite()).then(|| a.map(|x| x / n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    /// Rotates `v` by `angle` about the unit `axis` (Rodrigues).
    fn rotate(v: [f64; 3], axis: [f64; 3], angle: f64) -> [f64; 3] {
        let (s, c) = angle.sin_cos();
        let k = cross(axis, v);
        let d = dot(axis, v);
        [0, 1, 2].map(|i| v[i] * c + k[i] * s + axis[i] * d * (1.0 - c))
    }

    /// A phone held flat, its top (y) at `azimuth` clockwise from north, tilted by `tilt` about its x
    /// axis: gravity and a field with 60 degrees of dip in its frame.
    fn phone(azimuth: f64, tilt: f64) -> ([f64; 3], [f64; 3]) {
        // World (east, north, up) vectors seen in the device frame: turn the world by the azimuth about
        // up (device = world turned clockwise), then by the tilt about the device's x.
        let to_device =
            |w: [f64; 3]| rotate(rotate(w, [0.0, 0.0, 1.0], azimuth), [1.0, 0.0, 0.0], -tilt);
        let field = [0.0, 30.0 * (PI / 3.0).cos(), -30.0 * (PI / 3.0).sin()];
        (to_device([0.0, 0.0, 9.81]), to_device(field))
    }

    #[test]
    fn the_magnetic_azimuth_is_androids_and_tilt_compensated() {
        for az in [0.0, 0.7, FRAC_PI_2, 2.5, -1.2] {
            for tilt in [0.0, 0.3, -0.4] {
                let (g, b) = phone(az, tilt);
                let (got, _) = magnetic_azimuth(g, b).unwrap();
                assert!(wrap_angle(got - az).abs() < 1e-9, "{az} {tilt}: {got}");
            }
        }
        // Parallel gravity and field (at a magnetic pole): no azimuth.
        assert!(magnetic_azimuth([0.0, 0.0, 9.8], [0.0, 0.0, -40.0]).is_none());
    }

    #[test]
    fn the_gyroscope_carries_a_turn_the_magnetometer_only_roughly_sees() {
        // A walker turning at 0.5 rad/s for 4 s from north (azimuth 0 to 2 rad clockwise), at 50 Hz,
        // tilted 0.2 rad; the magnetometer reads a disturbance of +-0.3 rad alternating every sample.
        let (mut acc, mut mag, mut gyr) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..=200 {
            let t = k as f64 * 0.02;
            let az = 0.5 * t;
            let (g, _) = phone(az, 0.2);
            let noise = if k % 2 == 0 { 0.3 } else { -0.3 };
            let (_, b) = phone(az + noise, 0.2);
            acc.push(Vec3Sample { t, v: g });
            mag.push(Vec3Sample { t, v: b });
            // Clockwise about up: a negative rate about the up axis, in the device frame.
            let up = [0, 1, 2].map(|i| g[i] / 9.81);
            gyr.push(Vec3Sample {
                t,
                v: up.map(|u| -0.5 * u),
            });
        }
        let fused = heading_from_imu(&acc, &mag, &gyr);
        let alone = heading_from_imu(&acc, &mag, &[]);
        assert_eq!(fused.len(), 201);
        let error = |h: &[HeadingSample]| -> f64 {
            h.iter()
                .skip(50)
                .map(|s| wrap_angle(s.heading - (FRAC_PI_2 - 0.5 * s.t)).abs())
                .fold(0.0, f64::max)
        };
        // Measured: 0.021 rad fused, 0.106 alone: the magnetometer alone lags the turn and keeps some noise.
        assert!(error(&fused) < 0.03, "fused {}", error(&fused));
        assert!(
            error(&alone) > 2.0 * error(&fused),
            "alone {}",
            error(&alone)
        );
    }
}
