//! Loop closures (the paper's "Finding Loop Closure Candidates" and the loop edges): fingerprint pairs
//! within and across users, gated by odometric distance (50 m) and heading difference (0.3 rad), similar
//! to at least theta_s; then each is a turning loop (both poses at detected turns whose segments match by
//! ICP, xy variance 5.0) or a fingerprint loop (xy variance var(d|s) from the model). Both have a zero
//! transform and orientation variance 1000.
//!
//! The search never compares all pairs: an inverted index maps each AP to the fingerprints that hear it,
//! and each fingerprint accumulates dot products only with later fingerprints sharing an AP and heading
//! roughly the same way (the index is split by heading sector), so the cost grows with the number of
//! co-visible pairs that can pass the heading gate. Fingerprints are processed in parallel.
use crate::config::{LoopConfig, TurningConfig};
use crate::fingerprint::Fingerprint;
use crate::model::VarianceModel;
use crate::motion::Track;
use crate::turning::{Turn, TurnDetector, TurnMatcher};
use rayon::prelude::*;
use rfslam_graph::variables::{wrap_angle, Pose2};
use serde::Serialize;
use std::collections::BTreeMap;

/// A node of a track.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
pub struct NodeRef {
    pub track: usize,
    pub node: usize,
}

/// A pair similar enough to be a loop.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LoopCandidate {
    pub a: NodeRef,
    pub b: NodeRef,
    pub similarity: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LoopKind {
    Fingerprint,
    Turning,
}

/// A loop edge: zero transform between `a` and `b` with the given position variance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LoopEdge {
    pub a: NodeRef,
    pub b: NodeRef,
    pub kind: LoopKind,
    pub similarity: f64,
    pub xy_variance: f64,
    /// ICP fitness, when the pair was matched as a turn.
    pub fitness: Option<f64>,
}

/// All nodes of all tracks in one flat list, with what the gates need.
struct Flat {
    refs: Vec<NodeRef>,
    pose: Vec<Pose2>,
    distance: Vec<f64>,
}

impl Flat {
    fn new(tracks: &[Track]) -> Self {
        let mut f = Flat {
            refs: Vec::new(),
            pose: Vec::new(),
            distance: Vec::new(),
        };
        for (t, tr) in tracks.iter().enumerate() {
            for (k, n) in tr.nodes.iter().enumerate() {
                f.refs.push(NodeRef { track: t, node: k });
                f.pose.push(n.pose);
                f.distance.push(n.distance);
            }
        }
        f
    }
}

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
    cfg: &LoopConfig,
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
                        && (flat.distance[g] - flat.distance[i]).abs() < cfg.min_travel_same_track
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

/// The turns of every track (on its node headings).
pub fn detect_turns(tracks: &[Track], cfg: &TurningConfig) -> Vec<Vec<Turn>> {
    let det = TurnDetector {
        window: cfg.window,
        threshold: cfg.angle_threshold,
    };
    tracks
        .iter()
        .map(|t| det.detect(&t.nodes.iter().map(|n| n.pose.theta).collect::<Vec<_>>()))
        .collect()
}

/// Turns candidates into loop edges: turning loops where both poses sit at turns whose segments match.
/// Each pair of turns is matched once (segments centred on the detected turns), however many candidates
/// fall near it.
pub fn classify(
    candidates: &[LoopCandidate],
    tracks: &[Track],
    turns: &[Vec<Turn>],
    model: &VarianceModel,
    cfg: &TurningConfig,
) -> Vec<LoopEdge> {
    let poses: Vec<Vec<Pose2>> = tracks
        .iter()
        .map(|t| t.nodes.iter().map(|n| n.pose).collect())
        .collect();
    let matcher = TurnMatcher {
        window: cfg.window,
        fitness_threshold: cfg.fitness_threshold,
        ..Default::default()
    };
    // The detected turn a node sits at, if any.
    let turn_of = |r: NodeRef| {
        turns[r.track]
            .iter()
            .filter(|t| t.index.abs_diff(r.node) <= cfg.near_turn)
            .min_by_key(|t| t.index.abs_diff(r.node))
            .map(|t| t.index)
    };
    let keyed: Vec<Option<(NodeRef, NodeRef)>> = candidates
        .iter()
        .map(|c| {
            if !cfg.enabled {
                return None;
            }
            let (ta, tb) = (turn_of(c.a)?, turn_of(c.b)?);
            Some((
                NodeRef {
                    track: c.a.track,
                    node: ta,
                },
                NodeRef {
                    track: c.b.track,
                    node: tb,
                },
            ))
        })
        .collect();
    let mut pairs: Vec<(NodeRef, NodeRef)> = keyed.iter().flatten().copied().collect();
    pairs.sort();
    pairs.dedup();
    let matched: Vec<Option<crate::turning::TurnMatch>> = pairs
        .par_iter()
        .map(|(a, b)| matcher.compare(&poses[a.track], a.node, &poses[b.track], b.node))
        .collect();
    candidates
        .iter()
        .zip(&keyed)
        .map(|(c, key)| {
            let mut edge = LoopEdge {
                a: c.a,
                b: c.b,
                kind: LoopKind::Fingerprint,
                similarity: c.similarity,
                xy_variance: model.variance(c.similarity),
                fitness: None,
            };
            if let Some(k) = key {
                let i = pairs.binary_search(k).expect("every key was matched");
                if let Some(m) = matched[i] {
                    edge.fitness = Some(m.icp.fitness);
                    if m.is_match {
                        // A matched turning confirms the loop, never makes it less certain: the
                        // paper's 5.0 is below every fingerprint variance of its model.
                        edge.kind = LoopKind::Turning;
                        edge.xy_variance = edge.xy_variance.min(cfg.xy_variance);
                    }
                }
            }
            edge
        })
        .collect()
}

/// Caps the information of the loops joining each pair of tracks (a track with itself included) at
/// `cap` loops' worth: a pair with `n > cap` loops has every variance multiplied by `n / cap`. Two short
/// walks through one place match at many near-identical fingerprints, and those matches share one error.
pub fn share_pair_information(edges: &mut [LoopEdge], cap: f64) {
    let pair = |e: &LoopEdge| (e.a.track.min(e.b.track), e.a.track.max(e.b.track));
    let mut count: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for e in edges.iter() {
        *count.entry(pair(e)).or_default() += 1;
    }
    for e in edges.iter_mut() {
        let n = count[&pair(e)] as f64;
        if n > cap {
            e.xy_variance *= n / cap;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ModelConfig;
    use crate::motion::Node;

    fn track(points: &[(f64, f64, f64)]) -> Track {
        let mut d = 0.0;
        let mut nodes = Vec::new();
        for (k, &(x, y, th)) in points.iter().enumerate() {
            if k > 0 {
                let (px, py, _) = points[k - 1];
                d += ((x - px).powi(2) + (y - py).powi(2)).sqrt();
            }
            nodes.push(Node {
                t: k as f64,
                scan: k,
                pose: Pose2::new(x, y, th),
                distance: d,
            });
        }
        Track {
            nodes,
            ..Default::default()
        }
    }

    fn fp(ids: &[u32]) -> Fingerprint {
        Fingerprint::new(ids.to_vec(), ids.iter().map(|_| -60.0).collect())
    }

    #[test]
    fn pairs_of_tracks_share_their_loops_information() {
        let edge = |ta, tb| LoopEdge {
            a: NodeRef { track: ta, node: 0 },
            b: NodeRef { track: tb, node: 1 },
            kind: LoopKind::Fingerprint,
            similarity: 0.9,
            xy_variance: 2.0,
            fitness: None,
        };
        // Tracks 0 and 1 joined four times (either way round), 1 and 2 once.
        let mut e = vec![edge(0, 1), edge(1, 0), edge(0, 1), edge(1, 2), edge(0, 1)];
        share_pair_information(&mut e, 2.0);
        let v: Vec<f64> = e.iter().map(|e| e.xy_variance).collect();
        assert_eq!(v, [4.0, 4.0, 4.0, 2.0, 4.0]);
        // Four loops of variance 4 inform like two of variance 2.
        let info: f64 = e[..3]
            .iter()
            .chain(&e[4..])
            .map(|e| 1.0 / e.xy_variance)
            .sum();
        assert_eq!(info, 1.0);
    }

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
        let cfg = LoopConfig::default();
        let c = find_candidates(&[t0.clone(), t1.clone()], &fps, &cfg);
        // With at most one candidate per node, each node keeps its most similar (ties: the first node).
        let one = find_candidates(
            &[t0, t1],
            &fps,
            &LoopConfig {
                max_per_node: 1,
                ..LoopConfig::default()
            },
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
        assert!(find_candidates(&[t0, t1], &fps2, &cfg).is_empty());
    }

    #[test]
    fn fingerprint_loops_take_the_model_variance() {
        let samples: Vec<(f64, f64)> = (0..100).map(|k| (0.75 + 0.002 * k as f64, 3.0)).collect();
        let model = VarianceModel::train(&samples, &ModelConfig::default()).unwrap();
        let t = track(&[(0.0, 0.0, 0.0), (30.0, 0.0, 0.0)]);
        let c = LoopCandidate {
            a: NodeRef { track: 0, node: 0 },
            b: NodeRef { track: 0, node: 1 },
            similarity: 0.8,
        };
        let e = classify(&[c], &[t], &[vec![]], &model, &TurningConfig::default());
        assert_eq!(e[0].kind, LoopKind::Fingerprint);
        assert_eq!(e[0].xy_variance, 9.0);
        assert_eq!(e[0].fitness, None);
    }

    #[test]
    fn a_matched_turning_never_weakens_a_loop() {
        // Two walks turning left at the same corner (1 m steps east, then north).
        let l: Vec<(f64, f64, f64)> = (0..40)
            .map(|k| {
                if k <= 20 {
                    (k as f64, 0.0, 0.0)
                } else {
                    (20.0, (k - 20) as f64, std::f64::consts::FRAC_PI_2)
                }
            })
            .collect();
        let tracks = [track(&l), track(&l)];
        let cfg = TurningConfig {
            window: 10,
            ..Default::default()
        };
        let turns = detect_turns(&tracks, &cfg);
        let c = LoopCandidate {
            a: NodeRef { track: 0, node: 20 },
            b: NodeRef { track: 1, node: 20 },
            similarity: 0.8,
        };
        for (distance, expected) in [(3.0, 5.0), (1.0, 1.0)] {
            let samples: Vec<(f64, f64)> = (0..100)
                .map(|k| (0.75 + 0.002 * k as f64, distance))
                .collect();
            let model = VarianceModel::train(&samples, &ModelConfig::default()).unwrap();
            let e = classify(&[c], &tracks, &turns, &model, &cfg);
            assert_eq!(e[0].kind, LoopKind::Turning, "{turns:?}");
            // The paper's 5.0 for a loop the model gives 9.0; the model's own 1.0 when it is smaller.
            assert_eq!(e[0].xy_variance, expected);
        }
    }
}
