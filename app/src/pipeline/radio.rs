//! The fingerprint and model-training stages: a fingerprint at every node, and var(d|s) learned from
//! short-term odometry (or given).
use super::tracks::Walks;
use crate::config::{Config, LoopConfig, LoopMethod};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::pipeline::diagnostics::Diagnostics;
use crate::stages::fingerprints::Fingerprint;
use crate::stages::loops::LoopCandidate;
use crate::stages::model::{training_samples, VarianceModel};
use crate::stages::motion::Track;

/// Below this many access points per fingerprint on average, similarities say little.
const MIN_MEAN_APS: f64 = 3.0;

/// Each node's fingerprint, track by track, and the fingerprints loops are found with.
pub(super) struct Fingerprints {
    pub raw: Vec<Vec<Fingerprint>>,
    /// Under `loops.method = "consensus"`, the fingerprints summed over `loops.smoothing` neighbours
    /// of their walk; none under the paper's method, which uses them as they are.
    smoothed: Option<Vec<Vec<Fingerprint>>>,
}

impl Fingerprints {
    /// The fingerprints loops are found with, and var(d|s) is learned on.
    pub fn for_loops(&self) -> &[Vec<Fingerprint>] {
        self.smoothed.as_deref().unwrap_or(&self.raw)
    }

    /// The loop detection stage: the loop candidates, by `loops.method`.
    pub fn candidates(&self, tracks: &[Track], cfg: &LoopConfig) -> Vec<LoopCandidate> {
        match &self.smoothed {
            Some(fps) => crate::stages::loops::consensus_candidates(tracks, fps, cfg),
            None => crate::stages::loops::find_candidates(tracks, &self.raw, cfg),
        }
    }

    /// Keeps the walks `keep` says to (smoothing is within a walk, so what is kept is unchanged).
    pub fn retain(&mut self, keep: &[bool]) {
        retain(&mut self.raw, keep);
        if let Some(s) = &mut self.smoothed {
            retain(s, keep);
        }
    }
}

/// Keeps the items of `items` that `keep` marks.
pub(super) fn retain<T>(items: &mut Vec<T>, keep: &[bool]) {
    debug_assert_eq!(items.len(), keep.len());
    let mut k = keep.iter();
    items.retain(|_| *k.next().unwrap_or(&false));
}

/// The fingerprint stage: the fingerprint of every node's scan, track by track.
pub(super) fn fingerprints(
    ds: &Dataset,
    walks: &Walks,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Fingerprints {
    let raw: Vec<Vec<Fingerprint>> = walks
        .tracks
        .iter()
        .zip(&walks.user_of_track)
        .map(|(tr, &u)| {
            tr.nodes
                .iter()
                .map(|n| Fingerprint::from_scan(&ds.users[u].scans[n.scan], &cfg.fingerprint))
                .collect()
        })
        .collect();
    if let Some(w) = thin_fingerprints(&raw, cfg.fingerprint.threshold()) {
        warnings.push(w);
    }
    let smoothed = (cfg.loops.method() == LoopMethod::Consensus)
        .then(|| crate::stages::loops::smoothed(&raw, cfg.loops.smoothing));
    Fingerprints { raw, smoothed }
}

/// A warning when the fingerprints hold too few access points above the threshold: the cosine of two
/// one-AP fingerprints is 1 wherever that AP is heard, so such loops join places far apart.
fn thin_fingerprints(fingerprints: &[Vec<Fingerprint>], rss_threshold: f64) -> Option<String> {
    let all: Vec<&Fingerprint> = fingerprints.iter().flatten().collect();
    let mean = all.iter().map(|f| f.len()).sum::<usize>() as f64 / all.len().max(1) as f64;
    (mean < MIN_MEAN_APS).then(|| {
        let empty = all.iter().filter(|f| f.is_empty()).count();
        format!(
            "fingerprints hold {mean:.1} access points on average above theta_r = {rss_threshold} dBm \
             ({empty} of {} hold none): similarities of so few APs say little about place, so loops may \
             join distant places; a lower fingerprint.rss_threshold keeps more",
            all.len()
        )
    })
}

/// The training stage: the variance model `given` (trained elsewhere), or trained on these tracks.
/// Bins too thin to trust are named in a warning.
pub(super) fn model(
    ds: &Dataset,
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    given: Option<&VarianceModel>,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Result<VarianceModel> {
    let model = match given {
        Some(m) => {
            if let Some(f) = m.fingerprint.as_ref().filter(|f| **f != cfg.fingerprint) {
                warnings.push(format!(
                    "the given variance model was trained on fingerprints of RSS >= {} dBm ({} weighting), this run reads them at {} dBm ({}): its var(d|s) may not fit these similarities",
                    f.threshold(),
                    f.weighting().name(),
                    cfg.fingerprint.threshold(),
                    cfg.fingerprint.weighting().name()
                ));
            }
            m.clone()
        }
        None => VarianceModel::train(
            &training_samples(tracks, fingerprints, &cfg.model),
            &cfg.model,
        )
        .map(|mut m| {
            m.fingerprint = Some(cfg.fingerprint.clone());
            m
        })
        .map_err(|e| {
            Error::Invalid(format!(
                "{}: {e}; a dataset this small cannot train var(d|s) itself: give it a model trained on a larger one (--model OUT/model.json)",
                ds.source.display()
            ))
        })?,
    };
    let thin: Vec<String> = model
        .bins
        .iter()
        .filter(|b| b.borrowed_from.is_some())
        .map(|b| format!("[{:.2}, {:.2})", b.lo, b.hi))
        .collect();
    if !thin.is_empty() {
        warnings.push(format!(
            "variance model: {} bin(s) with fewer than {} samples borrow a neighbour's variance: {}",
            thin.len(),
            model.min_bin_samples,
            thin.join(" ")
        ));
    }
    Ok(model)
}
