//! The walkers and the mobile hotspots: their routes along the corridors, Tango-like odometry and the
//! step counter's signals.
use super::building::{intersections, Field};
use super::{stream, SimConfig, Stream};
use crate::dataset::{AccelSample, BssidTable, HeadingSample, TimedPose, UserLog};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rfslam_graph::variables::{wrap_angle, Pose2};
use std::f64::consts::{PI, TAU};

/// Ground truth of one walk: `(t, pose, walking)` at 50 Hz.
pub(super) fn walk(
    cfg: &SimConfig,
    rng: &mut ChaCha8Rng,
    start: (usize, usize),
) -> Vec<(f64, Pose2, bool)> {
    let (xs, ys) = intersections(cfg);
    let dt = 0.02;
    let mut out = Vec::new();
    let (mut i, mut j) = (
        start.0.min(xs.len().saturating_sub(1)),
        start.1.min(ys.len().saturating_sub(1)),
    );
    let mut t = 0.0;
    let mut heading = 0.0;
    let mut came_from: Option<(usize, usize)> = None;
    while t < cfg.duration {
        // Choose the next intersection, avoiding going straight back.
        let mut next = Vec::new();
        if i + 1 < xs.len() {
            next.push((i + 1, j));
        }
        if i > 0 {
            next.push((i - 1, j));
        }
        if j + 1 < ys.len() {
            next.push((i, j + 1));
        }
        if j > 0 {
            next.push((i, j - 1));
        }
        if next.len() > 1 {
            next.retain(|n| Some(*n) != came_from);
        }
        if next.is_empty() {
            // A floor with a single intersection: nowhere to walk.
            break;
        }
        let (ni, nj) = next[rng.random_range(0..next.len())];
        let (x0, y0, x1, y1) = (xs[i], ys[j], xs[ni], ys[nj]);
        let len = ((x1 - x0).powi(2) + (y1 - y0).powi(2)).sqrt();
        let target = (y1 - y0).atan2(x1 - x0);
        // Turn on the spot over ~1 s, then walk the corridor.
        let turn = wrap_angle(target - heading);
        let turn_steps = ((turn.abs() / (PI / 2.0)) * 50.0).ceil() as usize;
        for k in 0..turn_steps {
            heading = wrap_angle(heading + turn / turn_steps as f64);
            out.push((
                t,
                Pose2::new(x0, y0, heading),
                k % 2 == 0 && turn_steps > 10,
            ));
            t += dt;
        }
        heading = target;
        let mut s = 0.0;
        while s < len && t < cfg.duration {
            if rng.random::<f64>() < cfg.pause_rate * dt {
                let pause = rng.random_range(3.0..8.0);
                let f = s / len;
                for _ in 0..(pause / dt) as usize {
                    out.push((
                        t,
                        Pose2::new(x0 + f * (x1 - x0), y0 + f * (y1 - y0), heading),
                        false,
                    ));
                    t += dt;
                }
            }
            let f = s / len;
            out.push((
                t,
                Pose2::new(x0 + f * (x1 - x0), y0 + f * (y1 - y0), heading),
                true,
            ));
            s += cfg.speed * dt;
            t += dt;
        }
        came_from = Some((i, j));
        (i, j) = (ni, nj);
    }
    out
}

/// Tango-like odometry: the true increments at the scans (every `every`-th sample of `truth`), scaled,
/// with a heading drifting by a random walk at the scan rate, reported every `tango_interval` (and at
/// the end); the same random draws whatever the interval, so the rest of the simulation does not change
/// with it. With `tango_frames_turned`, every user but the first reports in a frame turned by a yaw of
/// its own.
pub(super) fn tango_odometry(
    cfg: &SimConfig,
    truth: &[(f64, Pose2, bool)],
    every: usize,
    user: u64,
) -> Vec<TimedPose> {
    let unit = Normal::new(0.0, 1.0).expect("finite");
    let mut rng = stream(cfg.seed, Stream::Tango, user);
    let scale = 1.0 + cfg.tango_scale_sigma * unit.sample(&mut rng);
    let mut odo = Pose2::IDENTITY;
    let mut prev = truth[0].1;
    let report_every = ((cfg.tango_interval / cfg.scan_interval).round() as usize).max(1);
    let samples: Vec<&(f64, Pose2, bool)> = truth.iter().step_by(every).collect();
    let mut out = Vec::new();
    for (k, (t, p, _)) in samples.iter().enumerate() {
        let z = prev.between(p);
        let drift = cfg.tango_heading_drift * cfg.scan_interval.sqrt() * unit.sample(&mut rng);
        odo = odo.compose(&Pose2::new(z.x * scale, z.y * scale, z.theta + drift));
        if k % report_every == 0 || k + 1 == samples.len() {
            out.push(TimedPose { t: *t, pose: odo });
        }
        prev = *p;
    }
    if cfg.tango_frames_turned && user > 0 {
        let yaw: f64 = rng.random_range(-PI..PI);
        let (s, c) = yaw.sin_cos();
        for o in &mut out {
            let q = o.pose;
            o.pose = Pose2::new(
                c * q.x - s * q.y,
                s * q.x + c * q.y,
                wrap_angle(q.theta + yaw),
            );
        }
    }
    out
}

/// Step-counter data into `log`: a 50 Hz accelerometer magnitude of walking, one bump per step of a
/// length varying around `step_length`, and a compass heading every 0.1 s with the user's bias and the
/// floor's magnetic disturbance. Returns the steps really taken.
pub(super) fn step_counter_signal(
    cfg: &SimConfig,
    truth: &[(f64, Pose2, bool)],
    disturbance: &Field,
    user: u64,
    log: &mut UserLog,
) -> usize {
    let unit = Normal::new(0.0, 1.0).expect("finite");
    let mut rng = stream(cfg.seed, Stream::Steps, user);
    let bias = cfg.compass_bias_sigma * unit.sample(&mut rng);
    let mut phase = 0.0f64;
    let mut step_len = cfg.step_length;
    let mut steps = 0usize;
    for (k, (t, p, walking)) in truth.iter().enumerate() {
        let m = if *walking {
            let cadence = cfg.speed / step_len;
            let before = phase;
            phase += cadence * 0.02;
            // A step's peak is at phase k + 1/2.
            if (phase - 0.5).floor() > (before - 0.5).floor() {
                steps += 1;
            }
            if phase.floor() > before.floor() {
                step_len = (cfg.step_length + cfg.step_length_sigma * unit.sample(&mut rng))
                    .clamp(0.4, 1.0);
            }
            9.81 + 2.5 * (TAU * phase - PI / 2.0).sin()
                + 0.6 * (PI * phase).sin()
                + 0.2 * unit.sample(&mut rng)
        } else {
            phase = phase.ceil();
            9.81 + 0.03 * unit.sample(&mut rng)
        };
        log.accelerometer.push(AccelSample {
            t: *t,
            a: [0.1 * unit.sample(&mut rng), 0.1 * unit.sample(&mut rng), m],
        });
        if k.is_multiple_of(5) {
            let h = p.theta
                + bias
                + cfg.compass_disturbance * disturbance.at(p.x, p.y)
                + 0.03 * unit.sample(&mut rng);
            log.heading.push(HeadingSample {
                t: *t,
                heading: wrap_angle(h),
            });
        }
    }
    steps
}

/// The mobile hotspots' routes: each walks from a random intersection as long as the users walk, then
/// stands still. Their BSSIDs follow the access points'.
pub(super) fn hotspot_routes(
    cfg: &SimConfig,
    rng: &mut ChaCha8Rng,
    xs: &[f64],
    ys: &[f64],
    bssids: &mut BssidTable,
) -> Vec<Vec<(f64, Pose2, bool)>> {
    (0..cfg.mobile_hotspots)
        .map(|k| {
            bssids.intern(&format!(
                "06:00:00:00:{:02x}:{:02x}",
                (k >> 8) & 0xff,
                k & 0xff
            ));
            let start = (
                rng.random_range(0..xs.len().max(1)),
                rng.random_range(0..ys.len().max(1)),
            );
            walk(cfg, rng, start)
        })
        .collect()
}
