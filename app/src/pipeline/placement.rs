//! The placement stage (unknown starts): walks placed relative to each other from WiFi alone
//! (`crate::stages::placement`); those that cannot be are left out, named, with the reason.
use super::diagnostics::Diagnostics;
use super::fingerprints::{retain, Fingerprints};
use super::motion::Walks;
use crate::config::Config;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::stages::motion::translate;
use crate::stages::placement::Placement;
use crate::stages::seeded::UnplacedWalk;

/// Unknown starts: how the walks were placed.
pub(super) struct Placed {
    pub placement: Placement,
    /// The walks left out, and why.
    pub unplaced: Vec<UnplacedWalk>,
    /// The placement's pairs of walks, as indices of the walks kept.
    pub pairs: Vec<(usize, usize)>,
}

/// Unknown starts: places the walks from WiFi and leaves out (with a warning) those that cannot be
/// linked. Returns the placed walks, moved to where they were placed, and their fingerprints.
pub(super) fn place(
    ds: &Dataset,
    mut walks: Walks,
    mut fingerprints: Fingerprints,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Result<(Walks, Fingerprints, Placed)> {
    let p = crate::stages::placement::place(&walks.tracks, &fingerprints.raw, &cfg.placement);
    let placed: Vec<bool> = p.offsets.iter().map(Option::is_some).collect();
    let min = cfg.placement.min_inliers;
    let unplaced: Vec<UnplacedWalk> = (walks.tracks.iter().enumerate())
        .filter(|&(k, _)| !placed[k])
        .map(|(k, tr)| UnplacedWalk {
            user: tr.user.clone(),
            reason: match p.support.get(k).copied().flatten() {
                _ if p.pairs.is_empty() => format!(
                    "no two walks' WiFi matches agree on an offset (placement.min_inliers {min}): the longest walk alone sets the frame"
                ),
                Some(s) => format!(
                    "its WiFi matches to the placed walks agree on {s} node{} at most, under placement.min_inliers ({min})",
                    if s == 1 { "" } else { "s" }
                ),
                None => "none of its fingerprint matches is to a placed walk".into(),
            },
        })
        .collect();
    if unplaced.len() == walks.tracks.len() {
        return Err(Error::Invalid(format!(
            "{}: no walk could be placed from WiFi (no two walks share enough similar fingerprints; see [placement] in rfslam config --print)",
            ds.source.display()
        )));
    }
    for (tr, o) in walks.tracks.iter_mut().zip(&p.offsets) {
        if let Some(o) = o {
            translate(tr, o[0], o[1]);
        }
    }
    retain(&mut walks.tracks, &placed);
    retain(&mut walks.user_of_track, &placed);
    fingerprints.retain(&placed);
    // Each walk's index among the placed ones.
    let mut next = 0;
    let new_index: Vec<Option<usize>> = placed
        .iter()
        .map(|&k| {
            next += k as usize;
            k.then_some(next - 1)
        })
        .collect();
    let pairs = p
        .links
        .iter()
        .filter(|q| q.used)
        .filter_map(|q| Some((new_index[q.a]?, new_index[q.b]?)))
        .collect();
    if !unplaced.is_empty() {
        // A crowd can leave hundreds out: name a few, report.json lists them all.
        const SHOWN: usize = 10;
        let more = unplaced.len().saturating_sub(SHOWN);
        warnings.push(format!(
            "{} of {} walks could not be placed from WiFi and are left out: {}{}",
            unplaced.len(),
            p.offsets.len(),
            (unplaced[..unplaced.len().min(SHOWN)].iter())
                .map(|u| u.user.as_str())
                .collect::<Vec<_>>()
                .join(" "),
            if more > 0 {
                format!(" and {more} more (all in report.json, \"unplaced\")")
            } else {
                String::new()
            }
        ));
    }
    let placed = Placed {
        placement: p,
        unplaced,
        pairs,
    };
    Ok((walks, fingerprints, placed))
}
