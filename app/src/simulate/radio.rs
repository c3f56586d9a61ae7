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
    /// The scan that a phone walking `truth` (50 Hz) makes at its sample `i`: the access points' draws
    /// from `rng` (this scan's own stream), the hotspots' from `hot_rng`. Each AP is read where the phone
    /// was its lag before (`scan_lag`, by AP; a hotspot's by its BSSID).
    pub(super) fn scan(
        &self,
        truth: &[(f64, Pose2, bool)],
        i: usize,
        rng: &mut ChaCha8Rng,
        hot_rng: &mut ChaCha8Rng,
    ) -> Scan {
        let t = truth[i].0;
        let cfg = self.cfg;
        let mut readings = Vec::new();
        // Beyond this margin, even 4 sigma of shadowing and fading cannot lift an AP above the floor.
        let margin = 4.0 * (cfg.shadowing_db * 1.5 + cfg.fading_db);
        let per_ap = cfg.bssids_per_ap.max(1);
        for (a, ap) in self.aps.iter().enumerate() {
            let p = &self.read_at(truth, i, a);
            let mut d2 = (ap.x - p.x).powi(2) + (ap.y - p.y).powi(2);
            if cfg.ap_height > 0.0 {
                d2 += cfg.ap_height.powi(2);
            }
            let d = d2.sqrt().max(1.0);
            let mean = cfg.tx_power - 10.0 * cfg.path_loss_exponent * d.log10();
            if mean + margin < cfg.detection_floor {
                continue;
            }
            let shaded = mean + cfg.shadowing_db * ap.shadow.at(p.x, p.y);
            let mut walls = None;
            // The AP's BSSIDs share its place, shadowing and walls; each fades and is detected alone.
            for id in a * per_ap..(a + 1) * per_ap {
                let open_air = shaded + self.fading.sample(rng);
                // The detection draw depends on the wall-free RSS only, so walls change what is heard,
                // not the draws of the scan.
                if open_air < cfg.detection_floor {
                    continue;
                }
                let u: f64 = rng.random();
                let crossed = *walls.get_or_insert_with(|| self.walls_between([ap.x, ap.y], p));
                let rss = open_air - cfg.wall_loss_db * crossed as f64;
                if rss >= cfg.detection_floor && u < self.detection(rss) {
                    readings.push(Reading {
                        bssid: id as u32,
                        rss_dbm: rss.round().min(-1.0),
                    });
                }
            }
        }
        let first_hotspot = (cfg.access_points * per_ap) as u32;
        for (k, route) in self.hotspots.iter().enumerate() {
            let Some(&(_, h, _)) =
                route.get(((t / 0.02).round() as usize).min(route.len().saturating_sub(1)))
            else {
                continue;
            };
            let p = &self.read_at(truth, i, first_hotspot as usize + k);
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

    /// Where the phone walking `truth` was when the scan at its sample `i` read AP (or BSSID) `id`:
    /// `scan_lag` before, a lag fixed per `id` (its channel's place in the sweep) between the two bounds.
    fn read_at(&self, truth: &[(f64, Pose2, bool)], i: usize, id: usize) -> Pose2 {
        let [early, late] = self.cfg.scan_lag;
        if late <= 0.0 {
            return truth[i].1;
        }
        // A fixed, evenly spread fraction per BSSID (the golden ratio's multiples modulo 1).
        let f = (id as f64 * 0.618_033_988_749_894_9).fract();
        let back = ((early + f * (late - early)) / 0.02).round() as usize;
        truth[i.saturating_sub(back)].1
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
