//! A simulated building and its walkers, in rfslam's own data model, with ground truth: corridors on a
//! grid, access points with log-distance path loss, spatially correlated shadowing, per-scan fading, a
//! detection floor and missed detections; users walking the corridors from a common start with pauses;
//! Tango-like odometry (scale error, heading drift) and a raw 50 Hz accelerometer of walking plus a biased,
//! locally disturbed compass for the step counter. Deterministic for a seed.
mod building;
mod config;
mod motion;
mod radio;

pub use building::walls;
pub use config::{Preset, SimConfig};

use crate::dataset::{BssidTable, Dataset, GroundTruth, Reading, Scan, UserLog};
use building::{access_points, intersections, Field};
use motion::{hotspot_routes, step_counter_signal, tango_odometry, walk};
use radio::Radio;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::Normal;

/// What the simulation knows that a phone does not.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimTruth {
    /// Steps each user really took.
    pub steps: Vec<usize>,
    /// Each mobile hotspot's position once a second, `(t, [x, y])`.
    pub hotspots: Vec<Vec<(f64, [f64; 2])>>,
    /// With the scan cache (`cache_seconds`): the readings the scans heard.
    pub fresh_entries: usize,
    /// With the scan cache: the cache's re-reports a phone would have logged beside them (written into
    /// the scans with `keep_cached`).
    pub cached_entries: usize,
}

/// Android's scan cache, as the real floors show it (`docs/SIMULATOR.md`): every logged scan also
/// re-reports each BSSID heard within the last `cache_seconds` and not heard now, at the RSS it was last
/// heard with.
#[derive(Default)]
struct Cache {
    /// BSSID -> (when last heard, its RSS then).
    last: std::collections::BTreeMap<u32, (f64, f64)>,
    fresh: usize,
    cached: usize,
}

impl Cache {
    /// Counts `scan`'s re-reports and, with `keep`, adds them to it (in BSSID order with the rest).
    fn log(&mut self, scan: &mut Scan, seconds: f64, keep: bool) {
        let heard: std::collections::BTreeSet<u32> =
            scan.readings.iter().map(|r| r.bssid).collect();
        let again: Vec<Reading> = self
            .last
            .iter()
            .filter(|(b, (t, _))| scan.t - t <= seconds && !heard.contains(b))
            .map(|(&bssid, &(_, rss_dbm))| Reading { bssid, rss_dbm })
            .collect();
        self.fresh += scan.readings.len();
        self.cached += again.len();
        for r in &scan.readings {
            self.last.insert(r.bssid, (scan.t, r.rss_dbm));
        }
        if keep && !again.is_empty() {
            scan.readings.extend(again);
            scan.readings.sort_by_key(|r| r.bssid);
        }
    }
}

/// The simulation's independent random streams: changing one part (the radio model, the number of
/// hotspots, where users start) leaves every other part's draws as they were, so two simulations that
/// differ in one option are a paired comparison.
#[derive(Clone, Copy)]
pub(super) enum Stream {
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

pub(super) fn stream(seed: u64, part: Stream, index: u64) -> ChaCha8Rng {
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
        let mut cache = Cache::default();
        for (k, i) in (0..truth.len()).step_by(every).enumerate() {
            let (t, p, _) = &truth[i];
            let mut rng = stream(cfg.seed, Stream::Radio, (user << 32) | k as u64);
            let mut scan = radio.scan(&truth, i, &mut rng, &mut hot_rng);
            if cfg.cache_seconds > 0.0 {
                cache.log(&mut scan, cfg.cache_seconds, cfg.keep_cached);
            }
            log.scans.push(scan);
            log.ground_truth.push(GroundTruth {
                t: *t,
                x: p.x,
                y: p.y,
            });
        }
        sim_truth.fresh_entries += cache.fresh;
        sim_truth.cached_entries += cache.cached;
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
