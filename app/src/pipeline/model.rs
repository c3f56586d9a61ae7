//! The model training stage: var(d|s) learned from short-term odometry (`crate::stages::model`), or
//! given.
use super::diagnostics::Diagnostics;
use crate::config::Config;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::stages::fingerprints::Fingerprint;
use crate::stages::model::{training_samples, VarianceModel};
use crate::stages::motion::Track;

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
