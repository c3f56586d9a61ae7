//! The placement stage (unknown starts): walks placed relative to each other from WiFi alone
//! (`crate::stages::placement`); those that cannot be wait, out of the graph, to be localised on the
//! placed walks' solved map, and join them only when that is sure. The rest are left out, named, with
//! the reason.
use super::diagnostics::Diagnostics;
use super::fingerprints::{retain, Fingerprints};
use super::motion::Walks;
use super::result::Estimate;
use crate::config::Config;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::stages::localize::LocalizedWalk;
use crate::stages::motion::{translate, Track};
use crate::stages::placement::Placement;
use crate::stages::seeded::{not_confident, Confidence, UnplacedWalk};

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
    if cfg.placement.localize_margin.is_finite() {
        walks.unanchored = (walks.tracks.iter().enumerate())
            .filter(|&(k, _)| !placed[k])
            .map(|(k, tr)| (walks.user_of_track[k], tr.clone()))
            .collect();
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
            "{} of {} walks could not be placed from WiFi pairs and {}: {}{}",
            unplaced.len(),
            p.offsets.len(),
            if cfg.placement.localize_margin.is_finite() {
                "wait to be localised on the placed walks' map"
            } else {
                "are left out"
            },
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

/// Unknown starts: the walks the pair offsets left out (`waiting`), localised on the placed walks'
/// solved map. Each round the sure ones (`placement.localize_margin`, `placement.localize_matched`)
/// are placed and join the map for the next (at `start.placed_xy_variance`), the surest first and at
/// most doubling it, until a round places none. Unlike the seeded protocol's growth the graph is not
/// solved again, so a round costs only the localisations: at most one per waiting walk. The others
/// keep their place in `placed.unplaced`, with the last round's reason.
#[allow(clippy::too_many_arguments)]
pub(super) fn localize_rest(
    ds: &Dataset,
    walks: &Walks,
    estimate: &Estimate,
    mut waiting: Vec<(usize, Track)>,
    placed: &mut Placed,
    cfg: &Config,
    progress: &super::progress::Progress,
    warnings: &mut Diagnostics,
) -> Vec<LocalizedWalk> {
    let sure = Confidence::unknown(&cfg.placement);
    let mut map = Walks {
        tracks: walks.tracks.clone(),
        user_of_track: walks.user_of_track.clone(),
        unanchored: Vec::new(),
        measured: None,
        axes: None,
    };
    let mut at = Estimate {
        poses: estimate.poses.clone(),
        refit: None,
        covariances: estimate.covariances.clone(),
        uncertainty: None,
    };
    let mut kept: Vec<LocalizedWalk> = Vec::new();
    // Why each walk still waiting is not placed, as of the last round that tried it.
    let mut why: std::collections::BTreeMap<usize, String> = Default::default();
    // Each round places one walk at least, so there are at most as many rounds as walks waiting.
    while !waiting.is_empty() {
        progress.step(&format!(
            "unknown starts: {} walks localised on the map of {} placed",
            waiting.len(),
            map.tracks.len()
        ));
        let batch = std::mem::take(&mut waiting);
        let round = super::localization::try_localize(ds, &map, &at, batch.clone(), &[], cfg);
        let mut joined = Vec::new();
        for ((u, track), fit) in batch.into_iter().zip(round) {
            // A walk with nothing to match yet may match the walks that join now: it waits too.
            let reason = match fit {
                Ok(w) => match not_confident(&w, sure, &cfg.start, None) {
                    None => {
                        joined.push(w);
                        continue;
                    }
                    Some(reason) => reason,
                },
                Err(e) => format!("it could not be localised there: {e}"),
            };
            why.insert(u, reason);
            waiting.push((u, track));
        }
        if joined.is_empty() {
            break;
        }
        // The surest first, and at most as many as the map holds: the rest wait for a larger map
        // (measured closer on the simulated crowds than all of a round's at once: docs/RESULTS.md).
        joined.sort_by(|a, b| {
            (b.placed.fit.margin.total_cmp(&a.placed.fit.margin)).then(a.user.cmp(&b.user))
        });
        // Those put off are tried again next round, which gives them their reason.
        for w in joined.split_off(map.tracks.len().clamp(1, joined.len())) {
            waiting.push((w.user, w.track));
        }
        for w in &joined {
            why.remove(&w.user);
            map.tracks.push(w.track.clone());
            map.user_of_track.push(w.user);
            at.poses.push(w.placed.poses.clone());
            if let Some(c) = at.covariances.as_mut() {
                let v = cfg.start.placed_xy_variance;
                c.push(vec![[v, 0.0, v]; w.placed.poses.len()]);
            }
        }
        kept.extend(joined);
    }
    let mut unsure = 0;
    if !kept.is_empty() {
        progress.step(&format!(
            "unknown starts: {} localised walks fitted again on the whole map",
            kept.len()
        ));
        unsure = refine(ds, &map, &at, walks.tracks.len(), &mut kept, sure, cfg);
    }
    for u in &mut placed.unplaced {
        let k = ds.users.iter().position(|d| d.name == u.user);
        if let Some(reason) = k.and_then(|k| why.get(&k)) {
            u.reason = format!("{}; on the placed walks' map, {reason}", u.reason);
        }
    }
    placed
        .unplaced
        .retain(|u| !kept.iter().any(|w| w.track.user == u.user));
    warnings.push(format!(
        "{} of the walks the WiFi pairs left out were localised on the placed walks' map and placed there (in the radio map a run writes, not in the graph); {} stay unplaced (report.json's \"unplaced\" says why){}",
        kept.len(),
        placed.unplaced.len(),
        if unsure > 0 {
            format!("; {unsure} of the placed are not sure on the whole map without themselves, and keep the place their round gave them")
        } else {
            String::new()
        }
    ));
    kept
}

/// The last pass over the walks `kept` (localised round by round; track `base + i` of `map`, placed at
/// `at`, is `kept[i]`): each is fitted again on the whole map without itself, all against the same
/// map, so the walks placed early on a small map see the ones that joined after; a new place is
/// taken when it is sure (`sure`). Leaving the walk out keeps its own nodes from holding it where it
/// is (walks placed through it still do). Returns how many were not sure there and kept their
/// round's place.
fn refine(
    ds: &Dataset,
    map: &Walks,
    at: &Estimate,
    base: usize,
    kept: &mut [LocalizedWalk],
    sure: Confidence,
    cfg: &Config,
) -> usize {
    use rayon::prelude::*;
    fn skip<T: Clone>(v: &[T], k: usize) -> Vec<T> {
        (v.iter().enumerate())
            .filter(|&(j, _)| j != k)
            .map(|(_, x)| x.clone())
            .collect()
    }
    let without = |k: usize| {
        let m = Walks {
            tracks: skip(&map.tracks, k),
            user_of_track: skip(&map.user_of_track, k),
            unanchored: Vec::new(),
            measured: None,
            axes: None,
        };
        let e = Estimate {
            poses: skip(&at.poses, k),
            refit: None,
            covariances: at.covariances.as_deref().map(|c| skip(c, k)),
            uncertainty: None,
        };
        (m, e)
    };
    let again: Vec<Option<LocalizedWalk>> = (0..kept.len())
        .into_par_iter()
        .map(|i| {
            let (m, e) = without(base + i);
            let one = vec![(kept[i].user, kept[i].track.clone())];
            let fit = super::localization::try_localize(ds, &m, &e, one, &[], cfg);
            fit.into_iter()
                .next()
                .and_then(|f| f.ok())
                .filter(|w| not_confident(w, sure, &cfg.start, None).is_none())
        })
        .collect();
    let mut unsure = 0;
    for (w, new) in kept.iter_mut().zip(again) {
        match new {
            Some(new) => *w = new,
            None => unsure += 1,
        }
    }
    unsure
}
