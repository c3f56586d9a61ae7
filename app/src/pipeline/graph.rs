//! The graph stage: the pose graph of the tracks and what joins them (`crate::stages::graph`); under
//! the common start, warnings for tracks whose heading relative to the others it barely observes.
use super::diagnostics::Diagnostics;
use super::motion::Walks;
use crate::config::{Config, StartProtocol};
use crate::dataset::Dataset;
use crate::error::Result;
use crate::stages::fingerprints::Fingerprint;
use crate::stages::graph::{build_graph, weakly_oriented_tracks, BuiltGraph, WalkJoins};
use crate::stages::model::VarianceModel;

/// The pose graph of the tracks and what joins them; under the common start, warnings for tracks whose
/// heading relative to the others the graph barely observes.
pub(super) fn build(
    ds: &Dataset,
    walks: &Walks,
    fingerprints: &[Vec<Fingerprint>],
    joins: WalkJoins,
    model: &VarianceModel,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Result<BuiltGraph> {
    let tracks = &walks.tracks;
    let logs = walks.logs(ds);
    let built = build_graph(tracks, &logs, fingerprints, joins, model, cfg)?;
    // Under anchored and unknown starts each walk's first node has a compass heading prior.
    if cfg.start.protocol == StartProtocol::Common {
        let weak = weakly_oriented_tracks(tracks, &built.heading_holds, &built.heading_ties);
        if !weak.is_empty() && super::frames::may_need(ds, walks, cfg) {
            super::frames::hint(warnings);
        }
        warnings.extend(weak);
    }
    Ok(built)
}
