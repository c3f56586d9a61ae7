//! Fingerprints at known positions: the map `rfslam localize` places walks on, as `rfslam run` writes it
//! (`radio_map.json`) or built from a solved run's walks.
use crate::config::{Config, FingerprintConfig};
use crate::dataset::limits::Quantity;
use crate::dataset::{BssidTable, Reading, Scan};
use crate::error::{Error, Result};
use crate::stages::fingerprints::Fingerprint;
use crate::stages::motion::Track;
use rfslam_graph::variables::Pose2;
use serde::Deserialize;
use std::path::Path;

/// Fingerprints at known positions, with an inverted index (per access point, the fingerprints that hear
/// it) so a query touches only the fingerprints it shares an access point with.
#[derive(Clone, Debug, Default)]
pub struct RadioMap {
    positions: Vec<[f64; 2]>,
    fingerprints: Vec<Fingerprint>,
    /// Per BSSID id: `(fingerprint, value)`, in insertion order.
    postings: Vec<Vec<(u32, f32)>>,
    /// Per fingerprint, its position covariance `[xx, xy, yy]` (m^2) when the map carries them
    /// (`solver.marginals`); empty otherwise.
    pub(super) covariances: Vec<[f64; 3]>,
    /// The measure its fingerprints were read with (a walk placed on it must be read the same way).
    measure: FingerprintConfig,
    /// The measure `radio_map.json` recorded, when the config chose another one instead.
    overridden: Option<FingerprintConfig>,
}

impl RadioMap {
    /// Reads `radio_map.json` as `rfslam run` writes it; its BSSIDs are interned into `bssids` so the
    /// map's fingerprints and a walk read with the same table share ids.
    pub fn load(path: &Path, bssids: &mut BssidTable, cfg: &Config) -> Result<Self> {
        #[derive(Deserialize)]
        struct Entry {
            x: f64,
            y: f64,
            #[serde(default)]
            cov: Option<[f64; 3]>,
            readings: Vec<(u32, f64)>,
        }
        #[derive(Deserialize)]
        struct File {
            bssids: Vec<String>,
            /// The measure the run that wrote it read fingerprints with (absent in older maps).
            #[serde(default)]
            fingerprint: Option<FingerprintConfig>,
            fingerprints: Vec<Entry>,
        }
        let text = crate::error::read_text(path)?;
        let f: File = serde_json::from_str(&text)
            .map_err(|e| Error::parse(path, e.line(), format!("not a radio map: {e}")))?;
        let ids: Vec<u32> = f.bssids.iter().map(|b| bssids.intern(b)).collect();
        // The map's own measure, unless the config chooses one.
        let recorded = match f.fingerprint {
            Some(m) => {
                let c = Config {
                    fingerprint: m.clone(),
                    ..Default::default()
                };
                c.validate().map_err(|e| {
                    let why = match e {
                        Error::Options(m) => m,
                        other => other.to_string(),
                    };
                    Error::Invalid(format!(
                        "{}: its fingerprint measure: {why}",
                        path.display()
                    ))
                })?;
                Some(m.resolved())
            }
            None => None,
        };
        let chosen = cfg.fingerprint.rss_threshold.is_some() || cfg.fingerprint.weighting.is_some();
        let mut map = match &recorded {
            Some(m) if !chosen => RadioMap::with_measure(m),
            _ => RadioMap::with_measure(&cfg.fingerprint),
        };
        map.overridden = recorded.filter(|m| *m != map.measure);
        for (k, e) in f.fingerprints.iter().enumerate() {
            if !(e.x.is_finite() && e.y.is_finite()) {
                return Err(Error::Invalid(format!(
                    "{}: fingerprint {k} has a non-finite position",
                    path.display()
                )));
            }
            // The dataset readers' ranges: a position 1e12 m off would size the localisation's raster.
            let coordinate = |v: f64| Quantity::Coordinate.out_of_range(v);
            if let Some(why) = coordinate(e.x).or_else(|| coordinate(e.y)) {
                return Err(Error::Invalid(format!(
                    "{}: fingerprint {k}'s position: {why}",
                    path.display()
                )));
            }
            let mut readings = Vec::with_capacity(e.readings.len());
            for &(b, rss) in &e.readings {
                if let Some(why) = Quantity::Rss.out_of_range(rss) {
                    return Err(Error::Invalid(format!(
                        "{}: fingerprint {k}'s RSS: {why}",
                        path.display()
                    )));
                }
                let id = *ids.get(b as usize).ok_or_else(|| {
                    Error::Invalid(format!(
                        "{}: fingerprint {k} names BSSID index {b}, beyond the {} listed",
                        path.display(),
                        ids.len()
                    ))
                })?;
                readings.push(Reading {
                    bssid: id,
                    rss_dbm: rss,
                });
            }
            readings.sort_by_key(|r| r.bssid);
            readings.dedup_by_key(|r| r.bssid);
            let fp = Fingerprint::from_scan(&Scan { t: 0.0, readings }, &map.measure);
            map.insert([e.x, e.y], fp);
            if let Some(c) = e.cov {
                if !is_covariance(&c) {
                    return Err(Error::Invalid(format!(
                        "{}: fingerprint {k} has a covariance {c:?} that is not positive semi-definite",
                        path.display()
                    )));
                }
                map.covariances.push(c);
            }
        }
        if !map.covariances.is_empty() && map.covariances.len() != map.len() {
            return Err(Error::Invalid(format!(
                "{}: {} of {} fingerprints have a covariance: all or none must",
                path.display(),
                map.covariances.len(),
                map.len()
            )));
        }
        if map.is_empty() {
            return Err(Error::Invalid(format!(
                "{}: the radio map is empty",
                path.display()
            )));
        }
        Ok(map)
    }

    /// The map of solved walks: every node's fingerprint at its pose in `estimate` (one pose per node of
    /// `tracks`), `scans(t)` being track `t`'s user's scans; with `covariances` (a run's, one per node),
    /// each position's uncertainty too. `cfg` is the run's (`PipelineResult::config`), so the map reads
    /// fingerprints as the run did.
    pub fn of_walks<'a>(
        tracks: &[Track],
        estimate: &[Vec<Pose2>],
        covariances: Option<&[Vec<[f64; 3]>]>,
        scans: impl Fn(usize) -> &'a [Scan],
        cfg: &Config,
    ) -> Self {
        let mut map = RadioMap::with_measure(&cfg.fingerprint);
        for (t, (tr, est)) in tracks.iter().zip(estimate).enumerate() {
            let scans = scans(t);
            for (n, p) in tr.nodes.iter().zip(est) {
                map.push([p.x, p.y], &scans[n.scan]);
            }
        }
        if let Some(c) = covariances {
            map.covariances = c.iter().flatten().copied().collect();
            debug_assert_eq!(map.covariances.len(), map.len());
        }
        map
    }

    /// Fingerprint `j`'s position covariance `[xx, xy, yy]`, when the map carries them.
    pub fn covariance(&self, j: usize) -> Option<[f64; 3]> {
        self.covariances.get(j).copied()
    }

    /// Whether the map carries position covariances.
    pub fn has_covariances(&self) -> bool {
        !self.covariances.is_empty()
    }

    /// An empty map whose fingerprints are read with `measure` (unset keys: the paper's).
    pub fn with_measure(measure: &FingerprintConfig) -> Self {
        RadioMap {
            measure: measure.resolved(),
            ..Default::default()
        }
    }

    /// The measure the map's fingerprints were read with: a walk placed on it is read the same way.
    pub fn measure(&self) -> &FingerprintConfig {
        &self.measure
    }

    /// The measure the map's file recorded, when the config chose another (`measure`) instead.
    pub fn overridden_measure(&self) -> Option<&FingerprintConfig> {
        self.overridden.as_ref()
    }

    /// Adds `scan`'s fingerprint, read with the map's measure, at `position`.
    pub fn push(&mut self, position: [f64; 2], scan: &Scan) {
        self.insert(position, Fingerprint::from_scan(scan, &self.measure));
    }

    /// Adds `fingerprint` at `position` ([x, y] m), indexing its access points.
    pub fn insert(&mut self, position: [f64; 2], fingerprint: Fingerprint) {
        let g = self.fingerprints.len() as u32;
        if !fingerprint.is_empty() {
            for (&id, &v) in fingerprint.ids.iter().zip(&fingerprint.values) {
                let id = id as usize;
                if self.postings.len() <= id {
                    self.postings.resize(id + 1, Vec::new());
                }
                self.postings[id].push((g, v));
            }
        }
        self.positions.push(position);
        self.fingerprints.push(fingerprint);
    }

    /// Whether some map fingerprint holds access point `id`.
    pub fn hears(&self, id: u32) -> bool {
        self.postings
            .get(id as usize)
            .is_some_and(|p| !p.is_empty())
    }

    /// Number of fingerprints on the map.
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when the map has no fingerprints.
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Where fingerprint `j` is.
    pub fn position(&self, j: usize) -> [f64; 2] {
        self.positions[j]
    }

    /// Fingerprint `j`.
    pub fn fingerprint(&self, j: usize) -> &Fingerprint {
        &self.fingerprints[j]
    }

    /// The `k` most similar map fingerprints at least `threshold` similar among those sharing an access
    /// point with `f`: `(similarity, index)`, best first (ties by index). The same similarities as
    /// [`Fingerprint::similarity`], bit for bit: each dot product is summed in the same order (ascending
    /// BSSID id).
    pub fn nearest(&self, f: &Fingerprint, k: usize, threshold: f64) -> Vec<(f64, usize)> {
        Self::best_of(&self.similarities(f), k, threshold)
    }

    /// The `k` best of `similarities` (from [`RadioMap::similarities`]) at least `threshold` similar,
    /// best first (ties by index).
    pub fn best_of(similarities: &[(f64, usize)], k: usize, threshold: f64) -> Vec<(f64, usize)> {
        let mut best: Vec<(f64, usize)> = similarities
            .iter()
            .copied()
            .filter(|&(s, _)| s >= threshold)
            .collect();
        best.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        best.truncate(k);
        best
    }

    /// `f`'s similarity to every map fingerprint sharing an access point with it, `(similarity, index)`
    /// in the map's order: [`RadioMap::nearest`] unsorted and unfiltered.
    pub fn similarities(&self, f: &Fingerprint) -> Vec<(f64, usize)> {
        if f.is_empty() {
            return Vec::new();
        }
        let mut terms: Vec<(u32, f64)> = Vec::new();
        for (&id, &v) in f.ids.iter().zip(&f.values) {
            if let Some(list) = self.postings.get(id as usize) {
                terms.extend(list.iter().map(|&(g, w)| (g, v as f64 * w as f64)));
            }
        }
        // Stable: each fingerprint's terms stay in BSSID order.
        terms.sort_by_key(|t| t.0);
        terms
            .chunk_by(|a, b| a.0 == b.0)
            .map(|run| {
                let g = run[0].0 as usize;
                let dot = run.iter().fold(0.0f64, |d, t| d + t.1);
                (dot / (f.norm * self.fingerprints[g].norm), g)
            })
            .collect()
    }
}

fn is_covariance(c: &[f64; 3]) -> bool {
    c.iter().all(|v| v.is_finite()) && c[0] >= 0.0 && c[2] >= 0.0 && c[0] * c[2] >= c[1] * c[1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_written_map_keeps_its_covariances_and_bad_ones_are_refused() {
        let dir = std::env::temp_dir().join(format!("rfslam-map-cov-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, covs: [&str; 2]| {
            let path = dir.join(name);
            let text = format!(
                r#"{{"frame": "f", "bssids": ["aa:00:00:00:00:01"], "fingerprints": [
                    {{"user": "u", "t": 0.0, "x": 1.0, "y": 2.0, "theta": 0.0{}, "readings": [[0, -50.0]]}},
                    {{"user": "u", "t": 1.0, "x": 2.0, "y": 2.0, "theta": 0.0{}, "readings": [[0, -60.0]]}}]}}"#,
                covs[0], covs[1]
            );
            std::fs::write(&path, text).unwrap();
            RadioMap::load(&path, &mut BssidTable::default(), &Config::default())
        };
        let map = write(
            "ok.json",
            [r#", "cov": [0.5, 0.1, 0.4]"#, r#", "cov": [0.0, 0.0, 0.0]"#],
        )
        .unwrap();
        assert_eq!(map.covariance(0), Some([0.5, 0.1, 0.4]));
        assert_eq!(map.covariance(1), Some([0.0; 3]));
        let plain = write("plain.json", ["", ""]).unwrap();
        assert!(!plain.has_covariances() && plain.covariance(0).is_none());
        let e = write(
            "bad.json",
            [r#", "cov": [0.1, 0.5, 0.1]"#, r#", "cov": [0.0, 0.0, 0.0]"#],
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("fingerprint 0") && e.contains("positive semi-definite"),
            "{e}"
        );
        let e = write("half.json", [r#", "cov": [0.1, 0.0, 0.1]"#, ""])
            .unwrap_err()
            .to_string();
        assert!(e.contains("1 of 2 fingerprints have a covariance"), "{e}");
        // Positions and RSS beyond what a dataset holds: a 1e308 position once sized a raster.
        let ok = std::fs::read_to_string(dir.join("plain.json")).unwrap();
        for (name, from, to, want) in [
            (
                "far.json",
                r#""x": 2.0"#,
                r#""x": 1e308"#,
                "fingerprint 1's position: 1e308 is beyond 1e6 m",
            ),
            (
                "loud.json",
                "-60.0]",
                "50.0]",
                "fingerprint 1's RSS: 50 is outside -200..0 dBm",
            ),
        ] {
            let path = dir.join(name);
            std::fs::write(&path, ok.replace(from, to)).unwrap();
            let e = RadioMap::load(&path, &mut BssidTable::default(), &Config::default())
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{e}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_written_map_is_read_with_the_measure_it_records_unless_the_config_chooses() {
        use crate::config::RssWeighting;
        let dir = std::env::temp_dir().join(format!("rfslam-map-measure-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, measure: &str| {
            let path = dir.join(name);
            std::fs::write(
                &path,
                format!(
                    r#"{{"frame": "f", "bssids": ["aa:00:00:00:00:01", "aa:00:00:00:00:02"]{measure},
                    "fingerprints": [{{"user": "u", "t": 0.0, "x": 1.0, "y": 2.0, "theta": 0.0,
                    "readings": [[0, -50.0], [1, -75.0]]}}]}}"#
                ),
            )
            .unwrap();
            path
        };
        let load =
            |path: &Path, cfg: &Config| RadioMap::load(path, &mut BssidTable::default(), cfg);
        let offset = write(
            "offset.json",
            r#", "fingerprint": {"rss_threshold": -80.0, "weighting": "offset", "offset_floor": -100.0}"#,
        );
        let map = load(&offset, &Config::default()).unwrap();
        assert_eq!(
            map.measure(),
            &FingerprintConfig::new(-80.0, RssWeighting::Offset)
        );
        assert!(map.overridden_measure().is_none());
        // -75 dBm is kept at -80, and strengths are over the floor.
        assert_eq!(map.fingerprint(0).values, vec![50.0, 25.0]);
        // A config that chooses a measure wins, and says what the map had.
        let mut raw = Config::default();
        raw.fingerprint.weighting = Some(RssWeighting::Raw);
        let map = load(&offset, &raw).unwrap();
        assert_eq!(
            map.measure(),
            &FingerprintConfig::new(-70.0, RssWeighting::Raw)
        );
        assert_eq!(
            map.overridden_measure(),
            Some(&FingerprintConfig::new(-80.0, RssWeighting::Offset))
        );
        assert_eq!(map.fingerprint(0).values, vec![-50.0]);
        // Older maps record none: the config's (the paper's when unset).
        let old = write("old.json", "");
        let map = load(&old, &Config::default()).unwrap();
        assert_eq!(
            map.measure(),
            &FingerprintConfig::new(-70.0, RssWeighting::Raw)
        );
        let bad = write(
            "bad.json",
            r#", "fingerprint": {"rss_threshold": 5.0, "weighting": "raw", "offset_floor": -100.0}"#,
        );
        let e = load(&bad, &Config::default()).unwrap_err().to_string();
        assert!(
            e.contains("bad.json: its fingerprint measure") && e.contains("negative"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_index_finds_what_a_scan_of_the_whole_map_finds() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let random = |rng: &mut rand_chacha::ChaCha8Rng| {
            let mut ids: Vec<u32> = (0..rng.random_range(0..12))
                .map(|_| rng.random_range(0..40))
                .collect();
            ids.sort_unstable();
            ids.dedup();
            let values = ids
                .iter()
                .map(|_| rng.random_range(-95.0f32..-30.0))
                .collect();
            Fingerprint::new(ids, values)
        };
        let mut map = RadioMap::default();
        let all: Vec<Fingerprint> = (0..300).map(|_| random(&mut rng)).collect();
        for (k, f) in all.iter().enumerate() {
            map.insert([k as f64, 0.0], f.clone());
        }
        for _ in 0..50 {
            let q = random(&mut rng);
            for (k, threshold) in [(30, 0.0), (5, 0.5), (1000, 0.9)] {
                let mut scan: Vec<(f64, usize)> = all
                    .iter()
                    .enumerate()
                    .map(|(i, g)| (q.similarity(g), i))
                    .filter(|(s, _)| *s > 0.0 && *s >= threshold)
                    .collect();
                scan.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
                scan.truncate(k);
                let found: Vec<(f64, usize)> = map
                    .nearest(&q, k, threshold)
                    .into_iter()
                    .filter(|m| m.0 > 0.0)
                    .collect();
                assert_eq!(found, scan);
            }
        }
    }
}
