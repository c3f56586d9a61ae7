//! The variance model (the paper's "Model Training"): from fingerprint pairs whose odometric travel
//! between them along one track is short (< 100 m, where dead reckoning is trusted), training samples
//! `(s_k, d_k)` of similarity and odometric distance; then, per similarity bin of width `r`,
//! `var(d|s) = (1 / c) sum d_k^2` (the mean squared distance: loop edges have a zero transform).
//!
//! Bins with fewer than `min_bin_samples` samples are not trusted: each borrows the variance of the
//! nearest trusted bin towards *lower* similarity (a larger, conservative variance), or towards higher
//! similarity when there is none below. A model with no trusted bin is an error. Models are saved and
//! loaded as JSON (`--model FILE`) so one building's model can serve another.
use crate::config::{ModelConfig, ModelWindow};
use crate::error::{Error, Result};
use crate::stages::fingerprints::Fingerprint;
use crate::stages::motion::Track;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One similarity bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModelBin {
    /// The similarity the bin starts at (inclusive).
    pub lo: f64,
    /// The similarity the bin ends at (exclusive; the last bin also holds 1).
    pub hi: f64,
    /// Training samples in the bin.
    pub count: usize,
    /// Mean squared distance of the bin's own samples, m^2 (none when empty).
    pub mean_sq_distance: Option<f64>,
    /// The variance used, m^2: the bin's own, or borrowed.
    pub variance: f64,
    /// Index of the bin the variance was borrowed from, when the bin has too few samples.
    pub borrowed_from: Option<usize>,
}

/// The trained lookup table `var(d|s)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarianceModel {
    /// The similarity bin width `r` (with centred windows, each window's width).
    pub bin_size: f64,
    /// Fixed bins of width `bin_size`, or centred windows tabulated every [`CENTERED_STEP`].
    #[serde(default)]
    pub window: ModelWindow,
    /// The bins, ascending in similarity from 0 to 1.
    pub bins: Vec<ModelBin>,
    /// Number of training samples `(s, d)` the model was trained on.
    pub training_pairs: usize,
    /// The fewest samples a bin needs to be trusted (`model.min_bin_samples`).
    pub min_bin_samples: usize,
    /// A thinned sample of the training pairs `(s, d)` for plots.
    pub scatter: Vec<(f32, f32)>,
    /// The fingerprint measure its similarities were computed with (the run sets it; absent in older
    /// model files): a model is only meaningful with the same measure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<crate::config::FingerprintConfig>,
}

/// The lookup step of a model with centred windows.
pub const CENTERED_STEP: f64 = 0.01;

/// Training samples of one or more tracks: `(similarity, odometric distance)`.
pub fn training_samples(
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    cfg: &ModelConfig,
) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for (track, fps) in tracks.iter().zip(fingerprints) {
        let nodes = &track.nodes;
        // For each node, the end of the nodes less than `max_training_distance` further along the track.
        let mut ends = Vec::with_capacity(nodes.len());
        let mut end = 0;
        for a in 0..nodes.len() {
            end = end.max(a + 1);
            while end < nodes.len()
                && nodes[end].distance - nodes[a].distance < cfg.max_training_distance
            {
                end += 1;
            }
            ends.push(end);
        }
        // Thin evenly, not cut, when a long track has too many pairs.
        let count: usize = ends.iter().enumerate().map(|(a, e)| e - a - 1).sum();
        let stride = count.div_ceil(cfg.max_pairs_per_track.max(1)).max(1);
        let mut k = 0usize;
        for (a, &end) in ends.iter().enumerate() {
            for b in (a + 1)..end {
                k += 1;
                if !k.is_multiple_of(stride) || fps[a].is_empty() || fps[b].is_empty() {
                    continue;
                }
                let (pa, pb) = (nodes[a].pose, nodes[b].pose);
                let d = ((pa.x - pb.x).powi(2) + (pa.y - pb.y).powi(2)).sqrt();
                out.push((fps[a].similarity(&fps[b]), d));
            }
        }
    }
    out
}

impl VarianceModel {
    /// Bins the samples.
    pub fn train(samples: &[(f64, f64)], cfg: &ModelConfig) -> Result<Self> {
        let r = cfg.bin_size;
        let step = Self::step_of(cfg.window, r);
        let n = (1.0 / step).ceil() as usize;
        let mut sum = vec![0.0f64; n];
        let mut count = vec![0usize; n];
        match cfg.window {
            ModelWindow::Fixed => {
                for &(s, d) in samples {
                    let k = Self::index(s, step, n);
                    sum[k] += d * d;
                    count[k] += 1;
                }
            }
            ModelWindow::Centered => {
                // Prefix sums over the samples sorted by similarity: each window is two binary searches.
                let mut sorted: Vec<(f64, f64)> =
                    samples.iter().map(|&(s, d)| (s, d * d)).collect();
                sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
                let mut prefix = Vec::with_capacity(sorted.len() + 1);
                prefix.push(0.0);
                for &(_, d2) in &sorted {
                    prefix.push(prefix.last().unwrap() + d2);
                }
                for k in 0..n {
                    let c = (k as f64 + 0.5) * step;
                    let lo = sorted.partition_point(|p| p.0 < c - 0.5 * r);
                    let hi = sorted.partition_point(|p| p.0 <= c + 0.5 * r);
                    count[k] = hi - lo;
                    sum[k] = prefix[hi] - prefix[lo];
                }
            }
        }
        let mut bins: Vec<ModelBin> = (0..n)
            .map(|k| ModelBin {
                lo: k as f64 * step,
                hi: ((k + 1) as f64 * step).min(1.0),
                count: count[k],
                mean_sq_distance: (count[k] > 0).then(|| sum[k] / count[k] as f64),
                variance: f64::NAN,
                borrowed_from: None,
            })
            .collect();
        let trusted: Vec<usize> = (0..n)
            .filter(|&k| count[k] >= cfg.min_bin_samples.max(1))
            .collect();
        if trusted.is_empty() {
            return Err(Error::Invalid(format!(
                "cannot train the variance model: {} training pairs, no similarity bin has {} (model.min_bin_samples)",
                samples.len(),
                cfg.min_bin_samples
            )));
        }
        for k in 0..n {
            if trusted.contains(&k) {
                bins[k].variance = bins[k].mean_sq_distance.unwrap_or(0.0).max(1e-6);
            } else {
                let from = trusted
                    .iter()
                    .rev()
                    .find(|&&t| t < k)
                    .or_else(|| trusted.iter().find(|&&t| t > k))
                    .copied()
                    .expect("some bin is trusted");
                bins[k].variance = bins[from].mean_sq_distance.unwrap_or(0.0).max(1e-6);
                bins[k].borrowed_from = Some(from);
            }
        }
        let step = (samples.len() / 4000).max(1);
        let scatter = samples
            .iter()
            .step_by(step)
            .map(|&(s, d)| (s as f32, d as f32))
            .collect();
        Ok(VarianceModel {
            bin_size: r,
            window: cfg.window,
            bins,
            training_pairs: samples.len(),
            min_bin_samples: cfg.min_bin_samples,
            scatter,
            fingerprint: None,
        })
    }

    fn index(s: f64, step: f64, n: usize) -> usize {
        // The nudge puts a similarity on a bin edge into the bin it opens (0.6 / 0.2 is 2.9999999999999996).
        ((s.max(0.0) / step + 1e-9).floor() as usize).min(n - 1)
    }

    fn step_of(window: ModelWindow, r: f64) -> f64 {
        match window {
            ModelWindow::Fixed => r,
            ModelWindow::Centered => CENTERED_STEP,
        }
    }

    /// `var(d|s)`, m^2.
    pub fn variance(&self, s: f64) -> f64 {
        let step = Self::step_of(self.window, self.bin_size);
        self.bins[Self::index(s, step, self.bins.len())].variance
    }

    /// Writes the model to `path` as JSON, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self).expect("model serialises");
        crate::io::output::write_file_atomically(path, text.as_bytes())
    }

    /// Reads a model saved by [`VarianceModel::save`], checking that its bins fit its bin size and that
    /// every variance is positive.
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::error::read_text(path)?;
        let m: VarianceModel = serde_json::from_str(&text)
            .map_err(|e| Error::parse(path, e.line(), format!("not a variance model: {e}")))?;
        let n = (1.0 / Self::step_of(m.window, m.bin_size)).ceil() as usize;
        if !(m.bin_size > 0.0 && m.bin_size <= 1.0) || m.bins.len() != n {
            return Err(Error::parse(
                path,
                0,
                format!(
                    "bin_size {} does not match {} bins",
                    m.bin_size,
                    m.bins.len()
                ),
            ));
        }
        if let Some(b) = m
            .bins
            .iter()
            .find(|b| !(b.variance.is_finite() && b.variance > 0.0))
        {
            return Err(Error::parse(
                path,
                0,
                format!("bin [{}, {}) has no valid variance", b.lo, b.hi),
            ));
        }
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binning_of_hand_made_samples() {
        let cfg = ModelConfig {
            bin_size: 0.25,
            min_bin_samples: 2,
            ..Default::default()
        };
        // Bin [0.5, 0.75): distances 2 and 4 -> (4 + 16) / 2 = 10. Bin [0.75, 1]: 1, 1, 3 -> 11/3.
        // Bin [0.25, 0.5): one sample only -> borrows from [0, 0.25): 6, 8 -> 50.
        let samples = [
            (0.6, 2.0),
            (0.7, 4.0),
            (0.8, 1.0),
            (1.0, 1.0),
            (0.9, 3.0),
            (0.3, 100.0),
            (0.1, 6.0),
            (0.2, 8.0),
        ];
        let m = VarianceModel::train(&samples, &cfg).unwrap();
        assert_eq!(m.bins.len(), 4);
        assert_eq!(m.variance(0.65), 10.0);
        assert!((m.variance(1.0) - 11.0 / 3.0).abs() < 1e-12);
        assert_eq!(m.variance(0.3), 50.0);
        assert_eq!(m.bins[1].borrowed_from, Some(0));
        assert_eq!(m.bins[1].mean_sq_distance, Some(10000.0));
        // Nothing trusted below: borrow from above.
        let m = VarianceModel::train(&[(0.9, 2.0), (0.95, 2.0)], &cfg).unwrap();
        assert_eq!(m.variance(0.1), 4.0);
        assert_eq!(m.bins[0].borrowed_from, Some(3));
        // No trusted bin at all is an error, not garbage.
        assert!(VarianceModel::train(&[(0.9, 2.0)], &cfg).is_err());
    }

    #[test]
    fn centred_windows_take_the_samples_around_s() {
        let cfg = ModelConfig {
            bin_size: 0.2,
            window: ModelWindow::Centered,
            min_bin_samples: 2,
            ..Default::default()
        };
        // Around 0.755 (lookup [0.75, 0.76), window [0.655, 0.855]): 0.7 and 0.8 -> (4 + 1) / 2. Fixed
        // bins would give [0.6, 0.8) its 0.6 and 0.7 samples: (100 + 4) / 2.
        let samples = [
            (0.6, 10.0),
            (0.7, 2.0),
            (0.8, 1.0),
            (0.95, 1.0),
            (0.99, 1.0),
        ];
        let m = VarianceModel::train(&samples, &cfg).unwrap();
        assert_eq!(m.bins.len(), 100);
        assert_eq!(m.variance(0.755), 2.5);
        // Around 0.975 ([0.875, 1]): the two top samples.
        assert_eq!(m.variance(0.975), 1.0);
        // Below every sample: nothing trusted below, so the nearest trusted window above is borrowed.
        let low = m.variance(0.1);
        assert!(m.bins[10].borrowed_from.is_some());
        assert_eq!(low, m.bins[m.bins[10].borrowed_from.unwrap()].variance);
        let fixed = VarianceModel::train(
            &samples,
            &ModelConfig {
                window: ModelWindow::Fixed,
                ..cfg.clone()
            },
        )
        .unwrap();
        assert_eq!(fixed.variance(0.755), 52.0);
        // Saved and loaded with its window.
        let p = std::env::temp_dir().join(format!("rfslam-model-c-{}.json", std::process::id()));
        m.save(&p).unwrap();
        let back = VarianceModel::load(&p).unwrap();
        assert_eq!(back.window, ModelWindow::Centered);
        for s in [0.0, 0.31, 0.755, 0.86, 0.975, 1.0] {
            assert_eq!(back.variance(s), m.variance(s));
        }
        std::fs::remove_file(&p).unwrap();
    }

    #[test]
    fn saves_and_loads_json() {
        let cfg = ModelConfig {
            bin_size: 0.2,
            min_bin_samples: 1,
            ..Default::default()
        };
        let m = VarianceModel::train(&[(0.1, 3.0), (0.9, 1.0)], &cfg).unwrap();
        let p = std::env::temp_dir().join(format!("rfslam-model-{}.json", std::process::id()));
        m.save(&p).unwrap();
        assert_eq!(VarianceModel::load(&p).unwrap(), m);
        std::fs::write(&p, "{\"bin_size\": 0.2}").unwrap();
        assert!(VarianceModel::load(&p)
            .unwrap_err()
            .to_string()
            .contains("not a variance model"));
        std::fs::remove_file(&p).unwrap();
    }
}
