//! Radio fingerprints: a scan's readings above the RSS threshold (theta_r), as a sparse vector over
//! interned BSSIDs, and the paper's cosine similarity
//! `s = sum_common f_i f_j / (sqrt(sum_all_i f_i^2) sqrt(sum_all_j f_j^2))`
//! (numerator over the common APs, each norm over its whole fingerprint).
//!
//! How RSS enters the formula is `fingerprint.weighting`: `raw` is the paper's dBm as is (negative values,
//! so any shared AP adds a positive term and the similarity mostly counts shared APs); `offset` uses
//! `rss - offset_floor`, a positive strength that weighs strong, nearby APs more.
use crate::config::{FingerprintConfig, RssWeighting};
use crate::dataset::Scan;
use serde::{Deserialize, Serialize};

/// A scan's fingerprint: its readings at or above the RSS threshold, a sparse vector over interned
/// BSSIDs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Fingerprint {
    /// BSSID ids, ascending.
    pub ids: Vec<u32>,
    /// The weighted RSS per id.
    pub values: Vec<f32>,
    /// Euclidean norm of `values`.
    pub norm: f64,
}

impl Fingerprint {
    /// The fingerprint of a scan, its RSS weighted as `fingerprint.weighting` says.
    pub fn from_scan(scan: &Scan, cfg: &FingerprintConfig) -> Self {
        let mut ids = Vec::with_capacity(scan.readings.len());
        let mut values = Vec::with_capacity(scan.readings.len());
        for r in &scan.readings {
            if r.rss_dbm < cfg.threshold() {
                continue;
            }
            ids.push(r.bssid);
            values.push(match cfg.weighting() {
                RssWeighting::Raw => r.rss_dbm as f32,
                RssWeighting::Offset => (r.rss_dbm - cfg.offset_floor) as f32,
            });
        }
        Self::new(ids, values)
    }

    /// From sorted, distinct ids and their values.
    pub fn new(ids: Vec<u32>, values: Vec<f32>) -> Self {
        debug_assert!(ids.windows(2).all(|w| w[0] < w[1]));
        let norm = values
            .iter()
            .map(|v| (*v as f64) * (*v as f64))
            .sum::<f64>()
            .sqrt();
        Fingerprint { ids, values, norm }
    }

    /// Number of access points in the fingerprint.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when it has no access points or a zero norm (it is then similar to nothing).
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty() || self.norm == 0.0
    }

    /// The cosine similarity, 0 when either is empty.
    pub fn similarity(&self, other: &Fingerprint) -> f64 {
        if self.is_empty() || other.is_empty() {
            return 0.0;
        }
        let (mut i, mut j, mut dot) = (0, 0, 0.0f64);
        while i < self.ids.len() && j < other.ids.len() {
            match self.ids[i].cmp(&other.ids[j]) {
                std::cmp::Ordering::Less => i += 1,
                std::cmp::Ordering::Greater => j += 1,
                std::cmp::Ordering::Equal => {
                    dot += self.values[i] as f64 * other.values[j] as f64;
                    i += 1;
                    j += 1;
                }
            }
        }
        dot / (self.norm * other.norm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dataset::Reading;

    fn scan(r: &[(u32, f64)]) -> Scan {
        Scan {
            t: 0.0,
            readings: r
                .iter()
                .map(|&(b, rss)| Reading {
                    bssid: b,
                    rss_dbm: rss,
                })
                .collect(),
        }
    }

    #[test]
    fn similarity_of_hand_made_fingerprints() {
        let cfg = FingerprintConfig::default();
        let a = Fingerprint::from_scan(&scan(&[(1, -50.0), (2, -60.0), (3, -80.0)]), &cfg);
        let b = Fingerprint::from_scan(&scan(&[(2, -60.0), (4, -65.0)]), &cfg);
        // AP 3 is below theta_r = -70 and dropped.
        assert_eq!(a.ids, vec![1, 2]);
        let expect = (60.0 * 60.0)
            / ((50.0f64 * 50.0 + 60.0 * 60.0).sqrt() * (60.0f64 * 60.0 + 65.0 * 65.0).sqrt());
        assert!((a.similarity(&b) - expect).abs() < 1e-12);
        assert!((a.similarity(&a) - 1.0).abs() < 1e-12);
        assert_eq!(a.similarity(&Fingerprint::default()), 0.0);
        let off = FingerprintConfig {
            weighting: Some(RssWeighting::Offset),
            ..cfg
        };
        let a = Fingerprint::from_scan(&scan(&[(1, -50.0), (2, -60.0)]), &off);
        let b = Fingerprint::from_scan(&scan(&[(2, -60.0), (4, -65.0)]), &off);
        let expect = (40.0 * 40.0)
            / ((50.0f64 * 50.0 + 40.0 * 40.0).sqrt() * (40.0f64 * 40.0 + 35.0 * 35.0).sqrt());
        assert!((a.similarity(&b) - expect).abs() < 1e-12);
    }
}
