//! A simulated building and its walkers, in rfslam's own data model, with ground truth: corridors on a
//! grid, access points with log-distance path loss, spatially correlated shadowing, per-scan fading, a
//! detection floor and missed detections; users walking the corridors from a common start with pauses;
//! Tango-like odometry (scale error, heading drift) and a raw 50 Hz accelerometer of walking plus a biased,
//! locally disturbed compass for the step counter. Deterministic for a seed.
use crate::dataset::{
    AccelSample, BssidTable, Dataset, GroundTruth, HeadingSample, Reading, Scan, TimedPose, UserLog,
};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rfslam_graph::variables::{wrap_angle, Pose2};
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// The defaults are calibrated so that rfslam's own measurements match the paper's (see
/// `docs/SIMULATOR.md`): 48 APs per scan at -70 dBm and 158 at -90 dBm (paper: 48 and 179), and over seeds
/// 1-10 a raw Tango-like odometry error of 8.06 m, max 28 m (paper: 8.03, 31.55) and step-counter PDR
/// 15.3 m, max 39 m (paper: 15.39, 41.23) over the four default users.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    pub seed: u64,
    pub users: usize,
    /// Walking time per user, seconds.
    pub duration: f64,
    /// Floor size, metres, with corridors every `corridor_spacing` along both axes.
    pub width: f64,
    pub height: f64,
    pub corridor_spacing: [f64; 2],
    pub access_points: usize,
    /// RSS at 1 m, dBm, and the path-loss exponent.
    pub tx_power: f64,
    pub path_loss_exponent: f64,
    /// Spatially correlated shadowing: standard deviation (dB) and correlation length (m).
    pub shadowing_db: f64,
    pub shadowing_length: f64,
    /// Per-scan fading, dB.
    pub fading_db: f64,
    /// Readings below this are never reported, dBm.
    pub detection_floor: f64,
    /// Over this many dB above the floor the chance of hearing an AP falls linearly to zero (phones lose
    /// weak APs well before the floor).
    pub detection_ramp_db: f64,
    pub miss_probability: f64,
    pub scan_interval: f64,
    pub speed: f64,
    /// Probability per second of starting a pause (3-8 s).
    pub pause_rate: f64,
    /// Tango-like odometry: scale error (fraction, per user), heading drift (rad per sqrt(s)).
    pub tango_scale_sigma: f64,
    pub tango_heading_drift: f64,
    /// Step-counter data: mean step length (m) and its per-step spread.
    pub step_length: f64,
    pub step_length_sigma: f64,
    /// Compass: per-user bias and the amplitude of local magnetic disturbance, radians.
    pub compass_bias_sigma: f64,
    pub compass_disturbance: f64,
    /// Seconds between Tango-like poses, rounded to whole scan intervals (the paper's Tango logged every
    /// 5 s; rfslam interpolates the poses at the scans).
    pub tango_interval: f64,
    /// Phones acting as WiFi hotspots, carried along walks of their own: a BSSID heard in different
    /// places at different times. Drawn from their own random stream, so the rest of the data is the same
    /// with or without them.
    pub mobile_hotspots: usize,
    /// RSS of a hotspot at 1 m, dBm.
    pub hotspot_tx_power: f64,
    /// Attenuation per wall crossed between an AP and the phone, dB (0: no walls, their loss to be folded
    /// into the path-loss exponent). With walls the floor plan is written out.
    pub wall_loss_db: f64,
    /// Corridor width, m: rooms between corridors are walled this far from the corridor lines.
    pub corridor_width: f64,
    /// Each user starts at a random intersection instead of the paper's common start (crowdsourced
    /// walks; rfslam's `unknown` start protocol).
    pub start_anywhere: bool,
    /// Each user's Tango-like frame but the first starts in a random yaw, as a VIO session does (drawn
    /// after the odometry's own errors, so the rest of the data is the same; rfslam's `[frames]`).
    pub tango_frames_turned: bool,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            seed: 1,
            users: 4,
            duration: 600.0,
            width: 130.0,
            height: 70.0,
            corridor_spacing: [26.0, 17.5],
            access_points: 1702,
            tx_power: -28.0,
            path_loss_exponent: 3.5,
            shadowing_db: 5.0,
            shadowing_length: 8.0,
            fading_db: 3.0,
            detection_floor: -95.0,
            detection_ramp_db: 15.0,
            miss_probability: 0.1,
            scan_interval: 1.0,
            speed: 1.2,
            pause_rate: 0.01,
            tango_scale_sigma: 0.028,
            tango_heading_drift: 0.011,
            step_length: 0.7,
            step_length_sigma: 0.05,
            compass_bias_sigma: 0.21,
            compass_disturbance: 0.32,
            tango_interval: 5.0,
            mobile_hotspots: 5,
            hotspot_tx_power: -30.0,
            wall_loss_db: 8.0,
            corridor_width: 3.0,
            start_anywhere: false,
            tango_frames_turned: false,
        }
    }
}

impl SimConfig {
    /// Reads a simulation config (TOML, the fields of `SimConfig`; missing ones keep their defaults).
    pub fn load(path: &std::path::Path) -> crate::Result<SimConfig> {
        let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
        let c: SimConfig = crate::toml_file::from_toml(&text, path)?;
        c.validate().map_err(|m| crate::Error::parse(path, 0, m))?;
        Ok(c)
    }

    /// The config as TOML, as written beside a simulated dataset (`simulation.toml`).
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("simulation config serialises")
    }

    /// Values that make no sense are errors before anything is simulated.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("duration", self.duration),
            ("width", self.width),
            ("height", self.height),
            ("corridor_spacing[0]", self.corridor_spacing[0]),
            ("corridor_spacing[1]", self.corridor_spacing[1]),
            ("shadowing_length", self.shadowing_length),
            ("scan_interval", self.scan_interval),
            ("speed", self.speed),
            ("step_length", self.step_length),
            ("tango_interval", self.tango_interval),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be positive, got {v}"));
            }
        }
        let non_negative = [
            ("path_loss_exponent", self.path_loss_exponent),
            ("shadowing_db", self.shadowing_db),
            ("fading_db", self.fading_db),
            ("detection_ramp_db", self.detection_ramp_db),
            ("pause_rate", self.pause_rate),
            ("tango_scale_sigma", self.tango_scale_sigma),
            ("tango_heading_drift", self.tango_heading_drift),
            ("step_length_sigma", self.step_length_sigma),
            ("compass_bias_sigma", self.compass_bias_sigma),
            ("compass_disturbance", self.compass_disturbance),
            ("wall_loss_db", self.wall_loss_db),
            ("corridor_width", self.corridor_width),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be non-negative, got {v}"));
            }
        }
        for (name, v) in [
            ("tx_power", self.tx_power),
            ("hotspot_tx_power", self.hotspot_tx_power),
            ("detection_floor", self.detection_floor),
        ] {
            if !v.is_finite() {
                return Err(format!("{name} must be finite, got {v}"));
            }
        }
        if self.users == 0 {
            return Err("users must be at least 1".into());
        }
        if !(0.0..1.0).contains(&self.miss_probability) {
            return Err(format!(
                "miss_probability must lie in [0, 1), got {}",
                self.miss_probability
            ));
        }
        // Sizes beyond what anyone can write or read (the 100-user crowd of the README, 1e5 scans, is
        // 1.1 GB) are refused up front instead of running for days.
        let scans = self.users as f64 * self.duration / self.scan_interval;
        if scans > 1e7 {
            return Err(format!(
                "{} users x {} s at one scan per {} s is {scans:.3e} scans (~{:.0} GB of logs); at most 1e7",
                self.users,
                self.duration,
                self.scan_interval,
                scans * 1.1e-5
            ));
        }
        if self.access_points + self.mobile_hotspots > 1_000_000 {
            return Err(format!(
                "access_points + mobile_hotspots must be at most 1e6, got {}",
                self.access_points + self.mobile_hotspots
            ));
        }
        let corridors = [0, 1].map(|k| [self.width, self.height][k] / self.corridor_spacing[k]);
        if corridors.iter().any(|&c| c > 10_000.0) {
            return Err(format!(
                "the floor would have {:.0} x {:.0} corridors (width / corridor_spacing[0], height / \
                 corridor_spacing[1]); at most 10000 each way",
                corridors[0], corridors[1]
            ));
        }
        // The 50 Hz ground truth is sampled at the scan and Tango intervals.
        for (name, v) in [
            ("scan_interval", self.scan_interval),
            ("tango_interval", self.tango_interval),
        ] {
            if v < 0.02 || v > self.duration {
                return Err(format!(
                    "{name} must lie between 0.02 s and the duration ({} s), got {v}",
                    self.duration
                ));
            }
        }
        Ok(())
    }
}

/// A smooth random field (sum of random plane waves), unit variance.
struct Field {
    waves: Vec<(f64, f64, f64)>,
}

impl Field {
    fn new(rng: &mut ChaCha8Rng, length: f64) -> Self {
        let waves = (0..8)
            .map(|_| {
                let dir = rng.random_range(0.0..TAU);
                let k = TAU / (length * rng.random_range(1.0..3.0));
                (k * dir.cos(), k * dir.sin(), rng.random_range(0.0..TAU))
            })
            .collect();
        Field { waves }
    }

    fn at(&self, x: f64, y: f64) -> f64 {
        let s: f64 = self
            .waves
            .iter()
            .map(|(kx, ky, ph)| (kx * x + ky * y + ph).cos())
            .sum();
        s * (2.0 / self.waves.len() as f64).sqrt()
    }
}

struct Ap {
    x: f64,
    y: f64,
    shadow: Field,
}

/// The corridor grid's intersections.
fn intersections(cfg: &SimConfig) -> (Vec<f64>, Vec<f64>) {
    // A spacing below a metre would mean corridors everywhere (and zero, an endless grid).
    let (sx, sy) = (
        cfg.corridor_spacing[0].max(1.0),
        cfg.corridor_spacing[1].max(1.0),
    );
    let xs: Vec<f64> = (0..)
        .map(|k| k as f64 * sx)
        .take_while(|x| *x <= cfg.width + 1e-9)
        .collect();
    let ys: Vec<f64> = (0..)
        .map(|k| k as f64 * sy)
        .take_while(|y| *y <= cfg.height + 1e-9)
        .collect();
    (xs, ys)
}

/// The building's walls: the outer walls, and between the corridors concrete rooms (each block of the
/// corridor grid walled in and split in two) or, every fourth block, open space.
pub fn walls(cfg: &SimConfig) -> Vec<([f64; 2], [f64; 2])> {
    let (xs, ys) = intersections(cfg);
    let c = cfg.corridor_width / 2.0;
    let rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
        [
            ([x0, y0], [x1, y0]),
            ([x1, y0], [x1, y1]),
            ([x1, y1], [x0, y1]),
            ([x0, y1], [x0, y0]),
        ]
    };
    let mut out = rect(-c, -c, cfg.width + c, cfg.height + c).to_vec();
    for i in 0..xs.len().saturating_sub(1) {
        for j in 0..ys.len().saturating_sub(1) {
            let (x0, x1, y0, y1) = (xs[i] + c, xs[i + 1] - c, ys[j] + c, ys[j + 1] - c);
            if (i + 2 * j) % 4 == 3 || x1 <= x0 || y1 <= y0 {
                continue;
            }
            out.extend(rect(x0, y0, x1, y1));
            let xm = (x0 + x1) / 2.0;
            out.push(([xm, y0], [xm, y1]));
        }
    }
    out
}

/// Whether segments `a-b` and `c-d` cross (touching counts).
fn crosses(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0
}

/// Ground truth of one walk: `(t, pose, walking)` at 50 Hz.
fn walk(cfg: &SimConfig, rng: &mut ChaCha8Rng, start: (usize, usize)) -> Vec<(f64, Pose2, bool)> {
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

/// What the simulation knows that a phone does not.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimTruth {
    /// Steps each user really took.
    pub steps: Vec<usize>,
    /// Each mobile hotspot's position once a second, `(t, [x, y])`.
    pub hotspots: Vec<Vec<(f64, [f64; 2])>>,
}

/// The simulation's independent random streams: changing one part (the radio model, the number of
/// hotspots, where users start) leaves every other part's draws as they were, so two simulations that
/// differ in one option are a paired comparison.
#[derive(Clone, Copy)]
enum Stream {
    /// Access points and their shadowing, then the magnetic disturbance (so the number of access
    /// points changes the compass too).
    World = 1,
    Hotspots = 2,
    Starts = 3,
    /// A user's route and pauses.
    Walk = 4,
    /// One scan's fading and missed detections.
    Radio = 5,
    /// A user's Tango-like scale and heading drift.
    Tango = 6,
    /// A user's steps, accelerometer noise and compass.
    Steps = 7,
}

fn stream(seed: u64, part: Stream, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(((part as u64) << 56) | index);
    rng
}

/// Simulates the dataset.
pub fn simulate(cfg: &SimConfig) -> Dataset {
    simulate_with_truth(cfg).0
}

/// Simulates the dataset and returns what only the simulation knows.
pub fn simulate_with_truth(cfg: &SimConfig) -> (Dataset, SimTruth) {
    let mut bssids = BssidTable::default();
    let mut world = stream(cfg.seed, Stream::World, 0);
    let aps = access_points(cfg, &mut world, &mut bssids);
    let disturbance = Field::new(&mut world, 10.0);
    let (xs, ys) = intersections(cfg);
    // Hotspots draw their walks and, scan after scan, their fading from one stream of their own.
    let mut hot_rng = stream(cfg.seed, Stream::Hotspots, 0);
    let hotspots = hotspot_routes(cfg, &mut hot_rng, &xs, &ys, &mut bssids);
    let wall_list = if cfg.wall_loss_db > 0.0 {
        walls(cfg)
    } else {
        Vec::new()
    };
    let radio = Radio {
        cfg,
        aps: &aps,
        hotspots: &hotspots,
        walls: &wall_list,
        fading: Normal::new(0.0, cfg.fading_db).expect("finite"),
    };
    let mut sim_truth = SimTruth {
        hotspots: hotspots
            .iter()
            .map(|route| {
                route
                    .iter()
                    .step_by(50)
                    .map(|(t, p, _)| (*t, [p.x, p.y]))
                    .collect()
            })
            .collect(),
        ..Default::default()
    };
    // Start intersections: the paper's common start, or (crowdsourcing) anywhere.
    let mut start_rng = stream(cfg.seed, Stream::Starts, 0);
    let mut users = Vec::new();
    for u in 0..cfg.users {
        let start = if cfg.start_anywhere {
            (
                start_rng.random_range(0..xs.len().max(1)),
                start_rng.random_range(0..ys.len().max(1)),
            )
        } else {
            (0, 0)
        };
        let user = u as u64;
        let truth = walk(cfg, &mut stream(cfg.seed, Stream::Walk, user), start);
        let mut log = UserLog {
            // Zero-padded, so the folders read back in name order are the users in simulation order.
            name: format!("user{:0width$}", u + 1, width = cfg.users.to_string().len()),
            source: format!("simulated user {}", u + 1).into(),
            ..Default::default()
        };
        if truth.is_empty() {
            // Nowhere to walk (a degenerate floor): the user logs nothing.
            users.push(log);
            sim_truth.steps.push(0);
            continue;
        }
        let every = (cfg.scan_interval / 0.02).round().max(1.0) as usize;
        for (k, (t, p, _)) in truth.iter().step_by(every).enumerate() {
            let mut rng = stream(cfg.seed, Stream::Radio, (user << 32) | k as u64);
            log.scans.push(radio.scan(*t, p, &mut rng, &mut hot_rng));
            log.ground_truth.push(GroundTruth {
                t: *t,
                x: p.x,
                y: p.y,
            });
        }
        log.odometry = tango_odometry(cfg, &truth, every, user);
        let steps = step_counter_signal(cfg, &truth, &disturbance, user, &mut log);
        users.push(log);
        sim_truth.steps.push(steps);
    }
    let floor_plan = (!wall_list.is_empty()).then(|| crate::dataset::floor_plan::FloorPlan {
        width: cfg.width,
        height: cfg.height,
        rings: Vec::new(),
        walls: wall_list.clone(),
    });
    let ds = Dataset {
        name: format!("simulated (seed {})", cfg.seed),
        source: "simulation".into(),
        users,
        bssids,
        floor_plan,
        walks_start_apart: cfg.start_anywhere,
        ..Default::default()
    };
    (ds, sim_truth)
}

/// The fixed access points, placed at random over the floor and 10 m around it, each with its own
/// shadowing field; their BSSIDs are interned first, so BSSID id k is access point k.
fn access_points(cfg: &SimConfig, rng: &mut ChaCha8Rng, bssids: &mut BssidTable) -> Vec<Ap> {
    (0..cfg.access_points)
        .map(|k| {
            bssids.intern(&format!(
                "02:00:00:{:02x}:{:02x}:{:02x}",
                (k >> 16) & 0xff,
                (k >> 8) & 0xff,
                k & 0xff
            ));
            Ap {
                x: rng.random_range(-10.0..cfg.width + 10.0),
                y: rng.random_range(-10.0..cfg.height + 10.0),
                shadow: Field::new(rng, cfg.shadowing_length),
            }
        })
        .collect()
}

/// The mobile hotspots' routes: each walks from a random intersection as long as the users walk, then
/// stands still. Their BSSIDs follow the access points'.
fn hotspot_routes(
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

/// The radio model: log-distance path loss, spatially correlated shadowing, per-scan fading, a loss per
/// wall crossed, and detection that ramps up above the floor, with occasional misses.
struct Radio<'a> {
    cfg: &'a SimConfig,
    aps: &'a [Ap],
    hotspots: &'a [Vec<(f64, Pose2, bool)>],
    walls: &'a [([f64; 2], [f64; 2])],
    fading: Normal<f64>,
}

impl Radio<'_> {
    /// The scan a phone at `p` makes at time `t`: the access points' draws from `rng` (this scan's own
    /// stream), the hotspots' from `hot_rng`.
    fn scan(&self, t: f64, p: &Pose2, rng: &mut ChaCha8Rng, hot_rng: &mut ChaCha8Rng) -> Scan {
        let cfg = self.cfg;
        let mut readings = Vec::new();
        // Beyond this margin, even 4 sigma of shadowing and fading cannot lift an AP above the floor.
        let margin = 4.0 * (cfg.shadowing_db * 1.5 + cfg.fading_db);
        for (id, ap) in self.aps.iter().enumerate() {
            let d = ((ap.x - p.x).powi(2) + (ap.y - p.y).powi(2))
                .sqrt()
                .max(1.0);
            let mean = cfg.tx_power - 10.0 * cfg.path_loss_exponent * d.log10();
            if mean + margin < cfg.detection_floor {
                continue;
            }
            let open_air =
                mean + cfg.shadowing_db * ap.shadow.at(p.x, p.y) + self.fading.sample(rng);
            // The detection draw depends on the wall-free RSS only, so walls change what is heard,
            // not the draws of the scan.
            if open_air < cfg.detection_floor {
                continue;
            }
            let u: f64 = rng.random();
            let rss = open_air - cfg.wall_loss_db * self.walls_between([ap.x, ap.y], p) as f64;
            if rss >= cfg.detection_floor && u < self.detection(rss) {
                readings.push(Reading {
                    bssid: id as u32,
                    rss_dbm: rss.round().min(-1.0),
                });
            }
        }
        let first_hotspot = cfg.access_points as u32;
        for (k, route) in self.hotspots.iter().enumerate() {
            let Some(&(_, h, _)) =
                route.get(((t / 0.02).round() as usize).min(route.len().saturating_sub(1)))
            else {
                continue;
            };
            let d = ((h.x - p.x).powi(2) + (h.y - p.y).powi(2)).sqrt().max(1.0);
            let rss = cfg.hotspot_tx_power
                - 10.0 * cfg.path_loss_exponent * d.log10()
                - cfg.wall_loss_db * self.walls_between([h.x, h.y], p) as f64
                + self.fading.sample(hot_rng);
            if rss >= cfg.detection_floor && hot_rng.random::<f64>() < self.detection(rss) {
                readings.push(Reading {
                    bssid: first_hotspot + k as u32,
                    rss_dbm: rss.round().min(-1.0),
                });
            }
        }
        Scan { t, readings }
    }

    /// How many walls the straight line from `a` to the phone crosses.
    fn walls_between(&self, a: [f64; 2], p: &Pose2) -> usize {
        self.walls
            .iter()
            .filter(|(c, d)| crosses(a, [p.x, p.y], *c, *d))
            .count()
    }

    /// The probability that a reading of `rss` is reported: ramping from 0 at the detection floor to
    /// 1 `detection_ramp_db` above it, less the miss probability.
    fn detection(&self, rss: f64) -> f64 {
        let cfg = self.cfg;
        let ramp = ((rss - cfg.detection_floor) / cfg.detection_ramp_db.max(1e-9)).clamp(0.0, 1.0);
        ramp * (1.0 - cfg.miss_probability)
    }
}

/// Tango-like odometry: the true increments at the scans (every `every`-th sample of `truth`), scaled,
/// with a heading drifting by a random walk at the scan rate, reported every `tango_interval` (and at
/// the end); the same random draws whatever the interval, so the rest of the simulation does not change
/// with it. With `tango_frames_turned`, every user but the first reports in a frame turned by a yaw of
/// its own.
fn tango_odometry(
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
fn step_counter_signal(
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
