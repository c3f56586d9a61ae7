//! The rigid fit of a walk's PDR to the map: the rotation and translation under which all its
//! fingerprints' matches agree best.
use super::{PlaceTie, RadioMap, SimilarityField};
use crate::config::LocalizeConfig;
use crate::stages::motion::Track;
use crate::stages::walkfit::{Kernel, SUPPORT_FLOOR};
use rfslam_graph::variables::Pose2;

/// A rigid placement of a walk's PDR: rotated by `rotation` about `centre` (its centroid), then moved by
/// `translation`; `score` is the log-likelihood of its fingerprints on the map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkFit {
    /// The walk's centroid, the rotation's pivot, [x, y] m in the PDR's frame.
    pub centre: [f64; 2],
    /// The rotation about `centre`, rad.
    pub rotation: f64,
    /// The shift applied after the rotation, [x, y] m.
    pub translation: [f64; 2],
    /// The log-likelihood of the walk's fingerprints on the map at this placement.
    pub score: f64,
    /// How much better the fit explains the fingerprints than the best candidate placing the walk's
    /// centroid at least [`AMBIGUITY_DISTANCE`] away (log-likelihood; infinite when there is none): a
    /// small margin is a walk that fits two places about as well.
    pub margin: f64,
}

impl WalkFit {
    /// The PDR pose `p` placed on the map: rotated about `centre`, then translated.
    pub fn apply(&self, p: &Pose2) -> Pose2 {
        crate::stages::walkfit::WalkMove {
            rotation: self.rotation,
            scale: 1.0,
            translation: self.translation,
        }
        .apply(self.centre, p)
    }
}

/// A candidate fit whose centroid lies this far from the best one's is another place, m.
pub const AMBIGUITY_DISTANCE: f64 = 6.0;

/// The spatial part of `kernel` for a match at map fingerprint `j`, `d` away: [`Kernel::spatial`], or
/// with `map_uncertainty` on a map with covariances, [`Kernel::spatial_uncertain`] with its covariance.
/// (The full 2x2 covariance instead of its isotropic part measured no better: `docs/MOTION.md`.)
pub fn spatial_at(kernel: &Kernel, map: &RadioMap, j: usize, d: [f64; 2]) -> f64 {
    let d2 = d[0] * d[0] + d[1] * d[1];
    match map.covariance(j).filter(|_| kernel.map_uncertainty) {
        Some(c) => kernel.spatial_uncertain(d2, c),
        None => kernel.spatial(d2),
    }
}

/// Per node, its most similar map fingerprints `(similarity, map index)`.
pub(super) type Matches = Vec<Vec<(f64, usize)>>;

/// The kernel support of the matches `m` for the position `q`. (Counting each map walk by its best
/// match only, as the walk refit does, measured mixed here: `docs/MOTION.md`.)
/// `m` holds each match's [`Kernel::similarity_weight`], not its similarity.
fn support(map: &RadioMap, m: &[(f64, usize)], q: [f64; 2], kernel: &Kernel) -> f64 {
    m.iter()
        .map(|&(w, j)| {
            let p = map.position(j);
            w * spatial_at(kernel, map, j, [p[0] - q[0], p[1] - q[1]])
        })
        .sum()
}

/// The rigid placement of the walk's PDR that best explains all its fingerprints at once: the sum over
/// nodes of the log kernel support (a node whose matches all lie elsewhere costs a bounded amount, so a
/// few wrong matches cannot pull the walk), plus the `ties` and a compass prior on the rotation.
/// Candidates are the offsets from each node to its five best matches, and those putting each tied node
/// on its place, at every searched rotation; the best is refined by a pattern search. Fitting the whole
/// walk, rather than averaging each node's matches, keeps a node's matches in other corridors from
/// biasing it. With a `field`, each node also scores `opts.field_weight` times its
/// [`SimilarityField::log_ratio`] at its place.
pub fn fit_walk(
    track: &Track,
    matches: &Matches,
    map: &RadioMap,
    field: Option<&SimilarityField>,
    ties: &[PlaceTie],
    opts: &LocalizeConfig,
) -> Option<WalkFit> {
    let used: Vec<usize> = (0..matches.len())
        .filter(|&i| !matches[i].is_empty())
        .collect();
    if used.is_empty() && ties.is_empty() {
        return None;
    }
    let centre = centroid(track);
    let kernel = opts.kernel();
    let weighted: Matches = matches
        .iter()
        .map(|m| {
            m.iter()
                .map(|&(s, j)| (kernel.similarity_weight(s), j))
                .collect()
        })
        .collect();
    // The compass: the walk's rotation has the heading prior's spread (the pose graph's compass priors
    // see only the walk's shape, not a rotation the fit already made).
    let compass = |r: f64| -r * r / (2.0 * opts.heading_variance);
    let score = |f: &WalkFit| -> f64 {
        let tied: f64 = ties
            .iter()
            .map(|t| t.score(&f.apply(&track.nodes[t.node].pose)))
            .sum();
        compass(f.rotation)
            + tied
            + used
                .iter()
                .map(|&i| {
                    let p = f.apply(&track.nodes[i].pose);
                    let q = [p.x, p.y];
                    (SUPPORT_FLOOR + support(map, &weighted[i], q, &kernel)).ln()
                        + field.map_or(0.0, |fl| opts.field_weight * fl.log_ratio(i, q))
                })
                .sum::<f64>()
    };
    let steps = if opts.rotation_step > 0.0 {
        (opts.max_rotation / opts.rotation_step).floor() as i64
    } else {
        0
    };
    let mut best: Option<WalkFit> = None;
    let mut scored: Vec<([f64; 2], f64)> = Vec::new();
    // From no rotation outwards: of fits that score alike (a walk held by ties alone), the compass's.
    let order = (0..=steps).flat_map(|k| if k == 0 { vec![0] } else { vec![k, -k] });
    for k in order {
        let rotation = k as f64 * opts.rotation_step;
        let turned = WalkFit {
            centre,
            rotation,
            translation: [0.0, 0.0],
            score: 0.0,
            margin: f64::INFINITY,
        };
        // Each tie proposes the translation that puts its node on its place.
        let mut candidates: Vec<[f64; 2]> = used
            .iter()
            .flat_map(|&i| {
                let p = turned.apply(&track.nodes[i].pose);
                matches[i].iter().take(5).map(move |&(_, j)| {
                    let m = map.position(j);
                    [(m[0] - p.x).round(), (m[1] - p.y).round()]
                })
            })
            .chain(ties.iter().map(|t| {
                let p = turned.apply(&track.nodes[t.node].pose);
                [(t.position[0] - p.x).round(), (t.position[1] - p.y).round()]
            }))
            .collect();
        candidates.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        candidates.dedup();
        for translation in candidates {
            let mut f = WalkFit {
                translation,
                ..turned
            };
            f.score = score(&f);
            let c = f.apply(&Pose2::new(centre[0], centre[1], 0.0));
            scored.push(([c.x, c.y], f.score));
            if best.is_none_or(|b| f.score > b.score) {
                best = Some(f);
            }
        }
    }
    let mut best = best?;
    let turn = if steps > 0 { opts.rotation_step } else { 0.0 };
    let runner_up = |b: &WalkFit| -> f64 {
        let c = b.apply(&Pose2::new(centre[0], centre[1], 0.0));
        scored
            .iter()
            .filter(|(p, _)| (p[0] - c.x).hypot(p[1] - c.y) >= AMBIGUITY_DISTANCE)
            .map(|(_, s)| *s)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    for step in [1.0, 0.5, 0.25] {
        loop {
            let mut moved = false;
            for d in [
                [step, 0.0, 0.0],
                [-step, 0.0, 0.0],
                [0.0, step, 0.0],
                [0.0, -step, 0.0],
                [0.0, 0.0, turn * step / 2.0],
                [0.0, 0.0, -turn * step / 2.0],
            ] {
                // The rotation stays within the searched range: the compass bounds it.
                if d == [0.0; 3] || (best.rotation + d[2]).abs() > opts.max_rotation + 1e-9 {
                    continue;
                }
                let mut f = WalkFit {
                    translation: [best.translation[0] + d[0], best.translation[1] + d[1]],
                    rotation: best.rotation + d[2],
                    ..best
                };
                f.score = score(&f);
                if f.score > best.score {
                    best = f;
                    moved = true;
                }
            }
            if !moved {
                break;
            }
        }
    }
    // Against the other places' coarse candidates: a lower bound on each, so the margin is generous.
    best.margin = best.score - runner_up(&best);
    Some(best)
}

fn centroid(track: &Track) -> [f64; 2] {
    let n = track.nodes.len().max(1) as f64;
    [
        track.nodes.iter().map(|n| n.pose.x).sum::<f64>() / n,
        track.nodes.iter().map(|n| n.pose.y).sum::<f64>() / n,
    ]
}
