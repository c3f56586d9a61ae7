//! What joins the walks before the loops do: the frame alignment (common start, Tango-style frames), the
//! placement from WiFi (unknown starts) and the walk chains (anchored starts).
use super::radio::{retain, Fingerprints};
use super::result::Joins;
use super::tracks::Walks;
use crate::config::{Config, StartProtocol};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::pipeline::diagnostics::Diagnostics;
use crate::stages::chain::ChainLink;
use crate::stages::evaluate::Overlap;
use crate::stages::motion::Track;
use crate::stages::motion::{translate, uses_tango};
use crate::stages::placement::Placement;

/// Whether the frame alignment applies (`frames.enabled`, common start only; ignored with a warning
/// otherwise).
pub(super) fn frames_apply(cfg: &Config, warnings: &mut Diagnostics) -> bool {
    if !cfg.frames.enabled {
        return false;
    }
    if cfg.start.protocol != StartProtocol::Common {
        warnings.push(format!(
            "frames.enabled applies under start.protocol = \"common\" only: ignored under {}",
            cfg.start.protocol.name()
        ));
        return false;
    }
    true
}

/// Common start (beyond the paper): turns each Tango-style track's frame into the others'.
pub(super) fn align_frames(
    ds: &Dataset,
    walks: &mut Walks,
    fingerprints: &Fingerprints,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> crate::stages::frames::FrameAlignment {
    let movable: Vec<bool> = walks
        .user_of_track
        .iter()
        .map(|&u| uses_tango(&ds.users[u], &cfg.motion))
        .collect();
    let (a, why) = crate::stages::frames::turn_tracks(
        &mut walks.tracks,
        &fingerprints.raw,
        &movable,
        &cfg.frames,
    );
    warnings.extend(why);
    a
}

/// Unknown starts: how the walks were placed.
pub(super) struct Placed {
    pub placement: Placement,
    /// The walks left out, by name.
    pub unplaced: Vec<String>,
    /// The placement's pairs of walks, as indices of the walks kept.
    pub pairs: Vec<(usize, usize)>,
}

/// What joined the walks: the frame alignment, the placement (unknown starts) and the chain links.
pub(super) fn result(
    frames: Option<crate::stages::frames::FrameAlignment>,
    placed: Option<Placed>,
    chain: Vec<ChainLink>,
) -> Joins {
    let (placement, unplaced) =
        placed.map_or((None, Vec::new()), |p| (Some(p.placement), p.unplaced));
    Joins {
        frames,
        placement,
        unplaced,
        chain,
    }
}

/// Under unknown starts with ground truth: how the walks overlap (evaluation only, so outside the
/// placement's time, and before it leaves any walk out).
pub(super) fn overlap(ds: &Dataset, walks: &Walks, cfg: &Config) -> Option<Overlap> {
    if cfg.start.protocol != StartProtocol::Unknown {
        return None;
    }
    let logs = walks.logs(ds);
    let p = &cfg.placement;
    crate::stages::evaluate::overlap_groups(&walks.tracks, &logs, p.consensus_radius, p.min_inliers)
}

/// Unknown starts: places the walks from WiFi and leaves out (with a warning) those that cannot be
/// linked; the walks and their fingerprints keep the placed walks only, moved to where they were placed.
pub(super) fn place_walks(
    ds: &Dataset,
    walks: &mut Walks,
    fingerprints: &mut Fingerprints,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> Result<Placed> {
    let p = crate::stages::placement::place(&walks.tracks, &fingerprints.raw, &cfg.placement);
    let placed: Vec<bool> = p.offsets.iter().map(Option::is_some).collect();
    let unplaced: Vec<String> = (walks.tracks.iter().zip(&placed))
        .filter(|(_, &placed)| !placed)
        .map(|(tr, _)| tr.user.clone())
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
            unplaced[..unplaced.len().min(SHOWN)].join(" "),
            if more > 0 {
                format!(" and {more} more (all in report.json, \"unplaced\")")
            } else {
                String::new()
            }
        ));
    }
    Ok(Placed {
        placement: p,
        unplaced,
        pairs,
    })
}

/// Walk chains (beyond the paper): one phone's walks recorded back to back, under anchored starts. The
/// walks to be localised (`free`) take part, so no link skips one. Returns the links between two graph
/// tracks (graph edges) and those between a graph track and a walk to be localised, which hold the latter
/// in its localisation (indices past the graph's tracks: `tracks.len() + k` is `free[k]`).
pub(super) fn chain_walks(
    ds: &Dataset,
    walks: &Walks,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> (Vec<ChainLink>, Vec<ChainLink>) {
    let Walks {
        tracks,
        user_of_track,
        free,
        ..
    } = walks;
    if !cfg.chain.is_enabled() {
        return (Vec::new(), Vec::new());
    }
    if cfg.start.protocol != StartProtocol::Anchored {
        warnings.push(format!(
            "chain.enabled applies under start.protocol = \"anchored\" only: ignored under {}",
            cfg.start.protocol.name()
        ));
        return (Vec::new(), Vec::new());
    }
    let users: Vec<usize> = user_of_track
        .iter()
        .copied()
        .chain(free.iter().map(|(u, _)| *u))
        .collect();
    let devices: Vec<Option<&str>> = users
        .iter()
        .map(|&u| ds.users[u].device.as_deref())
        .collect();
    let all: Vec<&Track> = tracks.iter().chain(free.iter().map(|(_, t)| t)).collect();
    let (links, why) = crate::stages::chain::chain_links(&all, &devices, &cfg.chain);
    for w in why {
        warnings.stage_idle("chain.enabled", w);
    }
    if links.is_empty() {
        warnings.stage_idle("chain.enabled", format!(
            "chain.enabled: no two walks of one phone are within {} s of each other (walks need their phone: ILC headers or user.toml)",
            cfg.chain.max_gap
        ));
    }
    let n = tracks.len();
    let (graph_links, rest): (Vec<ChainLink>, Vec<ChainLink>) =
        links.into_iter().partition(|l| l.from < n && l.to < n);
    // Two walks both to be localised hold neither.
    let free_links = rest
        .into_iter()
        .filter(|l| l.from < n || l.to < n)
        .collect();
    (graph_links, free_links)
}
