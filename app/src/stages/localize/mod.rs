//! Radio-map localisation (the paper's stated next step): a new walk is placed on an existing map. Each
//! of its fingerprints finds the map's most similar ones; the walk's PDR is first fitted whole, by the
//! rotation and translation under which all its fingerprints' matches agree best (a kernel likelihood,
//! robust to matches elsewhere) and its nodes land where the map looks like them (the similarity field,
//! `field.rs`); then each node gets a position prior at its matches near that place
//! (Cauchy-robust), the compass a heading prior, the PDR joins the nodes, and the small pose graph is
//! solved, the priors taken again around the solved walk until it settles. Averaging each node's matches
//! instead (weighted kNN) mixes the corridors its matches come from, and measured worse on ILC
//! (`docs/MOTION.md`).

mod field;
mod fit;
mod plot;
mod radio_map;
pub use field::SimilarityField;
use fit::Matches;
pub use fit::{fit_walk, spatial_at, WalkFit, AMBIGUITY_DISTANCE};
pub use plot::placement_plot;
pub use radio_map::RadioMap;

use crate::config::edge_groups::EdgeGroup;
use crate::config::{Config, LocalizeConfig};
use crate::dataset::UserLog;
use crate::error::{Error, Result};
use crate::stages::fingerprints::Fingerprint;
use crate::stages::motion::Track;
pub use crate::stages::walkfit::{Kernel, SUPPORT_FLOOR};
use rfslam_graph::graph::PoseGraph;
use rfslam_graph::noise::Information;
use rfslam_graph::optimizers::{self, RustBackend, SolverOptions};
use rfslam_graph::robust::{RobustLoss, RobustPolicy};
use rfslam_graph::variables::Pose2;

impl LocalizeConfig {
    /// The fit's kernel from the localisation settings.
    pub fn kernel(&self) -> Kernel {
        Kernel {
            sigma: self.kernel_sigma,
            similarity_power: self.similarity_power,
            map_uncertainty: self.map_uncertainty,
        }
    }
}

/// A walk placed on the map: a pose per node of its track, how many nodes had a match, and the rigid fit
/// that placed its PDR before the pose graph bent it.
#[derive(Clone, Debug)]
pub struct Localized {
    /// A pose per node of the track, in the map's frame (m, rad).
    pub poses: Vec<Pose2>,
    /// Number of nodes with a position prior from matches near the placed walk (in the last round).
    pub matched: usize,
    /// The rigid fit that placed the walk's PDR.
    pub fit: WalkFit,
}

/// A node of the walk held near a known place by a Gaussian: a chain link to the solved end or start of
/// the same phone's previous or next walk (`crate::stages::chain`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlaceTie {
    /// Index of the walk's node that is held.
    pub node: usize,
    /// The place it is held near, [x, y] m in the map's frame.
    pub position: [f64; 2],
    /// The tie's position standard deviation, m.
    pub sigma: f64,
}

impl PlaceTie {
    /// Its log-likelihood with the node at `p`.
    fn score(&self, p: &Pose2) -> f64 {
        -((p.x - self.position[0]).powi(2) + (p.y - self.position[1]).powi(2))
            / (2.0 * self.sigma * self.sigma)
    }
}

/// Below this margin (a likelihood ratio of e^5, about 150) a placement is called unsure: on ILC's floors
/// the leave-one-out walks under it were far more often 10 m or more off than the rest.
pub const UNSURE_MARGIN: f64 = 5.0;

/// Places `track` (its fingerprints `fps`, one per node) on `map`: the whole walk is fitted rigidly
/// ([`fit_walk`]), then each node gets a position prior at the kernel-weighted mean of its matches
/// around its fitted place (Cauchy-robust), the compass a heading prior, the PDR joins the nodes, and
/// the small pose graph, started from the fit, is solved.
pub fn localize(
    track: &Track,
    fps: &[Fingerprint],
    map: &RadioMap,
    opts: &LocalizeConfig,
) -> Result<Localized> {
    localize_tied(track, fps, map, &[], opts)
}

/// [`localize`] with some nodes also held near known places (`ties`): in the fit and, as priors without
/// a robust loss, in the pose graph.
pub fn localize_tied(
    track: &Track,
    fps: &[Fingerprint],
    map: &RadioMap,
    ties: &[PlaceTie],
    opts: &LocalizeConfig,
) -> Result<Localized> {
    // Each node's similarities to the whole map, once: its matches are the best of them, and the
    // similarity field smooths them all.
    let sims: Vec<Vec<(f64, usize)>> = fps.iter().map(|f| map.similarities(f)).collect();
    let matches: Matches = sims
        .iter()
        .map(|all| {
            let mut m = RadioMap::best_of(all, opts.matches, opts.similarity_threshold);
            m.retain(|&(s, _)| s > 0.0);
            m
        })
        .collect();
    let field = (opts.field_weight > 0.0)
        .then(|| SimilarityField::new(map, &sims, opts.similarity_power, opts.field_sigma));
    let Some(fit) = fit_walk(track, &matches, map, field.as_ref(), ties, opts) else {
        let shared = fps.iter().flat_map(|f| &f.ids).any(|&id| map.hears(id));
        return Err(Error::Invalid(format!(
            "{}: no fingerprint of the walk matches the map (similarity > {}){}",
            track.user,
            opts.similarity_threshold.max(0.0),
            if shared {
                ""
            } else {
                ": the walk hears none of the map's access points (is the map of this floor?)"
            }
        )));
    };
    let placed: Vec<Pose2> = track.nodes.iter().map(|n| fit.apply(&n.pose)).collect();
    let info =
        Information::from_variances([opts.fix_variance, opts.fix_variance, opts.heading_variance])
            .map_err(|e| Error::Invalid(format!("localisation prior: {e}")))?;
    let mut robust = RobustPolicy::none();
    robust.set_group(
        EdgeGroup::Prior.name(),
        Some(RobustLoss::Cauchy(opts.prior_loss)),
    );
    let options = SolverOptions {
        robust,
        ..Default::default()
    };
    // Expectation-maximisation: each node's prior is the mean of its matches near where the walk is now,
    // the graph moves the walk, and the priors are taken again, so a long walk whose PDR bends away from
    // its rigid fit is followed rather than cut off.
    let (mut poses, mut matched) = (placed, 0);
    for _ in 0..opts.rounds.max(1) {
        let fixes = local_fixes(&poses, &matches, map, opts);
        matched = fixes.iter().flatten().count();
        if matched == 0 && ties.is_empty() {
            break;
        }
        let g = walk_graph(track, &poses, &fixes, ties, info)?;
        let next = optimizers::solve(&g, &RustBackend, &options)?.poses;
        let moved = poses
            .iter()
            .zip(&next)
            .map(|(a, b)| (a.x - b.x).hypot(a.y - b.y))
            .fold(0.0, f64::max);
        poses = next;
        if moved < 0.05 {
            break;
        }
    }
    Ok(Localized {
        poses,
        matched,
        fit,
    })
}

/// A walk with no waypoint placed on the map of a run's anchored walks (`start.unanchored`): user `user`
/// of the dataset, its track (dead-reckoned from the origin) and where it was placed.
#[derive(Clone, Debug)]
pub struct LocalizedWalk {
    /// Index of the user in the dataset.
    pub user: usize,
    /// Its track, dead-reckoned from the origin.
    pub track: Track,
    /// Where it was placed on the map.
    pub placed: Localized,
    /// Its nodes held by chain links to the anchored walks ([`PlaceTie`]).
    pub ties: usize,
}

/// User `log`'s track for localisation: the run's motion settings, started at the origin whatever the
/// start protocol (the walk's own start is what localisation finds), its compass as measured (the fit's
/// rotation search takes its bias; snapping it to the map's building axes measured no better,
/// `docs/MOTION.md`). `None` for a walk without two scans with motion.
pub fn walk_track(log: &UserLog, cfg: &Config) -> Result<Option<Track>> {
    let track = crate::stages::motion::walk_track(log, &cfg.motion, false, None)?;
    Ok((track.nodes.len() >= 2).then_some(track))
}

/// Localises user `u` (`log`) on `map` with the run's motion and `[localize]` settings; `None` for a walk
/// without two scans with motion.
pub fn localize_user(
    u: usize,
    log: &UserLog,
    map: &RadioMap,
    cfg: &Config,
) -> Result<Option<LocalizedWalk>> {
    match walk_track(log, cfg)? {
        Some(track) => localize_track(u, log, track, map, &[], cfg).map(Some),
        None => Ok(None),
    }
}

/// Localises user `u`'s `track` (from [`walk_track`]) on `map`, some of its nodes held near known
/// places by `ties`.
pub fn localize_track(
    u: usize,
    log: &UserLog,
    track: Track,
    map: &RadioMap,
    ties: &[PlaceTie],
    cfg: &Config,
) -> Result<LocalizedWalk> {
    let fps: Vec<Fingerprint> = track
        .nodes
        .iter()
        .map(|n| Fingerprint::from_scan(&log.scans[n.scan], &cfg.fingerprint))
        .collect();
    let placed = localize_tied(&track, &fps, map, ties, &cfg.localize)?;
    Ok(LocalizedWalk {
        user: u,
        track,
        placed,
        ties: ties.len(),
    })
}

/// Per node at `poses`, the kernel-weighted mean of its matches, when they support it more than the
/// fit's floor (matches all elsewhere give no prior).
fn local_fixes(
    poses: &[Pose2],
    matches: &Matches,
    map: &RadioMap,
    opts: &LocalizeConfig,
) -> Vec<Option<[f64; 2]>> {
    let kernel = opts.kernel();
    poses
        .iter()
        .zip(matches)
        .map(|(q, m)| {
            let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
            for &(s, j) in m {
                let p = map.position(j);
                // The plain kernel: with the map's uncertainty here too (not only in the fit), the
                // leave-one-out medians on ILC moved by -0.04 to +0.10 m, worse on three of four maps.
                let w = kernel.weight(s, (p[0] - q.x).powi(2) + (p[1] - q.y).powi(2));
                sx += w * p[0];
                sy += w * p[1];
                sw += w;
            }
            (sw > SUPPORT_FLOOR).then(|| [sx / sw, sy / sw])
        })
        .collect()
}

/// The walk's pose graph: its PDR edges, a prior at each fix (with the compass heading) and at each tie,
/// started at `poses`.
fn walk_graph(
    track: &Track,
    poses: &[Pose2],
    fixes: &[Option<[f64; 2]>],
    ties: &[PlaceTie],
    info: Information,
) -> Result<PoseGraph> {
    let mut g = PoseGraph::new();
    for (k, p) in poses.iter().enumerate() {
        g.add_vertex(k as u64, *p)
            .map_err(|e| Error::Invalid(format!("{}: {e}", track.user)))?;
    }
    for e in &track.edges {
        EdgeGroup::Odometry
            .add(
                &mut g,
                Some(e.from as u64),
                (e.from + 1) as u64,
                e.measurement,
                e.information,
            )
            .map_err(|e| Error::Invalid(format!("{}: {e}", track.user)))?;
    }
    for (k, (n, f)) in track.nodes.iter().zip(fixes).enumerate() {
        let Some(p) = f else { continue };
        // The compass stays the heading measurement: the fit's rotation is a coarse search.
        EdgeGroup::Prior
            .add(
                &mut g,
                None,
                k as u64,
                Pose2::new(p[0], p[1], n.pose.theta),
                info,
            )
            .map_err(|e| Error::Invalid(format!("{}: {e}", track.user)))?;
    }
    // A tie's heading is free (a chain link's is), and it takes no robust loss: it comes from the clock.
    for t in ties {
        let info = Information::from_variances([t.sigma * t.sigma, t.sigma * t.sigma, 1e6])
            .map_err(|e| Error::Invalid(format!("{}: chain tie: {e}", track.user)))?;
        EdgeGroup::ChainTie
            .add(
                &mut g,
                None,
                t.node as u64,
                Pose2::new(t.position[0], t.position[1], 0.0),
                info,
            )
            .map_err(|e| Error::Invalid(format!("{}: {e}", track.user)))?;
    }
    Ok(g)
}

/// Errors at every ground-truth sample within the track's time span, `poses` (one per node) interpolated
/// at it, in the ground truth's frame (the evaluation of [`crate::stages::evaluate::accuracy`], unaligned).
pub fn errors_at_ground_truth(track: &Track, poses: &[Pose2], log: &UserLog) -> Vec<f64> {
    crate::stages::evaluate::accuracy(
        std::slice::from_ref(track),
        &[poses.to_vec()],
        &[log],
        false,
    )
    .map(|a| a.errors.iter().map(|e| e.1).collect())
    .unwrap_or_default()
}

#[cfg(test)]
pub(crate) mod tests;
