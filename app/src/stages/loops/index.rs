//! The paper's loop candidates. The search never compares all pairs: an inverted index maps each AP to
//! the fingerprints that hear it, and each fingerprint accumulates dot products only with later
//! fingerprints sharing an AP and heading roughly the same way (the index is split by heading sector), so
//! the cost grows with the number of co-visible pairs that can pass the heading gate. Fingerprints are
//! processed in parallel.
use super::{Flat, LoopCandidate, NodeRef};
use crate::config::PaperLoops;
use crate::stages::fingerprints::Fingerprint;
use crate::stages::motion::Track;
use rayon::prelude::*;
use rfslam_graph::variables::wrap_angle;

/// Heading sectors at least as wide as the heading gate: a pair within the gate lies in the same or
/// neighbouring sectors, so each fingerprint only visits a fraction of the inverted index (walks in a
/// building follow a few corridor directions; the heading gate alone rejects most co-visible pairs).
struct HeadingSectors {
    count: usize,
    width: f64,
}

impl HeadingSectors {
    fn new(max_heading_difference: f64) -> Self {
        let tau = std::f64::consts::TAU;
        // Below 3 sectors the neighbours are everything: one sector, no pruning.
        let count = if max_heading_difference > 0.0 && max_heading_difference < tau / 3.0 {
            ((tau / max_heading_difference).floor() as usize).clamp(3, 64)
        } else {
            1
        };
        HeadingSectors {
            count,
            width: tau / count as f64,
        }
    }

    fn of(&self, theta: f64) -> usize {
        let a = wrap_angle(theta) + std::f64::consts::PI;
        ((a / self.width) as usize).min(self.count - 1)
    }

    /// The sector and its two neighbours (all sectors when there is one).
    fn around(&self, s: usize) -> Vec<usize> {
        if self.count == 1 {
            return vec![0];
        }
        vec![(s + self.count - 1) % self.count, s, (s + 1) % self.count]
    }
}

/// The inverted index over every node's fingerprint: AP -> (fingerprint, value), by heading sector then
/// fingerprint (`offsets[ap]` gives each sector's range).
struct Index<'a> {
    flat: Flat,
    fps: Vec<&'a Fingerprint>,
    sectors: HeadingSectors,
    sector: Vec<usize>,
    postings: Vec<Vec<(u32, f32)>>,
    offsets: Vec<Vec<usize>>,
}

impl<'a> Index<'a> {
    fn new(
        tracks: &[Track],
        fingerprints: &'a [Vec<Fingerprint>],
        max_heading_difference: f64,
    ) -> Self {
        let flat = Flat::new(tracks);
        let fps: Vec<&Fingerprint> = fingerprints.iter().flatten().collect();
        assert_eq!(fps.len(), flat.refs.len(), "one fingerprint per node");
        let n_aps = fps
            .iter()
            .flat_map(|f| f.ids.iter())
            .max()
            .map_or(0, |m| *m as usize + 1);
        let sectors = HeadingSectors::new(max_heading_difference);
        let sector: Vec<usize> = flat.pose.iter().map(|p| sectors.of(p.theta)).collect();
        let mut counts = vec![vec![0usize; sectors.count]; n_aps];
        for (g, f) in fps.iter().enumerate() {
            for id in &f.ids {
                counts[*id as usize][sector[g]] += 1;
            }
        }
        let offsets: Vec<Vec<usize>> = counts
            .iter()
            .map(|c| {
                std::iter::once(0)
                    .chain(c.iter().scan(0, |acc, k| {
                        *acc += k;
                        Some(*acc)
                    }))
                    .collect()
            })
            .collect();
        let mut postings: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n_aps];
        for (ap, list) in postings.iter_mut().enumerate() {
            list.resize(offsets[ap][sectors.count], (0, 0.0));
        }
        let mut next: Vec<Vec<usize>> = offsets
            .iter()
            .map(|o| o[..sectors.count].to_vec())
            .collect();
        for (g, f) in fps.iter().enumerate() {
            for (id, v) in f.ids.iter().zip(&f.values) {
                let slot = &mut next[*id as usize][sector[g]];
                postings[*id as usize][*slot] = (g as u32, *v);
                *slot += 1;
            }
        }
        Index {
            flat,
            fps,
            sectors,
            sector,
            postings,
            offsets,
        }
    }

    fn len(&self) -> usize {
        self.fps.len()
    }

    /// Calls `visit(g, similarity)` for every fingerprint `g` sharing an AP with fingerprint `i` in its
    /// or a neighbouring heading sector: those after `i` only when `later_only` (each pair once), every
    /// other one otherwise. `acc` (zeros, one per fingerprint) and `touched` are scratch.
    fn similar(
        &self,
        i: usize,
        later_only: bool,
        acc: &mut [f64],
        touched: &mut Vec<u32>,
        mut visit: impl FnMut(usize, f64),
    ) {
        let fi = self.fps[i];
        if fi.is_empty() {
            return;
        }
        let near = self.sectors.around(self.sector[i]);
        for (id, vi) in fi.ids.iter().zip(&fi.values) {
            let (list, off) = (&self.postings[*id as usize], &self.offsets[*id as usize]);
            for &s in &near {
                let list = &list[off[s]..off[s + 1]];
                let start = if later_only {
                    list.partition_point(|(g, _)| *g as usize <= i)
                } else {
                    0
                };
                for &(g, vj) in &list[start..] {
                    if g as usize == i {
                        continue;
                    }
                    let a = &mut acc[g as usize];
                    if *a == 0.0 {
                        touched.push(g);
                    }
                    *a += *vi as f64 * vj as f64;
                }
            }
        }
        for &g in touched.iter() {
            let g = g as usize;
            let dot = std::mem::take(&mut acc[g]);
            visit(g, (dot / (fi.norm * self.fps[g].norm)).min(1.0));
        }
        touched.clear();
    }
}

/// Finds loop candidates. `fingerprints[t][k]` belongs to `tracks[t].nodes[k]`.
pub fn find_candidates(
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    cfg: &PaperLoops,
    min_travel_same_track: f64,
) -> Vec<LoopCandidate> {
    let index = Index::new(tracks, fingerprints, cfg.max_heading_difference);
    let flat = &index.flat;
    let n = index.len();
    let max_d2 = cfg.max_distance * cfg.max_distance;
    let per_node: Vec<Vec<LoopCandidate>> = (0..n)
        .into_par_iter()
        .map_init(
            || (vec![0f64; n], Vec::<u32>::new()),
            |(acc, touched), i| {
                let mut out = Vec::new();
                let (ri, pi) = (flat.refs[i], flat.pose[i]);
                index.similar(i, true, acc, touched, |g, s| {
                    if s < cfg.similarity_threshold {
                        return;
                    }
                    let (rg, pg) = (flat.refs[g], flat.pose[g]);
                    if ri.track == rg.track
                        && (flat.distance[g] - flat.distance[i]).abs() < min_travel_same_track
                    {
                        return;
                    }
                    if (pi.x - pg.x).powi(2) + (pi.y - pg.y).powi(2) > max_d2 {
                        return;
                    }
                    if wrap_angle(pi.theta - pg.theta).abs() > cfg.max_heading_difference {
                        return;
                    }
                    out.push(LoopCandidate {
                        a: ri,
                        b: rg,
                        similarity: s,
                    });
                });
                if cfg.max_per_node > 0 && out.len() > cfg.max_per_node {
                    // The most similar first; ties by node, so the choice is deterministic.
                    out.sort_by(|x, y| y.similarity.total_cmp(&x.similarity).then(x.b.cmp(&y.b)));
                    out.truncate(cfg.max_per_node);
                }
                out.sort_by_key(|c| c.b);
                out
            },
        )
        .collect();
    per_node.into_iter().flatten().collect()
}

/// Per node, its `k` most similar nodes of other tracks at least `threshold` similar, ungated:
/// `(similarity, node)`, best first, ties by node. Exact (every node against all others through the
/// index), and memory grows with `k` per node, never with the number of similar pairs.
pub fn nearest_of_other_tracks(
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    threshold: f64,
    k: usize,
) -> Vec<Vec<Vec<(f64, NodeRef)>>> {
    let index = Index::new(tracks, fingerprints, std::f64::consts::PI);
    let flat = &index.flat;
    let n = index.len();
    let best: Vec<Vec<(f64, NodeRef)>> = (0..n)
        .into_par_iter()
        .map_init(
            || (vec![0f64; n], Vec::<u32>::new()),
            |(acc, touched), i| {
                let mut out: Vec<(f64, NodeRef)> = Vec::new();
                let track = flat.refs[i].track;
                index.similar(i, false, acc, touched, |g, s| {
                    if s >= threshold && flat.refs[g].track != track {
                        out.push((s, flat.refs[g]));
                    }
                });
                out.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
                out.truncate(k);
                out
            },
        )
        .collect();
    let mut it = best.into_iter();
    tracks
        .iter()
        .map(|t| {
            (0..t.nodes.len())
                .map(|_| it.next().unwrap_or_default())
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::super::test_support::{fp, track};
    use super::*;

    #[test]
    fn nearest_of_other_tracks_is_the_brute_force_top_k() {
        // Three tracks whose fingerprints share APs in a pseudo-random way, headings all over.
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 33) as u32
        };
        let mut tracks = Vec::new();
        let mut fps = Vec::new();
        for t in 0..3 {
            let pts: Vec<(f64, f64, f64)> = (0..12)
                .map(|k| (k as f64, t as f64, (next() % 628) as f64 / 100.0))
                .collect();
            tracks.push(track(&pts));
            fps.push(
                (0..12)
                    .map(|_| {
                        let mut ids: Vec<u32> = (0..4).map(|_| next() % 10).collect();
                        ids.sort_unstable();
                        ids.dedup();
                        let rss: Vec<f32> =
                            ids.iter().map(|_| -40.0 - (next() % 50) as f32).collect();
                        Fingerprint::new(ids, rss)
                    })
                    .collect::<Vec<_>>(),
            );
        }
        let (threshold, k) = (0.2, 4);
        let got = nearest_of_other_tracks(&tracks, &fps, threshold, k);
        for (ta, track_fps) in fps.iter().enumerate() {
            for (na, f) in track_fps.iter().enumerate() {
                let mut want: Vec<(f64, NodeRef)> = Vec::new();
                for (tb, other) in fps.iter().enumerate().filter(|(tb, _)| *tb != ta) {
                    for (nb, g) in other.iter().enumerate() {
                        let s = f.similarity(g).min(1.0);
                        if s >= threshold && s > 0.0 {
                            want.push((
                                s,
                                NodeRef {
                                    track: tb,
                                    node: nb,
                                },
                            ));
                        }
                    }
                }
                want.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
                want.truncate(k);
                let g = &got[ta][na];
                assert_eq!(g.len(), want.len(), "node {ta}/{na}");
                for (x, y) in g.iter().zip(&want) {
                    assert_eq!(x.1, y.1, "node {ta}/{na}");
                    assert!(
                        (x.0 - y.0).abs() < 1e-6,
                        "node {ta}/{na}: {} vs {}",
                        x.0,
                        y.0
                    );
                }
            }
        }
        assert!(got.iter().flatten().any(|m| m.len() == k));
    }

    #[test]
    fn gating_by_similarity_distance_heading_and_travel() {
        // Track 0 walks east; track 1 has one pose near track 0's first (same heading), one far away, one
        // near but facing the other way.
        let t0 = track(&[(0.0, 0.0, 0.0), (5.0, 0.0, 0.0), (20.0, 0.0, 0.0)]);
        let t1 = track(&[(1.0, 0.0, 0.1), (100.0, 0.0, 0.0), (2.0, 0.0, 3.0)]);
        let fps = vec![
            vec![fp(&[1, 2, 3]), fp(&[1, 2, 3]), fp(&[1, 2, 3])],
            vec![fp(&[1, 2, 3]), fp(&[1, 2, 3]), fp(&[1, 2, 3])],
        ];
        let cfg = crate::config::LoopConfig::default().paper;
        let c = find_candidates(&[t0.clone(), t1.clone()], &fps, &cfg, 10.0);
        // With at most one candidate per node, each node keeps its most similar (ties: the first node).
        let one = find_candidates(
            &[t0, t1],
            &fps,
            &PaperLoops {
                max_per_node: 1,
                ..cfg.clone()
            },
            10.0,
        );
        assert_eq!(one.len(), 3);
        let pairs: Vec<(NodeRef, NodeRef)> = c.iter().map(|c| (c.a, c.b)).collect();
        let r = |track, node| NodeRef { track, node };
        // (0,0)-(0,1): same track, 5 m of travel < 10 m: odometry's job. (0,0)-(0,2): 20 m travel, 20 m
        // apart: a same-track loop, as (0,1)-(0,2) with 15 m. (0,0)-(1,0): yes. (1,1): 100 m away. (1,2):
        // heading differs by 3 rad.
        assert_eq!(
            pairs,
            vec![
                (r(0, 0), r(0, 2)),
                (r(0, 0), r(1, 0)),
                (r(0, 1), r(0, 2)),
                (r(0, 1), r(1, 0)),
                (r(0, 2), r(1, 0))
            ]
        );
        assert!(c.iter().all(|c| (c.similarity - 1.0).abs() < 1e-12));
        // A dissimilar pair is dropped by theta_s: one shared AP of three -> similarity 1/3.
        let fps2 = vec![vec![fp(&[1, 2, 3])], vec![fp(&[3, 4, 5])]];
        let t0 = track(&[(0.0, 0.0, 0.0)]);
        let t1 = track(&[(1.0, 0.0, 0.0)]);
        assert!(find_candidates(&[t0, t1], &fps2, &cfg, 10.0).is_empty());
    }
}
