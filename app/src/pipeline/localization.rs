//! Anchored starts: the walks with no waypoint, placed on the anchored walks' map after the solve (as
//! `rfslam localize` places a walk), each held by its chain links to them at their solved ends.
use super::diagnostics::Diagnostics;
use super::motion::Walks;
use super::result::Estimate;
use crate::config::Config;
use crate::dataset::Dataset;
use crate::stages::chain::ChainLink;
use crate::stages::localize::{self, LocalizedWalk, PlaceTie, RadioMap};
use crate::stages::motion::Track;
use rayon::prelude::*;

/// Localises each unanchored walk on the map of the anchored walks (`walks`, solved as `estimate`).
/// `unanchored_links` are the chain links between an anchored walk and an unanchored one
/// (`tracks.len() + k` is `unanchored[k]`). A walk that cannot be placed is named in a warning, and so are those placed with a small
/// margin.
pub(super) fn localize_walks(
    ds: &Dataset,
    walks: &Walks,
    estimate: &Estimate,
    unanchored: Vec<(usize, Track)>,
    unanchored_links: &[ChainLink],
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Vec<LocalizedWalk> {
    let users: Vec<usize> = unanchored.iter().map(|w| w.0).collect();
    let placed = try_localize(ds, walks, estimate, unanchored, unanchored_links, cfg);
    let mut localized = Vec::new();
    for (u, p) in users.into_iter().zip(placed) {
        match p {
            Ok(w) => localized.push(w),
            Err(e) => warnings.push(format!("{}: not localised: {e}", ds.users[u].name)),
        }
    }
    let unsure: Vec<&str> = localized
        .iter()
        .filter(|w| w.placed.fit.margin < localize::UNSURE_MARGIN)
        .map(|w| w.track.user.as_str())
        .collect();
    if !unsure.is_empty() {
        warnings.push(format!(
            "{} of {} localised walks fit a place {} m or more away almost as well (margin under {}: report.json's fit_margin), so they may be placed in the wrong corridor: {}",
            unsure.len(),
            localized.len(),
            localize::AMBIGUITY_DISTANCE,
            localize::UNSURE_MARGIN,
            unsure.join(" ")
        ));
    }
    localized
}

/// [`localize_walks`]'s fits, one per walk of `unanchored` in its order: the placed walk, or why it
/// could not be placed.
pub(super) fn try_localize(
    ds: &Dataset,
    walks: &Walks,
    estimate: &Estimate,
    unanchored: Vec<(usize, Track)>,
    unanchored_links: &[ChainLink],
    cfg: &Config,
) -> Vec<crate::Result<LocalizedWalk>> {
    let (tracks, user_of_track) = (&walks.tracks, &walks.user_of_track);
    let (estimate, covariances) = (&estimate.poses, estimate.covariances.as_deref());
    let scans = |t: usize| ds.users[user_of_track[t]].scans.as_slice();
    let map = RadioMap::of_walks(tracks, estimate, covariances, scans, cfg);
    let n = tracks.len();
    let ties_of = |k: usize, track: &Track| -> Vec<PlaceTie> {
        let me = n + k;
        let at = |t: usize, node: usize| [estimate[t][node].x, estimate[t][node].y];
        unanchored_links
            .iter()
            .filter_map(|l| {
                if l.to == me {
                    let last = tracks[l.from].nodes.len() - 1;
                    Some((0, at(l.from, last), l.sigma))
                } else if l.from == me {
                    Some((track.nodes.len() - 1, at(l.to, 0), l.sigma))
                } else {
                    None
                }
            })
            .map(|(node, position, sigma)| PlaceTie {
                node,
                position,
                sigma,
            })
            .collect()
    };
    unanchored
        .into_par_iter()
        .enumerate()
        .map(|(k, (u, track))| {
            let ties = ties_of(k, &track);
            localize::localize_track(u, &ds.users[u], track, &map, &ties, cfg)
        })
        .collect()
}
