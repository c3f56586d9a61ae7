//! Loop candidates to loop edges: a turning loop where both poses sit at turns whose segments match by
//! ICP, else a fingerprint loop with the variance model's xy variance.
use super::{LoopCandidate, LoopEdge, LoopKind, LoopShape, NodeRef};
use crate::config::TurningConfig;
use crate::stages::model::VarianceModel;
use crate::stages::motion::Track;
use crate::stages::turning::{Turn, TurnDetector, TurnMatcher};
use rayon::prelude::*;
use rfslam_graph::variables::Pose2;
use std::collections::BTreeMap;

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
/// A fingerprint loop's position variance is `variance_scale` times the model's, shaped by `shape` on
/// the two nodes' headings.
/// Each pair of turns is matched once (segments centred on the detected turns), however many candidates
/// fall near it.
pub fn classify(
    candidates: &[LoopCandidate],
    tracks: &[Track],
    turns: &[Vec<Turn>],
    model: &VarianceModel,
    (variance_scale, shape): (f64, LoopShape),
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
    let matched: Vec<Option<crate::stages::turning::TurnMatch>> = pairs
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
                xy_variance: model.variance(c.similarity) * variance_scale,
                shape: shape.factors(
                    poses[c.a.track][c.a.node].theta,
                    poses[c.b.track][c.b.node].theta,
                ),
                share: 1.0,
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
                        edge.shape = [1.0, 1.0];
                    }
                }
            }
            edge
        })
        .collect()
}

/// Caps the information of the loops joining each pair of tracks (a track with itself included) at
/// `cap` loops' worth: a pair with `n > cap` loops has every loop's share of it set to `n / cap` (the
/// graph multiplies its variance by that). Two short walks through one place match at many
/// near-identical fingerprints, and those matches share one error.
pub fn share_pair_information(edges: &mut [LoopEdge], cap: f64) {
    let pair = |e: &LoopEdge| (e.a.track.min(e.b.track), e.a.track.max(e.b.track));
    let mut count: BTreeMap<(usize, usize), usize> = BTreeMap::new();
    for e in edges.iter() {
        *count.entry(pair(e)).or_default() += 1;
    }
    for e in edges.iter_mut() {
        let n = count[&pair(e)] as f64;
        if n > cap {
            e.share = n / cap;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_support::track;
    use super::*;
    use crate::config::ModelConfig;

    #[test]
    fn pairs_of_tracks_share_their_loops_information() {
        let edge = |ta, tb| LoopEdge {
            a: NodeRef { track: ta, node: 0 },
            b: NodeRef { track: tb, node: 1 },
            kind: LoopKind::Fingerprint,
            similarity: 0.9,
            xy_variance: 2.0,
            shape: [1.0, 1.0],
            share: 1.0,
            fitness: None,
        };
        // Tracks 0 and 1 joined four times (either way round), 1 and 2 once.
        let mut e = vec![edge(0, 1), edge(1, 0), edge(0, 1), edge(1, 2), edge(0, 1)];
        share_pair_information(&mut e, 2.0);
        let v: Vec<f64> = e.iter().map(|e| e.graph_variance()).collect();
        assert_eq!(v, [4.0, 4.0, 4.0, 2.0, 4.0]);
        // Four loops of variance 4 inform like two of variance 2.
        let info: f64 = e[..3]
            .iter()
            .chain(&e[4..])
            .map(|e| 1.0 / e.graph_variance())
            .sum();
        assert_eq!(info, 1.0);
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
        let e = classify(
            &[c],
            &[t],
            &[vec![]],
            &model,
            (1.0, LoopShape::ROUND),
            &TurningConfig::default(),
        );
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
            let e = classify(&[c], &tracks, &turns, &model, (1.0, LoopShape::ROUND), &cfg);
            assert_eq!(e[0].kind, LoopKind::Turning, "{turns:?}");
            // The paper's 5.0 for a loop the model gives 9.0; the model's own 1.0 when it is smaller.
            assert_eq!(e[0].xy_variance, expected);
        }
    }
}
