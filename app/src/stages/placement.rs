//! Placing walks that start anywhere (the `unknown` start protocol), from WiFi alone. Headings come from
//! the compass in a common north frame, so a walk is placed by a translation. Every pair of walks gets
//! translation hypotheses from its high-similarity fingerprint matches (found through the inverted index
//! without odometric gating); a consensus over them (the largest cluster within `consensus_radius`) gives
//! the pair's offset, or nothing when the matches disagree. From the best-supported pair the placed group
//! grows one walk at a time: the walk whose matches to all placed walks agree on the most distinct nodes
//! joins at that consensus. The links walks joined by, and every pair offset agreeing with them, are then
//! synchronised by robust least squares (Cauchy IRLS). Walks that never gather enough agreeing matches
//! are reported as unplaced.
use crate::config::{PaperLoops, PlacementConfig};
use crate::stages::fingerprints::Fingerprint;
use crate::stages::loops::find_candidates;
use crate::stages::loops::offsets::{densest_ball, distinct};
use crate::stages::motion::Track;
use faer::linalg::solvers::Solve;
use faer::{Mat, Side};
use serde::Serialize;
use std::collections::BTreeMap;

/// The consensus offset of one pair of walks: `offset = t_b - t_a`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct PairOffset {
    /// The lower-index track of the pair.
    pub a: usize,
    /// The higher-index track of the pair.
    pub b: usize,
    /// The translation of `b` minus that of `a`, [x, y] m.
    pub offset: [f64; 2],
    /// Matches agreeing with the offset, counted as distinct nodes (the fewer of the two walks').
    pub inliers: usize,
    /// All matches of the pair (for a link, its agreeing ones).
    pub matches: usize,
    /// Distance between the offset and the synchronised translations, m.
    pub residual: f64,
    /// Agrees with the placement (both walks placed, within `reject_residual` of it before the
    /// synchronisation), so it was used in it.
    pub used: bool,
}

/// Where each walk goes.
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct Placement {
    /// Translation per track (`None`: unplaced).
    pub offsets: Vec<Option<[f64; 2]>>,
    /// The track the frame is fixed to.
    pub anchor: Option<usize>,
    /// Every pair of walks with a consensus offset, as found.
    pub pairs: Vec<PairOffset>,
    /// The links the placed walks are joined by (the walk each leaned on when it joined, and every pair
    /// offset agreeing with the placement), with their residuals after the synchronisation.
    pub links: Vec<PairOffset>,
    /// Number of fingerprint matches (candidates across walks) the offsets were found from.
    pub matches: usize,
    /// Per track, the distinct nodes agreeing with where it went: for a placed walk, the support it
    /// joined with (the seed pair's for the first two); for one left out, the most its matches to the
    /// placed walks reached (under `placement.min_inliers`); `None` when none of its matches reach a
    /// placed walk.
    #[serde(default)]
    pub support: Vec<Option<usize>>,
}

impl Placement {
    /// Number of tracks placed.
    pub fn placed(&self) -> usize {
        self.offsets.iter().flatten().count()
    }
}

/// One translation hypothesis: offset, similarity, and the two nodes it comes from.
type Hypothesis = ([f64; 2], f64, usize, usize);

/// The offset hypotheses of one pair agreeing best, by weight, within `radius` of one of them; with the
/// weighted mean of that cluster, refined once. The support counts distinct nodes (the fewer of the two
/// walks'): one fingerprint matching a few neighbouring nodes of the other walk is one piece of evidence.
fn consensus(hyps: &[Hypothesis], radius: f64) -> ([f64; 2], usize) {
    let r2 = radius * radius;
    let near = |c: [f64; 2], h: [f64; 2]| (c[0] - h[0]).powi(2) + (c[1] - h[1]).powi(2) <= r2;
    let offsets: Vec<[f64; 2]> = hyps.iter().map(|q| q.0).collect();
    let weight = |members: &[usize]| members.iter().map(|&j| hyps[j].1).sum::<f64>();
    let best = densest_ball(&offsets, radius, weight).map_or(hyps[0].0, |(seed, _)| hyps[seed].0);
    let mean_near = |c: [f64; 2]| {
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        let members: Vec<&Hypothesis> = hyps.iter().filter(|q| near(c, q.0)).collect();
        for &&(h, w, ..) in &members {
            sx += w * h[0];
            sy += w * h[1];
            sw += w;
        }
        let support = distinct(&members, |q| q.2).min(distinct(&members, |q| q.3));
        ([sx / sw, sy / sw], support)
    };
    let (m, _) = mean_near(best);
    let (m2, n2) = mean_near(m);
    if n2 == 0 {
        mean_near(best)
    } else {
        (m2, n2)
    }
}

/// The offsets of every pair of walks with enough agreeing matches.
#[allow(clippy::type_complexity)]
fn pair_offsets(
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    cfg: &PlacementConfig,
) -> (
    Vec<PairOffset>,
    BTreeMap<(usize, usize), Vec<Hypothesis>>,
    usize,
) {
    let ungated = PaperLoops {
        similarity_threshold: cfg.similarity_threshold,
        max_distance: f64::INFINITY,
        max_heading_difference: std::f64::consts::PI,
        max_per_node: cfg.max_per_node,
    };
    let candidates = find_candidates(tracks, fingerprints, &ungated, f64::INFINITY);
    let mut by_pair: BTreeMap<(usize, usize), Vec<Hypothesis>> = BTreeMap::new();
    for c in &candidates {
        let (pa, pb) = (
            tracks[c.a.track].nodes[c.a.node].pose,
            tracks[c.b.track].nodes[c.b.node].pose,
        );
        // Same place: pb + t_b = pa + t_a.
        let (a, b, h) = if c.a.track < c.b.track {
            (
                c.a.track,
                c.b.track,
                ([pa.x - pb.x, pa.y - pb.y], c.similarity, c.a.node, c.b.node),
            )
        } else {
            (
                c.b.track,
                c.a.track,
                ([pb.x - pa.x, pb.y - pa.y], c.similarity, c.b.node, c.a.node),
            )
        };
        by_pair.entry((a, b)).or_default().push(h);
    }
    let pairs = by_pair
        .iter()
        .filter_map(|(&(a, b), hyps)| {
            let (offset, inliers) = consensus(hyps, cfg.consensus_radius);
            let ok = inliers >= cfg.min_inliers
                && inliers as f64 >= cfg.min_inlier_fraction * hyps.len() as f64;
            ok.then_some(PairOffset {
                a,
                b,
                offset,
                inliers,
                matches: hyps.len(),
                residual: 0.0,
                used: true,
            })
        })
        .collect();
    (pairs, by_pair, candidates.len())
}

/// Walks placed one at a time: each round the unplaced walk whose matches to all placed walks agree on
/// the most distinct nodes joins at that consensus (evidence from many short walks adds up where no
/// single pair overlaps enough). Returns the translations, per placed walk the walk it leaned on most,
/// and per walk its support ([`Placement::support`]).
#[allow(clippy::type_complexity)]
fn grow(
    n: usize,
    seed: &PairOffset,
    by_pair: &BTreeMap<(usize, usize), Vec<Hypothesis>>,
    cfg: &PlacementConfig,
) -> (
    Vec<Option<[f64; 2]>>,
    Vec<Option<(usize, usize)>>,
    Vec<Option<usize>>,
) {
    let mut t: Vec<Option<[f64; 2]>> = vec![None; n];
    let mut parent = vec![None; n];
    let mut support_of = vec![None; n];
    support_of[seed.a] = Some(seed.inliers);
    support_of[seed.b] = Some(seed.inliers);
    t[seed.a] = Some([0.0, 0.0]);
    t[seed.b] = Some(seed.offset);
    parent[seed.b] = Some((seed.a, seed.inliers));
    // Hypotheses of each walk against every other, oriented as `t_u - t_v`.
    let mut of: Vec<Vec<(usize, [f64; 2], f64, usize, usize)>> = vec![Vec::new(); n];
    for (&(a, b), hyps) in by_pair {
        for &(d, w, na, nb) in hyps {
            of[b].push((a, d, w, nb, na));
            of[a].push((b, [-d[0], -d[1]], w, na, nb));
        }
    }
    loop {
        let mut best: Option<(usize, usize, [f64; 2], usize)> = None;
        for u in (0..n).filter(|&u| t[u].is_none()) {
            // Node ids of the placed side are made unique across walks.
            let hyps: Vec<Hypothesis> = of[u]
                .iter()
                .filter_map(|&(v, d, w, nu, nv)| {
                    let tv = t[v]?;
                    Some(([tv[0] + d[0], tv[1] + d[1]], w, nu, (v << 32) | nv))
                })
                .collect();
            if hyps.is_empty() {
                continue;
            }
            let (c, support) = consensus(&hyps, cfg.consensus_radius);
            support_of[u] = Some(support);
            if support >= cfg.min_inliers && best.is_none_or(|b| support > b.1) {
                // The placed walk giving most agreeing hypotheses.
                let r2 = cfg.consensus_radius * cfg.consensus_radius;
                let mut count = vec![0usize; n];
                for &(v, d, ..) in &of[u] {
                    if let Some(tv) = t[v] {
                        if (tv[0] + d[0] - c[0]).powi(2) + (tv[1] + d[1] - c[1]).powi(2) <= r2 {
                            count[v] += 1;
                        }
                    }
                }
                let v = (0..n)
                    .max_by_key(|&v| (count[v], std::cmp::Reverse(v)))
                    .unwrap_or(0);
                best = Some((u, support, c, v));
            }
        }
        let Some((u, support, c, v)) = best else {
            break;
        };
        t[u] = Some(c);
        parent[u] = Some((v, support));
        support_of[u] = Some(support);
    }
    (t, parent, support_of)
}

/// Robust synchronisation of the used pairs over the walks in `member`, the anchor at the origin.
fn synchronise(
    n: usize,
    pairs: &[PairOffset],
    member: &[bool],
    anchor: usize,
    init: &[[f64; 2]],
    cfg: &PlacementConfig,
) -> Vec<[f64; 2]> {
    // Unknowns: the members but the anchor.
    let mut index = vec![usize::MAX; n];
    let mut m = 0;
    for v in 0..n {
        if member[v] && v != anchor {
            index[v] = m;
            m += 1;
        }
    }
    let mut t = init.to_vec();
    if m == 0 {
        return t;
    }
    let used: Vec<&PairOffset> = pairs
        .iter()
        .filter(|p| p.used && member[p.a] && member[p.b])
        .collect();
    for _ in 0..cfg.iterations {
        let mut a = Mat::<f64>::zeros(m, m);
        let mut rhs = Mat::<f64>::zeros(m, 2);
        for p in &used {
            let r = [
                t[p.b][0] - t[p.a][0] - p.offset[0],
                t[p.b][1] - t[p.a][1] - p.offset[1],
            ];
            let u2 = (r[0] * r[0] + r[1] * r[1]) / (cfg.robust_scale * cfg.robust_scale);
            // Cauchy weight, times the support of the pair.
            let w = p.inliers as f64 / (1.0 + u2);
            let (ia, ib) = (index[p.a], index[p.b]);
            if ia != usize::MAX {
                a[(ia, ia)] += w;
                rhs[(ia, 0)] -= w * p.offset[0];
                rhs[(ia, 1)] -= w * p.offset[1];
            }
            if ib != usize::MAX {
                a[(ib, ib)] += w;
                rhs[(ib, 0)] += w * p.offset[0];
                rhs[(ib, 1)] += w * p.offset[1];
            }
            if ia != usize::MAX && ib != usize::MAX {
                a[(ia, ib)] -= w;
                a[(ib, ia)] -= w;
            }
        }
        let Ok(llt) = a.llt(Side::Lower) else {
            break;
        };
        let x = llt.solve(&rhs);
        let mut change: f64 = 0.0;
        for v in 0..n {
            if index[v] != usize::MAX {
                let k = index[v];
                change = change.max((x[(k, 0)] - t[v][0]).abs().max((x[(k, 1)] - t[v][1]).abs()));
                t[v] = [x[(k, 0)], x[(k, 1)]];
            }
        }
        if change < 1e-4 {
            break;
        }
    }
    t
}

/// Places the walks: translations for those linked to the group grown from the best-supported pair,
/// `None` for the others.
pub fn place(
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    cfg: &PlacementConfig,
) -> Placement {
    let n = tracks.len();
    let (pairs, by_pair, matches) = pair_offsets(tracks, fingerprints, cfg);
    let mut out = Placement {
        offsets: vec![None; n],
        anchor: None,
        pairs: Vec::new(),
        links: Vec::new(),
        matches,
        support: vec![None; n],
    };
    // The seed: the pair of walks agreeing on the most nodes (ties by pair, so the result repeats).
    let Some(seed) = pairs
        .iter()
        .max_by_key(|p| (p.inliers, std::cmp::Reverse((p.a, p.b))))
        .copied()
    else {
        // No two walks agree anywhere: the longest walk alone sets the frame, the others stay unplaced.
        if let Some(longest) = (0..n).max_by_key(|&v| (tracks[v].nodes.len(), std::cmp::Reverse(v)))
        {
            out.offsets[longest] = Some([0.0, 0.0]);
            out.anchor = Some(longest);
        }
        out.pairs = pairs;
        return out;
    };
    let (grown, parent, support) = grow(n, &seed, &by_pair, cfg);
    let member: Vec<bool> = grown.iter().map(|t| t.is_some()).collect();
    let init: Vec<[f64; 2]> = grown.iter().map(|t| t.unwrap_or([0.0; 2])).collect();
    // Refinement: the links walks were placed by, and every pair offset that agrees with the placement,
    // synchronised together.
    let mut links: Vec<PairOffset> = (0..n)
        .filter_map(|u| {
            let (v, support) = parent[u]?;
            let (a, b) = (v.min(u), v.max(u));
            Some(PairOffset {
                a,
                b,
                offset: [init[b][0] - init[a][0], init[b][1] - init[a][1]],
                inliers: support,
                matches: support,
                residual: 0.0,
                used: true,
            })
        })
        .collect();
    let residual = |p: &PairOffset, t: &[[f64; 2]]| {
        ((t[p.b][0] - t[p.a][0] - p.offset[0]).powi(2)
            + (t[p.b][1] - t[p.a][1] - p.offset[1]).powi(2))
        .sqrt()
    };
    let mut pairs = pairs;
    for p in &mut pairs {
        p.residual = residual(p, &init);
        p.used = member[p.a] && member[p.b] && p.residual <= cfg.reject_residual;
    }
    let linked: std::collections::BTreeSet<(usize, usize)> =
        links.iter().map(|l| (l.a, l.b)).collect();
    links.extend(
        pairs
            .iter()
            .filter(|p| p.used && !linked.contains(&(p.a, p.b))),
    );
    let t = synchronise(n, &links, &member, seed.a, &init, cfg);
    for p in links.iter_mut().chain(pairs.iter_mut()) {
        p.residual = residual(p, &t);
    }
    out.offsets = (0..n).map(|v| member[v].then_some(t[v])).collect();
    out.anchor = Some(seed.a);
    out.pairs = pairs;
    out.links = links;
    out.support = support;
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn consensus_ignores_outliers() {
        let mut hyps: Vec<Hypothesis> = (0..8)
            .map(|k| {
                (
                    [10.0 + 0.1 * k as f64, -5.0 + 0.05 * k as f64],
                    0.9,
                    k,
                    2 * k,
                )
            })
            .collect();
        hyps.push(([40.0, 40.0], 1.0, 20, 20));
        hyps.push(([-30.0, 2.0], 1.0, 21, 21));
        let (c, n) = consensus(&hyps, 3.0);
        assert_eq!(n, 8);
        // One node matching many: one piece of evidence.
        let one: Vec<Hypothesis> = (0..5).map(|k| ([1.0, 0.1 * k as f64], 0.9, 3, k)).collect();
        assert_eq!(consensus(&one, 3.0).1, 1);
        assert!(
            (c[0] - 10.35).abs() < 1e-9 && (c[1] + 4.825).abs() < 1e-9,
            "{c:?}"
        );
    }

    fn pair(a: usize, b: usize, offset: [f64; 2], inliers: usize) -> PairOffset {
        PairOffset {
            a,
            b,
            offset,
            inliers,
            matches: inliers,
            residual: 0.0,
            used: true,
        }
    }

    #[test]
    fn synchronisation_recovers_translations_despite_a_wrong_pair() {
        // True translations of four walks; the pairs measure differences, one of them 30 m off.
        let truth = [[0.0, 0.0], [5.0, 1.0], [-3.0, 7.0], [10.0, -4.0]];
        let d = |a: usize, b: usize| [truth[b][0] - truth[a][0], truth[b][1] - truth[a][1]];
        let mut pairs = vec![
            pair(0, 1, d(0, 1), 10),
            pair(1, 2, d(1, 2), 10),
            pair(2, 3, d(2, 3), 10),
            pair(0, 3, d(0, 3), 10),
            pair(0, 2, d(0, 2), 10),
        ];
        pairs.push(pair(1, 3, [d(1, 3)[0] + 30.0, d(1, 3)[1]], 10));
        let member = vec![true; 4];
        let cfg = PlacementConfig::default();
        let t = synchronise(4, &pairs, &member, 0, &[[0.0; 2]; 4], &cfg);
        for v in 0..4 {
            assert!(
                (t[v][0] - truth[v][0]).abs() < 0.5 && (t[v][1] - truth[v][1]).abs() < 0.5,
                "walk {v}: {:?} vs {:?}",
                t[v],
                truth[v]
            );
        }
    }
}
