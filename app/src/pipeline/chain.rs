//! Walk chains (anchored starts, beyond the paper): one phone's walks recorded back to back, the end of
//! one linked to the start of the next (`crate::stages::chain`).
use super::diagnostics::Diagnostics;
use super::motion::Walks;
use crate::config::{Config, DecidedKey, StartProtocol};
use crate::dataset::Dataset;
use crate::stages::chain::ChainLink;
use crate::stages::motion::Track;

/// Walk chains (beyond the paper): one phone's walks recorded back to back, under anchored starts. The
/// unanchored walks (to be localised) take part, so no link skips one. Returns the links between two
/// graph tracks (graph edges) and those between a graph track and an unanchored walk, which hold the
/// latter in its localisation (indices past the graph's tracks: `tracks.len() + k` is `unanchored[k]`).
pub(super) fn links(
    ds: &Dataset,
    walks: &Walks,
    cfg: &Config,
    warnings: &mut Diagnostics,
) -> (Vec<ChainLink>, Vec<ChainLink>) {
    let Walks {
        tracks,
        user_of_track,
        unanchored,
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
        .chain(unanchored.iter().map(|(u, _)| *u))
        .collect();
    let devices: Vec<Option<&str>> = users
        .iter()
        .map(|&u| ds.users[u].device.as_deref())
        .collect();
    let all: Vec<&Track> = tracks
        .iter()
        .chain(unanchored.iter().map(|(_, t)| t))
        .collect();
    let (links, why) = crate::stages::chain::chain_links(&all, &devices, &cfg.chain);
    for w in why {
        warnings.stage_idle(DecidedKey::Chain, w);
    }
    if links.is_empty() {
        warnings.stage_idle(DecidedKey::Chain, format!(
            "chain.enabled: no two walks of one phone are within {} s of each other (walks need their phone: ILC headers or user.toml)",
            cfg.chain.max_gap
        ));
    }
    let n = tracks.len();
    let (graph_links, rest): (Vec<ChainLink>, Vec<ChainLink>) =
        links.into_iter().partition(|l| l.from < n && l.to < n);
    // Two walks both to be localised hold neither.
    let unanchored_links = rest
        .into_iter()
        .filter(|l| l.from < n || l.to < n)
        .collect();
    (graph_links, unanchored_links)
}
