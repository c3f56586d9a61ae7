//! Frame alignment under the common start (beyond the paper): each Tango-style track is turned about
//! its first node so that its WiFi matches agree with the other tracks'.
//!
//! A VIO session (Tango's start-of-service frame, ARCore) starts in a yaw of its own, while the paper's
//! loop gates compare odometric positions and headings across users as if every frame faced the same
//! way. From a common start, a rotation about the start keeps each node's distance from the start, so a
//! match between node `a` of one track and node `b` of another (both relative to their starts, of
//! similar length) says their yaws differ by `arg(b) - arg(a)`. Per pair of tracks the matches vote
//! (a kernel density over the circle, each vote as sharp as its distance from the start allows); pairs
//! supported by enough distinct nodes join the tracks, and the yaws are grown from a reference over
//! the best-supported pairs, then averaged over every supported pair. Step-counter tracks share the
//! compass's north and stay fixed; without one, the first track that can be aligned is the reference.
use crate::config::FramesConfig;
use crate::stages::fingerprints::Fingerprint;
use crate::stages::loops::nearest_of_other_tracks;
use crate::stages::motion::Track;
use rayon::prelude::*;
use rfslam_graph::variables::{weighted_circular_mean, wrap_angle, Pose2};
use serde::Serialize;
use std::collections::BTreeMap;

/// A match's position error along its distance from the start, m: sets how sharp its vote is.
const POSITION_SD: f64 = 3.0;
/// The vote's angular standard deviation is kept within these, rad.
const SD_RANGE: (f64, f64) = (0.02, 0.5);
/// Distances from the start may differ by this plus a tenth (odometry drift), m.
const RADIUS_SLACK: f64 = 3.0;
/// The circle is searched on this many bins (0.5 degrees).
const BINS: usize = 720;
/// Rounds of averaging every track's yaw over all its supported pairs.
const ROUNDS: usize = 5;
/// A vote weighs its similarity to this power, as the localisation's and the refit's kernels do
/// (`refit.similarity_power`): the near-identical fingerprints count, the merely alike hardly.
const SIMILARITY_POWER: i32 = 8;

/// One pair of tracks' agreed yaw difference.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct PairYaw {
    /// The lower-index track of the pair.
    pub a: usize,
    /// The higher-index track of the pair.
    pub b: usize,
    /// `yaw_a - yaw_b`, rad.
    pub difference: f64,
    /// Distinct nodes agreeing (the fewer of the two tracks').
    pub support: usize,
    /// Votes (matches) within two standard deviations of the agreed difference.
    pub inliers: usize,
}

/// What the alignment did: per track the yaw its frame was turned by (`None`: left as it was).
#[derive(Clone, Debug, Default, Serialize, serde::Deserialize)]
pub struct FrameAlignment {
    /// The yaw each track's frame was turned by about its first node, rad (`None`: left as it was).
    pub yaws: Vec<Option<f64>>,
    /// The track whose frame the others were turned into (none when step-counter tracks hold north).
    pub reference: Option<usize>,
    /// The supported pairs of tracks the yaws were synchronised from.
    pub pairs: Vec<PairYaw>,
    /// Matches that voted.
    pub votes: usize,
}

impl FrameAlignment {
    /// Number of tracks whose frame was turned.
    pub fn aligned(&self) -> usize {
        self.yaws.iter().filter(|y| y.is_some()).count()
    }
}

struct Vote {
    difference: f64,
    sd: f64,
    weight: f64,
    node_a: usize,
    node_b: usize,
}

/// Estimates the yaw of every track marked `movable` (the others are fixed at 0).
pub fn align(
    tracks: &[Track],
    fingerprints: &[Vec<Fingerprint>],
    movable: &[bool],
    cfg: &FramesConfig,
) -> FrameAlignment {
    let n = tracks.len();
    let near = nearest_of_other_tracks(tracks, fingerprints, cfg.min_similarity, cfg.matches);
    let rel = |t: usize, k: usize| {
        let (p, o) = (&tracks[t].nodes[k].pose, &tracks[t].nodes[0].pose);
        (p.x - o.x, p.y - o.y)
    };
    let mut votes: BTreeMap<(usize, usize), Vec<Vote>> = BTreeMap::new();
    let mut n_votes = 0;
    for (u, track) in near.iter().enumerate() {
        for (i, matches) in track.iter().enumerate() {
            for &(s, r) in matches {
                if !movable[u] && !movable[r.track] {
                    continue;
                }
                // Votes of either direction go to the pair (lower track, higher track); a match each
                // node finds from its own side votes twice, as mutual matches are the surer ones.
                let ((ta, na), (tb, nb)) = if u < r.track {
                    ((u, i), (r.track, r.node))
                } else {
                    ((r.track, r.node), (u, i))
                };
                let (a, b) = (rel(ta, na), rel(tb, nb));
                let (ra, rb) = (a.0.hypot(a.1), b.0.hypot(b.1));
                if ra.min(rb) < cfg.min_distance
                    || (ra - rb).abs() > RADIUS_SLACK + 0.1 * ra.max(rb)
                {
                    continue;
                }
                let sd = (POSITION_SD / ra.min(rb)).clamp(SD_RANGE.0, SD_RANGE.1);
                votes.entry((ta, tb)).or_default().push(Vote {
                    difference: wrap_angle(b.1.atan2(b.0) - a.1.atan2(a.0)),
                    sd,
                    weight: s.powi(SIMILARITY_POWER),
                    node_a: na,
                    node_b: nb,
                });
                n_votes += 1;
            }
        }
    }
    let votes: Vec<((usize, usize), Vec<Vote>)> = votes.into_iter().collect();
    let pairs: Vec<PairYaw> = votes
        .par_iter()
        .filter_map(|((a, b), v)| pair_yaw(*a, *b, v))
        .filter(|p| p.support >= cfg.min_support)
        .collect();
    let (yaws, reference) = synchronise(n, movable, &pairs);
    FrameAlignment {
        yaws: (0..n).map(|t| yaws[t].filter(|_| movable[t])).collect(),
        reference,
        pairs,
        votes: n_votes,
    }
}

/// Aligns the `movable` tracks (`align`) and turns each aligned one about its first node; also says
/// when there was nothing to align or a track could not be.
pub fn turn_tracks(
    tracks: &mut [Track],
    fingerprints: &[Vec<Fingerprint>],
    movable: &[bool],
    cfg: &FramesConfig,
) -> (FrameAlignment, Option<String>) {
    let a = align(tracks, fingerprints, movable, cfg);
    for (tr, yaw) in tracks.iter_mut().zip(&a.yaws) {
        if let Some(y) = yaw {
            rotate_about_start(tr, *y);
        }
    }
    let left: Vec<&str> = tracks
        .iter()
        .zip(movable)
        .zip(&a.yaws)
        .filter(|((_, &m), y)| m && y.is_none())
        .map(|((t, _), _)| t.user.as_str())
        .collect();
    let n_movable = movable.iter().filter(|&&m| m).count();
    let why = if n_movable == 0 {
        Some("frames.enabled: no Tango-style track to align (step-counter tracks share the compass's north)".into())
    } else if tracks.len() < 2 {
        Some("frames.enabled: a single track has no other frame to be turned into".into())
    } else if !left.is_empty() {
        Some(format!(
            "frames: {} of {n_movable} Tango-style tracks share too few agreeing WiFi matches with the others to be aligned and keep their own frame: {}",
            left.len(),
            left.join(" ")
        ))
    } else {
        None
    };
    (a, why)
}

/// The mode of a pair's votes on the circle, refined by the circular mean of the votes near it.
fn pair_yaw(a: usize, b: usize, votes: &[Vote]) -> Option<PairYaw> {
    let step = 2.0 * std::f64::consts::PI / BINS as f64;
    let density = |x: f64| -> f64 {
        votes
            .iter()
            .map(|v| {
                let d = wrap_angle(x - v.difference) / v.sd;
                v.weight * (-0.5 * d * d).exp()
            })
            .sum()
    };
    let mode = (0..BINS)
        .map(|k| -std::f64::consts::PI + k as f64 * step)
        .map(|x| (density(x), x))
        .max_by(|p, q| p.0.total_cmp(&q.0))?
        .1;
    let near: Vec<&Vote> = votes
        .iter()
        .filter(|v| wrap_angle(v.difference - mode).abs() <= 2.0 * v.sd)
        .collect();
    let difference = weighted_circular_mean(
        near.iter()
            .map(|v| (v.difference, v.weight / (v.sd * v.sd))),
    )?;
    let distinct = |f: fn(&Vote) -> usize| {
        let mut k: Vec<usize> = near.iter().map(|v| f(v)).collect();
        k.sort_unstable();
        k.dedup();
        k.len()
    };
    Some(PairYaw {
        a,
        b,
        difference,
        support: distinct(|v| v.node_a).min(distinct(|v| v.node_b)),
        inliers: near.len(),
    })
}

/// Yaws from pairwise differences: the fixed tracks (or the first track with a supported pair) at 0,
/// grown over the best-supported pairs, then each movable yaw averaged over all its supported pairs.
fn synchronise(n: usize, movable: &[bool], pairs: &[PairYaw]) -> (Vec<Option<f64>>, Option<usize>) {
    let mut yaw: Vec<Option<f64>> = (0..n).map(|t| (!movable[t]).then_some(0.0)).collect();
    let mut reference = None;
    if yaw.iter().all(|y| y.is_none()) {
        reference = (0..n).find(|&t| pairs.iter().any(|p| p.a == t || p.b == t));
        if let Some(r) = reference {
            yaw[r] = Some(0.0);
        }
    }
    // The estimate of `t`'s yaw that pair `p` gives, given the other track's yaw.
    let via = |p: &PairYaw, t: usize, yaw: &[Option<f64>]| -> Option<f64> {
        if p.a == t {
            yaw[p.b].map(|y| y + p.difference)
        } else if p.b == t {
            yaw[p.a].map(|y| y - p.difference)
        } else {
            None
        }
    };
    loop {
        let next = (0..n)
            .filter(|&t| yaw[t].is_none())
            .map(|t| {
                let s: usize = pairs
                    .iter()
                    .filter(|p| via(p, t, &yaw).is_some())
                    .map(|p| p.support)
                    .sum();
                (s, t)
            })
            .filter(|&(s, _)| s > 0)
            // Most support first; ties by the lower index.
            .max_by(|x, y| x.0.cmp(&y.0).then(y.1.cmp(&x.1)));
        let Some((_, t)) = next else { break };
        let estimates: Vec<(f64, f64)> = pairs
            .iter()
            .filter_map(|p| via(p, t, &yaw).map(|y| (y, p.support as f64)))
            .collect();
        // Estimates that cancel out exactly (never seen) fall back on the best-supported one, so the
        // track is placed and the growth ends.
        yaw[t] = weighted_circular_mean(estimates.iter().copied()).or_else(|| {
            estimates
                .iter()
                .max_by(|x, y| x.1.total_cmp(&y.1))
                .map(|e| e.0)
        });
    }
    for _ in 0..ROUNDS {
        for t in 0..n {
            if !movable[t] || Some(t) == reference || yaw[t].is_none() {
                continue;
            }
            yaw[t] = weighted_circular_mean(
                pairs
                    .iter()
                    .filter_map(|p| via(p, t, &yaw).map(|y| (y, p.support as f64))),
            )
            .map(wrap_angle)
            .or(yaw[t]);
        }
    }
    (yaw, reference)
}

/// Turns a track's frame by `yaw` about its first node (positions and headings, nodes and dense poses).
pub fn rotate_about_start(track: &mut Track, yaw: f64) {
    let Some(o) = track.nodes.first().map(|n| n.pose) else {
        return;
    };
    let (s, c) = yaw.sin_cos();
    let turn = |p: &Pose2| {
        let (x, y) = (p.x - o.x, p.y - o.y);
        Pose2::new(
            o.x + c * x - s * y,
            o.y + s * x + c * y,
            wrap_angle(p.theta + yaw),
        )
    };
    for n in &mut track.nodes {
        n.pose = turn(&n.pose);
    }
    for d in &mut track.dense {
        d.1 = turn(&d.1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(a: usize, b: usize, difference: f64, support: usize) -> PairYaw {
        PairYaw {
            a,
            b,
            difference,
            support,
            inliers: support,
        }
    }

    #[test]
    fn yaws_are_grown_from_the_reference_and_averaged() {
        // True yaws 0, 1.0, -2.0, 3.0; one pair's difference off by 0.1 with little support.
        let truth = [0.0, 1.0, -2.0, 3.0];
        let d = |a: usize, b: usize| wrap_angle(truth[a] - truth[b]);
        let pairs = vec![
            pair(0, 1, d(0, 1), 40),
            pair(1, 2, d(1, 2), 30),
            pair(0, 2, d(0, 2) + 0.1, 5),
            pair(2, 3, d(2, 3), 20),
        ];
        let (yaw, reference) = synchronise(5, &[true; 5], &pairs);
        assert_eq!(reference, Some(0));
        // The weak pair pulls track 2 by about its share of the support (0.1 x 5 / 35), no more.
        for (t, want) in truth.iter().enumerate() {
            let e = wrap_angle(yaw[t].unwrap() - want);
            assert!(e.abs() < 0.025, "track {t}: {e}");
        }
        assert_eq!(yaw[4], None, "a track with no pair is not aligned");
        // A fixed (compass) track holds north: no reference, and the others follow it.
        let (yaw, reference) = synchronise(4, &[true, false, true, true], &pairs);
        assert_eq!(reference, None);
        assert_eq!(yaw[1], Some(0.0));
        assert!(wrap_angle(yaw[0].unwrap() - (truth[0] - truth[1])).abs() < 0.02);
    }

    #[test]
    fn a_pair_votes_for_its_mode_not_its_mean() {
        // 12 votes at 0.8 rad (sd 0.1), 5 outliers spread elsewhere.
        let mut votes: Vec<Vote> = (0..12)
            .map(|k| Vote {
                difference: 0.8 + 0.01 * (k as f64 - 5.5),
                sd: 0.1,
                weight: 1.0,
                node_a: k,
                node_b: k / 2,
            })
            .collect();
        for (k, x) in [-2.5, -1.0, 2.0, 3.0, -0.3].into_iter().enumerate() {
            votes.push(Vote {
                difference: x,
                sd: 0.1,
                weight: 1.0,
                node_a: 100 + k,
                node_b: 100 + k,
            });
        }
        let p = pair_yaw(0, 1, &votes).unwrap();
        assert!((p.difference - 0.8).abs() < 1e-3, "{p:?}");
        assert_eq!(p.inliers, 12);
        assert_eq!(p.support, 6, "distinct nodes of the sparser side");
    }

    #[test]
    fn rotation_is_about_the_first_node() {
        let mut t = Track::default();
        for (k, (x, y)) in [(5.0, 5.0), (6.0, 5.0), (6.0, 7.0)].into_iter().enumerate() {
            t.nodes.push(crate::stages::motion::Node {
                t: k as f64,
                scan: k,
                pose: Pose2::new(x, y, 0.0),
                distance: k as f64,
            });
        }
        rotate_about_start(&mut t, std::f64::consts::FRAC_PI_2);
        let p: Vec<(f64, f64, f64)> = t
            .nodes
            .iter()
            .map(|n| (n.pose.x, n.pose.y, n.pose.theta))
            .collect();
        let want = [(5.0, 5.0), (5.0, 6.0), (3.0, 6.0)];
        for (q, w) in p.iter().zip(want) {
            assert!(
                (q.0 - w.0).abs() < 1e-12 && (q.1 - w.1).abs() < 1e-12,
                "{p:?}"
            );
            assert!((q.2 - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        }
    }
}
