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
use crate::stages::motion::uses_tango;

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
    let (tracks, user_of_track) = (&walks.tracks, &walks.user_of_track);
    let logs = walks.logs(ds);
    let loops = joins.loops;
    let built = build_graph(tracks, &logs, fingerprints, joins, model, cfg)?;
    // Under anchored and unknown starts each walk's first node has a compass heading prior.
    if cfg.start.protocol == StartProtocol::Common {
        let weak = weakly_oriented_tracks(
            tracks,
            loops,
            &built.links,
            &built.heading_ties,
            cfg.start.link_heading_variance,
        );
        let tango = user_of_track
            .iter()
            .any(|&u| uses_tango(&ds.users[u], &cfg.motion));
        if !weak.is_empty() && tango && !cfg.frames.enabled {
            warnings.push(
                "if the users' odometry frames may face different ways (a VIO session starts in a yaw of its own), `[frames] enabled = true` turns them into one frame by WiFi before the loops are gated",
            );
        }
        warnings.extend(weak);
    }
    Ok(built)
}
