//! The fingerprint stage: a fingerprint at every node (`crate::stages::fingerprints`), and the ones
//! the loop method finds its loops among.
use super::diagnostics::Diagnostics;
use super::motion::Walks;
use crate::config::Config;
use crate::dataset::Dataset;
use crate::stages::fingerprints::Fingerprint;

/// Below this many access points per fingerprint on average, similarities say little.
const MIN_MEAN_APS: f64 = 3.0;

/// Each node's fingerprint, track by track, and the fingerprints loops are found with.
pub(super) struct Fingerprints {
    pub raw: Vec<Vec<Fingerprint>>,
    /// The loop method's own fingerprints (`LoopFinder::prepare`; the consensus's are summed over
    /// `loops.smoothing` neighbours of their walk); none when it uses them as they are.
    prepared: Option<Vec<Vec<Fingerprint>>>,
}

impl Fingerprints {
    /// The fingerprints loops are found with, and var(d|s) is learned on.
    pub fn for_loops(&self) -> &[Vec<Fingerprint>] {
        self.prepared.as_deref().unwrap_or(&self.raw)
    }

    /// Keeps the walks `keep` says to (smoothing is within a walk, so what is kept is unchanged).
    pub fn retain(&mut self, keep: &[bool]) {
        retain(&mut self.raw, keep);
        if let Some(s) = &mut self.prepared {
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
    let prepared = crate::stages::loops::finder(&cfg.loops).prepare(&raw);
    Fingerprints { raw, prepared }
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
