//! Loops that are right on real phone WiFi, for walks anchored apart (beyond the paper; `docs/LOOPS.md`).
//! On real floors a single fingerprint resolves place to about 5 m and the paper's rule keeps loops most
//! of which join places more than 5 m apart. Walks anchored at a waypoint each already sit within a few
//! metres of where they are, so:
//!
//! 1. each fingerprint is summed with its `smoothing` neighbours either side in its walk (the walk's
//!    ends repeated), and compared by cosine;
//! 2. a pair is a candidate only if its two nodes lie within `gate` of each other in the anchored dead
//!    reckoning (nodes of one walk also `min_travel_same_track` apart along it); no heading gate;
//! 3. each node keeps its most similar gated node of every walk, if at least `min_similarity` similar;
//! 4. per walk pair, each candidate `(a, b)` (a the lower node) votes for the offset `d = p_a - p_b`; the
//!    candidate with the most votes within `consensus_radius` of its own (ties by the summed similarity,
//!    then by node order) seeds the inliers, its ball; the pair is kept when they hold
//!    `min_inlier_nodes` distinct nodes of each walk, and every inlier becomes a loop.
//!
//! How often these loops join places near each other on real floors, against the paper's rule:
//! `docs/LOOPS.md` and `docs/RESULTS.md`.
use super::offsets::{densest_ball, distinct};
use super::{Flat, LoopCandidate};
use crate::config::ConsensusLoops;
use crate::stages::fingerprints::Fingerprint;
use crate::stages::motion::Track;
use rayon::prelude::*;
use std::collections::BTreeMap;

/// Each walk's fingerprints, each summed with `k` scans either side (indices clipped at the walk's
/// ends, so the first is counted twice when `k = 1`). `k = 0` gives them as they are.
pub fn smoothed(fingerprints: &[Vec<Fingerprint>], k: usize) -> Vec<Vec<Fingerprint>> {
    if k == 0 {
        return fingerprints.to_vec();
    }
    fingerprints
        .iter()
        .map(|walk| {
            let n = walk.len();
            (0..n)
                .map(|i| {
                    let mut sum: BTreeMap<u32, f64> = BTreeMap::new();
                    for j in i as isize - k as isize..=(i + k) as isize {
                        let f = &walk[j.clamp(0, n as isize - 1) as usize];
                        for (id, v) in f.ids.iter().zip(&f.values) {
                            *sum.entry(*id).or_default() += *v as f64;
                        }
                    }
                    let (ids, values) = sum.into_iter().map(|(id, v)| (id, v as f32)).unzip();
                    Fingerprint::new(ids, values)
                })
                .collect()
        })
        .collect()
}

/// The nodes within `radius` of each other, through a grid of `radius` cells.
struct Grid {
    cell: f64,
    cells: BTreeMap<(i64, i64), Vec<usize>>,
}

impl Grid {
    fn new(points: &[[f64; 2]], cell: f64) -> Self {
        let mut cells: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
        for (i, p) in points.iter().enumerate() {
            cells.entry(Self::key(p, cell)).or_default().push(i);
        }
        Grid { cell, cells }
    }

    fn key(p: &[f64; 2], cell: f64) -> (i64, i64) {
        ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64)
    }

    /// Every point in the cells around `p` (a superset of those within one cell of it), in index order.
    fn around(&self, p: &[f64; 2]) -> Vec<usize> {
        let (cx, cy) = Self::key(p, self.cell);
        let mut out: Vec<usize> = (-1..=1)
            .flat_map(|dx| (-1..=1).map(move |dy| (cx + dx, cy + dy)))
            .filter_map(|k| self.cells.get(&k))
            .flatten()
            .copied()
            .collect();
        out.sort_unstable();
        out
    }
}

/// One candidate: the lower and higher flat node index and their similarity.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Candidate {
    lo: usize,
    hi: usize,
    similarity: f64,
}

/// The consensus loops of `tracks` (their node poses the anchored dead reckoning), from `fingerprints`
/// (one per node, [`smoothed`] as `cfg.smoothing` says), as candidates in node order.
pub fn consensus_candidates(
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    cfg: &ConsensusLoops,
    min_travel_same_track: f64,
) -> Vec<LoopCandidate> {
    let flat = Flat::new(tracks);
    let fps: Vec<&Fingerprint> = fingerprints.iter().flatten().collect();
    assert_eq!(fps.len(), flat.refs.len(), "one fingerprint per node");
    let points: Vec<[f64; 2]> = flat.pose.iter().map(|p| [p.x, p.y]).collect();
    let grid = Grid::new(&points, cfg.gate);
    let gate2 = cfg.gate * cfg.gate;
    // Step 3: each node's best gated match in every walk.
    let per_node: Vec<Vec<Candidate>> = (0..points.len())
        .into_par_iter()
        .map(|a| {
            let ra = flat.refs[a];
            let mut best: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
            for b in grid.around(&points[a]) {
                let rb = flat.refs[b];
                if b == a {
                    continue;
                }
                let (pa, pb) = (points[a], points[b]);
                if (pa[0] - pb[0]).powi(2) + (pa[1] - pb[1]).powi(2) > gate2 {
                    continue;
                }
                if ra.track == rb.track
                    && (flat.distance[a] - flat.distance[b]).abs() < min_travel_same_track
                {
                    continue;
                }
                let s = fps[a].similarity(fps[b]).min(1.0);
                if s < cfg.min_similarity {
                    continue;
                }
                // Ties go to the first node in walk order: `around` lists nodes in order.
                let e = best.entry(rb.track).or_insert((s, b));
                if s > e.0 {
                    *e = (s, b);
                }
            }
            best.into_values()
                .map(|(similarity, b)| Candidate {
                    lo: a.min(b),
                    hi: a.max(b),
                    similarity,
                })
                .collect()
        })
        .collect();
    let mut candidates: Vec<Candidate> = per_node.into_iter().flatten().collect();
    candidates.sort_by_key(|c| (c.lo, c.hi));
    candidates.dedup_by(|x, y| (x.lo, x.hi) == (y.lo, y.hi));
    // Step 4: per walk pair, the consensus of their offsets.
    let mut by_pair: BTreeMap<(usize, usize), Vec<Candidate>> = BTreeMap::new();
    for c in candidates {
        by_pair
            .entry((flat.refs[c.lo].track, flat.refs[c.hi].track))
            .or_default()
            .push(c);
    }
    let offset = |c: &Candidate| {
        let (p, q) = (points[c.lo], points[c.hi]);
        [p[0] - q[0], p[1] - q[1]]
    };
    let inliers: Vec<Vec<Candidate>> = by_pair
        .into_values()
        .collect::<Vec<_>>()
        .into_par_iter()
        .map(|cands| {
            if cands.len() < 2 {
                return Vec::new();
            }
            let d: Vec<[f64; 2]> = cands.iter().map(offset).collect();
            let support = |members: &[usize]| {
                members.len() as f64
                    + 1e-3 * members.iter().map(|&j| cands[j].similarity).sum::<f64>()
            };
            let Some((_, members)) = densest_ball(&d, cfg.consensus_radius, support) else {
                return Vec::new();
            };
            let nodes = |f: fn(&Candidate) -> usize| distinct(&members, |&j| f(&cands[j]));
            if nodes(|c| c.lo) < cfg.min_inlier_nodes || nodes(|c| c.hi) < cfg.min_inlier_nodes {
                return Vec::new();
            }
            members.into_iter().map(|j| cands[j]).collect()
        })
        .collect();
    inliers
        .into_iter()
        .flatten()
        .map(|c| LoopCandidate {
            a: flat.refs[c.lo],
            b: flat.refs[c.hi],
            similarity: c.similarity,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::test_support::track;
    use super::*;

    fn fp(pairs: &[(u32, f32)]) -> Fingerprint {
        Fingerprint::new(
            pairs.iter().map(|p| p.0).collect(),
            pairs.iter().map(|p| p.1).collect(),
        )
    }

    #[test]
    fn smoothing_sums_neighbours_with_the_ends_repeated() {
        let walk = vec![fp(&[(1, 10.0)]), fp(&[(1, 2.0), (2, 4.0)]), fp(&[(3, 1.0)])];
        let s = smoothed(std::slice::from_ref(&walk), 1);
        assert_eq!(s[0][0], fp(&[(1, 22.0), (2, 4.0)]));
        assert_eq!(s[0][1], fp(&[(1, 12.0), (2, 4.0), (3, 1.0)]));
        assert_eq!(s[0][2], fp(&[(1, 2.0), (2, 4.0), (3, 2.0)]));
        assert_eq!(smoothed(std::slice::from_ref(&walk), 0), vec![walk]);
    }

    /// Two walks along one corridor 1 m apart, fingerprints that change every metre, plus a third walk
    /// far away that hears the same APs: the loops join the first two within the gate, node for node,
    /// never the third.
    #[test]
    fn consensus_keeps_the_walk_pair_whose_matches_agree() {
        let corridor =
            |y: f64| -> Vec<(f64, f64, f64)> { (0..12).map(|k| (k as f64, y, 0.0)).collect() };
        let tracks = vec![
            track(&corridor(0.0)),
            track(&corridor(1.0)),
            track(&corridor(40.0)),
        ];
        let walk_fps = |shift: u32| -> Vec<Fingerprint> {
            (0..12u32)
                .map(|k| {
                    fp(&[
                        (k + shift, 30.0),
                        (k + shift + 1, 20.0),
                        (k + shift + 2, 10.0),
                    ])
                })
                .collect()
        };
        let fps = vec![walk_fps(0), walk_fps(0), walk_fps(0)];
        let cfg = ConsensusLoops {
            min_similarity: 0.9,
            ..crate::config::LoopConfig::default().consensus
        };
        let loops = consensus_candidates(&tracks, &fps, &cfg, 10.0);
        assert_eq!(loops.len(), 12, "{loops:?}");
        for l in &loops {
            assert_eq!((l.a.track, l.b.track), (0, 1));
            assert_eq!(l.a.node, l.b.node);
        }
        // A walk pair whose only match sits at one node of each is not kept.
        let short = vec![track(&corridor(0.0)[..1]), track(&corridor(1.0)[..1])];
        let one = vec![walk_fps(0)[..1].to_vec(), walk_fps(0)[..1].to_vec()];
        assert!(consensus_candidates(&short, &one, &cfg, 10.0).is_empty());
    }
}
