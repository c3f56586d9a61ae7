//! Walk refit (beyond the paper): after the solve, each walk is moved as a whole, by the rotation and
//! scale about its first node and the small translation under which its fingerprints agree best with
//! every other walk's at their solved positions: the kernel likelihood of `crate::stages::walkfit` (each node's
//! log support floored, so matches in other corridors cost a bounded amount) plus Gaussian priors on the
//! rotation, scale and translation. The loops pin walks at single matches, each often metres off on real
//! floors; the refit weighs all of a walk's matches at once, and what it corrects is what a short
//! crowdsourced walk gets wrong as a whole: its compass bias and its step length.
//!
//! All walks are refitted against the same solved map, and each moves half way (`damping`): two walks
//! that disagree would otherwise each move the whole way onto the other and swap their error. Their
//! common scale (the fitted scales' median) is divided out first (`keep_common_scale`): the fit corrects
//! each walk's step length against the others', and the floor keeps the dead reckoning's.
use crate::config::RefitConfig;
use crate::stages::fingerprints::Fingerprint;
use crate::stages::loops::nearest_of_other_tracks;
use crate::stages::motion::Track;
use crate::stages::walkfit::{Kernel, SUPPORT_FLOOR};
pub use crate::stages::walkfit::{Tie, WalkMove};
use rayon::prelude::*;
use rfslam_graph::variables::Pose2;
use serde::Serialize;

/// What the refit did, walk by walk (the move applied, after damping).
#[derive(Clone, Debug, Default, Serialize)]
pub struct RefitReport {
    /// The move applied to each walk, in track order.
    pub moves: Vec<WalkMove>,
    /// Mean distance a node moved, m.
    pub mean_shift: f64,
    /// The median of the fitted scales of the walks with matches or ties, before damping: the common
    /// scale the fit would give the walks.
    pub common_scale: f64,
    /// Whether it was divided out (`keep_common_scale`), so the walks keep the dead reckoning's.
    pub common_scale_divided: bool,
}

/// Per node, its most similar nodes of other tracks: `(similarity, track, node)`, best first.
fn matches_of(
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    cfg: &RefitConfig,
) -> Vec<Vec<Vec<(f64, usize, usize)>>> {
    nearest_of_other_tracks(tracks, fingerprints, cfg.min_similarity, cfg.matches)
        .into_iter()
        .map(|track| {
            track
                .into_iter()
                .map(|m| m.into_iter().map(|(s, r)| (s, r.track, r.node)).collect())
                .collect()
        })
        .collect()
}

/// The kernel a match supports a position with, from the refit's settings.
fn kernel_of(cfg: &RefitConfig) -> Kernel {
    Kernel {
        sigma: cfg.kernel_sigma,
        similarity_power: cfg.similarity_power,
        // The refit's matches are between walks of the same solve, not on a map.
        map_uncertainty: false,
    }
}

/// Refits every walk of `estimate` (one pose per node of `tracks`) against the others; returns the moved
/// estimate. `ties` (one list per walk, or empty) hold nodes near other walks' solved nodes. With
/// `covariances` (each node's position covariance, `refit.map_uncertainty`), a match on an uncertain
/// node supports a wider place, less ([`Kernel::spatial_uncertain`]).
pub fn refit(
    tracks: &[Track],
    estimate: &[Vec<Pose2>],
    fingerprints: &[Vec<Fingerprint>],
    ties: &[Vec<Tie>],
    cfg: &RefitConfig,
    covariances: Option<&[Vec<[f64; 3]>]>,
) -> (Vec<Vec<Pose2>>, RefitReport) {
    let matches = matches_of(tracks, fingerprints, cfg);
    let kernel = kernel_of(cfg);
    let none = Vec::new();
    let mut fitted: Vec<Option<WalkMove>> = (0..tracks.len())
        .into_par_iter()
        .map(|t| {
            let ties = ties.get(t).unwrap_or(&none);
            fit_move(t, estimate, &matches[t], ties, &kernel, cfg, covariances)
        })
        .collect();
    let common = common_scale(&fitted);
    if cfg.keep_common_scale {
        for m in fitted.iter_mut().flatten() {
            m.scale /= common;
        }
    }
    let moves: Vec<WalkMove> = fitted
        .iter()
        .map(|m| m.map_or(WalkMove::IDENTITY, |m| m.part(1.0 - cfg.damping)))
        .collect();
    let moved: Vec<Vec<Pose2>> = estimate
        .iter()
        .zip(&moves)
        .map(|(walk, m)| {
            let pivot = walk.first().map_or([0.0, 0.0], |p| [p.x, p.y]);
            walk.iter().map(|p| m.apply(pivot, p)).collect()
        })
        .collect();
    let (mut sum, mut n) = (0.0, 0usize);
    for (a, b) in estimate.iter().flatten().zip(moved.iter().flatten()) {
        sum += (a.x - b.x).hypot(a.y - b.y);
        n += 1;
    }
    let report = RefitReport {
        moves,
        mean_shift: sum / n.max(1) as f64,
        common_scale: common,
        common_scale_divided: cfg.keep_common_scale,
    };
    (moved, report)
}

/// The median of the fitted walks' scales (1 when none was fitted): their common scale, which one walk
/// fitted far off does not move. Nothing in the kernel fit observes it (the anchors fix positions, not
/// the step length), and on real floors it leans small: an end node of a walk finds its matches mostly
/// inward, where more walks pass.
fn common_scale(fitted: &[Option<WalkMove>]) -> f64 {
    let mut scales: Vec<f64> = fitted.iter().flatten().map(|m| m.scale).collect();
    if scales.is_empty() {
        return 1.0;
    }
    scales.sort_by(f64::total_cmp);
    let n = scales.len();
    if n % 2 == 1 {
        scales[n / 2]
    } else {
        0.5 * (scales[n / 2 - 1] + scales[n / 2])
    }
}

/// The move of walk `t` maximising its kernel likelihood on the other walks plus the priors: grids over
/// rotation and scale, then translation, within two prior deviations, then a pattern search inside the
/// same box. `None` for a walk with no match and no tie: nothing to fit it to.
fn fit_move(
    t: usize,
    estimate: &[Vec<Pose2>],
    matches: &[Vec<(f64, usize, usize)>],
    ties: &[Tie],
    kernel: &Kernel,
    cfg: &RefitConfig,
    covariances: Option<&[Vec<[f64; 3]>]>,
) -> Option<WalkMove> {
    let walk = &estimate[t];
    let first = walk.first()?;
    let pivot = [first.x, first.y];
    let used: Vec<usize> = (0..walk.len())
        .filter(|&k| !matches[k].is_empty())
        .collect();
    if used.is_empty() && ties.is_empty() {
        return None;
    }
    // Each match's similarity weight, once: only its distance changes with the move.
    let weighted: Vec<Vec<(f64, usize, usize)>> = matches
        .iter()
        .map(|m| {
            m.iter()
                .map(|&(s, u, j)| (kernel.similarity_weight(s), u, j))
                .collect()
        })
        .collect();
    let score = |m: &WalkMove| -> f64 {
        let prior = -(m.translation[0].powi(2) + m.translation[1].powi(2))
            / (2.0 * cfg.translation_sigma.powi(2))
            - m.rotation.powi(2) / (2.0 * cfg.rotation_sigma.powi(2))
            - (m.scale - 1.0).powi(2) / (2.0 * cfg.scale_sigma.powi(2));
        let tied: f64 = ties
            .iter()
            .map(|tie| {
                let (q, o) = (
                    m.apply(pivot, &walk[tie.node]),
                    estimate[tie.other][tie.other_node],
                );
                -((q.x - o.x).powi(2) + (q.y - o.y).powi(2)) / (2.0 * tie.sigma.powi(2))
            })
            .sum();
        let data: f64 = used
            .iter()
            .map(|&k| {
                let q = m.apply(pivot, &walk[k]);
                // Each other walk supports a node by its best match only: summing all its matches
                // would count its nodes' density, and a walk whose PDR is too short (its nodes
                // crowded) would pull every other walk onto it.
                let mut best: Vec<(usize, f64)> = Vec::with_capacity(matches[k].len());
                for &(sw, u, j) in &weighted[k] {
                    let o = estimate[u][j];
                    let d2 = (o.x - q.x).powi(2) + (o.y - q.y).powi(2);
                    let w = sw
                        * match covariances {
                            Some(c) => kernel.spatial_uncertain(d2, c[u][j]),
                            None => kernel.spatial(d2),
                        };
                    match best.iter_mut().find(|(v, _)| *v == u) {
                        Some(b) => b.1 = b.1.max(w),
                        None => best.push((u, w)),
                    }
                }
                (SUPPORT_FLOOR + best.iter().map(|b| b.1).sum::<f64>()).ln()
            })
            .sum();
        prior + tied + data
    };
    // Grid steps: a quarter of the rotation's prior deviation, half the scale's, 1 m for translation.
    // (The config's validation keeps every deviation positive.)
    let grid = |sigma: f64, step: f64| -> Vec<f64> {
        let n = (2.0 * sigma / step).floor() as i64;
        (-n..=n).map(|k| k as f64 * step).collect()
    };
    let (rot_step, scale_step) = (cfg.rotation_sigma / 4.0, cfg.scale_sigma / 2.0);
    let rotations = grid(cfg.rotation_sigma, rot_step);
    let scales = grid(cfg.scale_sigma, scale_step);
    let shifts = grid(cfg.translation_sigma, 1.0);
    // Rotation and scale first (they move the far end of a walk most), then the translation, then all
    // together by the pattern search.
    let mut best = (score(&WalkMove::IDENTITY), WalkMove::IDENTITY);
    for &rotation in &rotations {
        for &ds in &scales {
            let m = WalkMove {
                rotation,
                scale: 1.0 + ds,
                ..WalkMove::IDENTITY
            };
            let s = score(&m);
            if s > best.0 {
                best = (s, m);
            }
        }
    }
    let turned = best.1;
    // The pattern search stays in the grids' box, two prior deviations each way: beyond it the priors
    // are too weak against a walk's many matches to stop it (on ILC B1 a walk went 0.48 rad and 41 %
    // in scale).
    let box_edge = |sigma: f64| 2.0 * sigma + 1e-9;
    let within = |m: &WalkMove| {
        m.rotation.abs() <= box_edge(cfg.rotation_sigma)
            && (m.scale - 1.0).abs() <= box_edge(cfg.scale_sigma)
            && m.translation[0].abs() <= box_edge(cfg.translation_sigma)
            && m.translation[1].abs() <= box_edge(cfg.translation_sigma)
    };
    for &dx in &shifts {
        for &dy in &shifts {
            let m = WalkMove {
                translation: [dx, dy],
                ..turned
            };
            let s = score(&m);
            if s > best.0 {
                best = (s, m);
            }
        }
    }
    for f in [0.5, 0.25, 0.1] {
        loop {
            let mut moved = false;
            let b = best.1;
            // One step along each parameter, both ways: (dx, dy, rotation, scale).
            let (t, r, c) = (f, f * rot_step, f * scale_step);
            for d in [
                [t, 0.0, 0.0, 0.0],
                [-t, 0.0, 0.0, 0.0],
                [0.0, t, 0.0, 0.0],
                [0.0, -t, 0.0, 0.0],
                [0.0, 0.0, r, 0.0],
                [0.0, 0.0, -r, 0.0],
                [0.0, 0.0, 0.0, c],
                [0.0, 0.0, 0.0, -c],
            ] {
                let m = WalkMove {
                    rotation: b.rotation + d[2],
                    scale: b.scale + d[3],
                    translation: [b.translation[0] + d[0], b.translation[1] + d[1]],
                };
                if !within(&m) {
                    continue;
                }
                let s = score(&m);
                if s > best.0 {
                    best = (s, m);
                    moved = true;
                }
            }
            if !moved {
                break;
            }
        }
    }
    Some(best.1)
}

#[cfg(test)]
mod tests;
