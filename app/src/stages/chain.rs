//! Walk chains (beyond the paper): one phone's walks recorded back to back. Crowdsourced walks are often
//! one person's session cut into files, so a walk tends to start where the phone's previous walk ended.
//! A link joins the end of one walk to the start of the next, its position spread growing with the pause
//! between them (the walker may have moved), its heading free. With each walk anchored at its start, the
//! link also pins the previous walk's end: it fixes that walk's turn and stretch about its start, which is
//! what anchors and WiFi leave most open (`docs/MOTION.md`). The links take no robust loss
//! (`EdgeGroup::is_loop_like`): they come from clocks, whose error the spread describes, not from WiFi
//! matches that can be wrong outright.
use crate::config::ChainConfig;
use crate::stages::motion::Track;
use crate::stages::walkfit::Tie;
use serde::Serialize;
use std::collections::BTreeMap;

/// A link from the last node of track `from` to the first node of track `to`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ChainLink {
    /// The index of the earlier track, whose last node the link starts at.
    pub from: usize,
    /// The index of the later track, whose first node the link ends at.
    pub to: usize,
    /// The pause between the two nodes, s.
    pub gap: f64,
    /// The link's position standard deviation, m.
    pub sigma: f64,
}

/// Links each phone's consecutive walks (`tracks`, owned or borrowed, in time order of their first node)
/// whose pause is at most `max_gap`. Tracks without a device are not chained. A device whose walks overlap in time is not one
/// phone (the name is a make and model, not a serial number): its walks get no links, and a warning.
pub fn chain_links<T: std::borrow::Borrow<Track>>(
    tracks: &[T],
    devices: &[Option<&str>],
    cfg: &ChainConfig,
) -> (Vec<ChainLink>, Vec<String>) {
    let mut by_device: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (k, d) in devices.iter().enumerate() {
        if let (Some(d), false) = (d, tracks[k].borrow().nodes.is_empty()) {
            by_device.entry(*d).or_default().push(k);
        }
    }
    let (mut links, mut warnings) = (Vec::new(), Vec::new());
    for (device, mut walks) in by_device {
        walks.sort_by(|&a, &b| {
            let t = |k: usize| tracks[k].borrow().nodes[0].t;
            t(a).total_cmp(&t(b)).then(a.cmp(&b))
        });
        let span = |k: usize| {
            let n = &tracks[k].borrow().nodes;
            (n[0].t, n[n.len() - 1].t)
        };
        if let Some(w) = walks.windows(2).find(|w| span(w[1]).0 < span(w[0]).1) {
            warnings.push(format!(
                "chain: the walks of device \"{device}\" overlap in time ({} ends at {:.1} s, after {} starts at {:.1} s), so they are not one phone's consecutive walks: not chained",
                tracks[w[0]].borrow().user,
                span(w[0]).1,
                tracks[w[1]].borrow().user,
                span(w[1]).0
            ));
            continue;
        }
        for w in walks.windows(2) {
            let gap = span(w[1]).0 - span(w[0]).1;
            if gap <= cfg.max_gap {
                links.push(ChainLink {
                    from: w[0],
                    to: w[1],
                    gap,
                    sigma: cfg.sigma + cfg.speed * gap,
                });
            }
        }
    }
    // Graph edges in track order, whatever the device names.
    links.sort_by_key(|l| (l.from, l.to));
    (links, warnings)
}

/// The chain links as the refit's ties (one list per track), so the refit, which moves each walk as a
/// whole, keeps a linked walk's end near the next walk's start and that start near the end.
pub fn refit_ties(tracks: &[Track], chain: &[ChainLink]) -> Vec<Vec<Tie>> {
    let mut ties = vec![Vec::new(); tracks.len()];
    for c in chain {
        let last = tracks[c.from].nodes.len() - 1;
        ties[c.from].push(Tie {
            node: last,
            other: c.to,
            other_node: 0,
            sigma: c.sigma,
        });
        ties[c.to].push(Tie {
            node: 0,
            other: c.from,
            other_node: last,
            sigma: c.sigma,
        });
    }
    ties
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stages::motion::Node;
    use rfslam_graph::variables::Pose2;

    fn walk(name: &str, t0: f64, t1: f64) -> Track {
        let node = |t| Node {
            t,
            scan: 0,
            pose: Pose2::IDENTITY,
            distance: 0.0,
        };
        Track {
            user: name.into(),
            nodes: vec![node(t0), node(t1)],
            edges: Vec::new(),
            dense: Vec::new(),
            warnings: Vec::new(),
        }
    }

    #[test]
    fn links_one_phones_consecutive_walks_within_the_gap() {
        // Listed out of time order; phone b's walk sits between phone a's.
        let tracks = [
            walk("a2", 40.0, 70.0),
            walk("a1", 0.0, 30.0),
            walk("b1", 31.0, 35.0),
            walk("a3", 110.0, 130.0),
            walk("none", 70.0, 80.0),
        ];
        let devices = [Some("a"), Some("a"), Some("b"), Some("a"), None];
        let (links, warnings) = chain_links(&tracks, &devices, &ChainConfig::default());
        assert!(warnings.is_empty(), "{warnings:?}");
        // a1 -> a2 after 10 s; a2 -> a3 after 40 s is beyond 30 s; b has one walk; no device, no link.
        assert_eq!(
            links,
            vec![ChainLink {
                from: 1,
                to: 0,
                gap: 10.0,
                sigma: 6.0
            }]
        );
    }

    #[test]
    fn each_link_ties_both_of_its_walks() {
        let tracks = [walk("a2", 40.0, 70.0), walk("a1", 0.0, 30.0)];
        let (links, _) = chain_links(&tracks, &[Some("a"), Some("a")], &ChainConfig::default());
        let ties = refit_ties(&tracks, &links);
        let tie = |node, other, other_node| Tie {
            node,
            other,
            other_node,
            sigma: 6.0,
        };
        // a1's end (node 1) near a2's start, and a2's start near a1's end.
        assert_eq!(ties, vec![vec![tie(0, 1, 1)], vec![tie(1, 0, 0)]]);
    }

    #[test]
    fn a_device_whose_walks_overlap_is_not_chained() {
        let tracks = [walk("x", 0.0, 30.0), walk("y", 20.0, 50.0)];
        let (links, warnings) =
            chain_links(&tracks, &[Some("p"), Some("p")], &ChainConfig::default());
        assert!(links.is_empty());
        assert_eq!(warnings.len(), 1);
        assert!(
            warnings[0].contains("\"p\"") && warnings[0].contains("x ends at 30.0 s"),
            "{}",
            warnings[0]
        );
    }
}
