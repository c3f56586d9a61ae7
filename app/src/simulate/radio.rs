//! The radio: what a phone's WiFi scan at a place and time reports.
use super::building::{crosses, Ap};
use super::SimConfig;
use crate::dataset::{Reading, Scan};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rfslam_graph::variables::Pose2;

/// The radio model: log-distance path loss, spatially correlated shadowing, per-scan fading, a loss per
/// wall crossed, and detection that ramps up above the floor, with occasional misses.
pub(super) struct Radio<'a> {
    pub(super) cfg: &'a SimConfig,
    pub(super) aps: &'a [Ap],
    pub(super) hotspots: &'a [Vec<(f64, Pose2, bool)>],
    pub(super) walls: &'a [([f64; 2], [f64; 2])],
    pub(super) fading: Normal<f64>,
}

impl Radio<'_> {
    /// The scan a phone at `p` makes at time `t`: the access points' draws from `rng` (this scan's own
    /// stream), the hotspots' from `hot_rng`.
    pub(super) fn scan(
        &self,
        t: f64,
        p: &Pose2,
        rng: &mut ChaCha8Rng,
        hot_rng: &mut ChaCha8Rng,
    ) -> Scan {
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
