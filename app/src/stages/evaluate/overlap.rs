//! How the walks overlap in truth: the bound on how many walks one frame can hold (evaluation only).
use super::ground_truth_at;
use crate::dataset::UserLog;
use crate::stages::motion::Track;
use serde::Serialize;

/// Two walks overlap where this many of one's nodes lie within [`RADIUS`] of the other's: the
/// placement's defaults (`placement.min_inliers`, `consensus_radius`), fixed, so that runs with other
/// settings are scored against the same group.
pub const MIN_NODES: usize = 3;
/// See [`MIN_NODES`], m.
pub const RADIUS: f64 = 3.0;

/// How the walks overlap according to the ground truth (evaluation only, never used for estimation): two
/// walks overlap where at least `min_nodes` of one's nodes come within `radius` of the other's; the groups
/// are the connected sets of overlapping walks. A placement from WiFi links walks through places they share,
/// so the largest group bounds how many walks one frame can hold at that precision.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Overlap {
    /// A node counts as near another walk when its truth position lies within this of one of that
    /// walk's, m.
    pub radius: f64,
    /// How many of one walk's nodes must be near the other walk for the two to overlap.
    pub min_nodes: usize,
    /// Walks with ground truth at two nodes or more, each user once (a log split into two walks is one
    /// walker, as the accuracy counts them).
    pub walks: usize,
    /// Group sizes in users, largest first.
    pub groups: Vec<usize>,
    /// The users of the largest group, by name (not written: [`PlacementScore`] counts them).
    #[serde(skip)]
    pub largest_walks: Vec<String>,
}

/// Under unknown starts, with ground truth: how much of the crowd one frame holds, and how well
/// (`report.json`'s `placement_score`). Errors are the estimate's after the one rigid alignment of all
/// walks placed in the graph together (`accuracy.estimate`), and those of the walks localised on their
/// map after the same alignment.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct PlacementScore {
    /// The ground truth's largest overlap group: how many walks it holds.
    pub group: usize,
    /// How many of them were placed.
    pub group_placed: usize,
    /// Walks placed that have ground truth.
    pub placed: usize,
    /// The placed walks' median error at their ground-truth samples, m.
    pub median: f64,
    /// Their 90th percentile, m.
    pub p90: f64,
    /// Share of the placed walks whose own median error is over 10 m.
    pub beyond_10m: f64,
}

impl PlacementScore {
    /// The score of placing `placed` (the walks placed, by name) with the `accuracy` the graph's
    /// estimate reached and the `beside` errors of each walk localised on its map, against the ground
    /// truth's `overlap`.
    pub fn of(
        overlap: &Overlap,
        placed: &[String],
        accuracy: &super::Accuracy,
        beside: &[Vec<f64>],
    ) -> PlacementScore {
        let group_placed = (overlap.largest_walks.iter())
            .filter(|w| placed.contains(w))
            .count();
        let mut medians: Vec<f64> = (accuracy.per_user.iter())
            .filter(|u| u.estimate.count > 0)
            .map(|u| u.estimate.median)
            .collect();
        let (mut errors, mut all) = (Vec::new(), accuracy.estimate);
        for e in beside.iter().filter(|e| !e.is_empty()) {
            medians.push(super::ErrorStats::from_errors(e).median);
            errors.extend_from_slice(e);
        }
        if !errors.is_empty() {
            errors.extend(accuracy.errors.iter().map(|e| e.1));
            all = super::ErrorStats::from_errors(&errors);
        }
        let beyond = medians.iter().filter(|&&m| m > 10.0).count();
        PlacementScore {
            group: overlap.largest(),
            group_placed,
            placed: medians.len(),
            median: all.median,
            p90: all.p90,
            beyond_10m: beyond as f64 / medians.len().max(1) as f64,
        }
    }
}

impl Overlap {
    /// The size of the largest group (0 when there is none).
    pub fn largest(&self) -> usize {
        self.groups.first().copied().unwrap_or(0)
    }
}

/// The ground-truth overlap groups of `tracks` (`logs[k]` is `tracks[k]`'s log); `None` when fewer than two
/// walks have ground truth.
pub fn overlap_groups(
    tracks: &[Track],
    logs: &[&UserLog],
    radius: f64,
    min_nodes: usize,
) -> Option<Overlap> {
    use kiddo::{ImmutableKdTree, SquaredEuclidean};
    let mut points = Vec::new();
    let mut owner = Vec::new();
    let mut with_truth = Vec::new();
    for (k, (tr, log)) in tracks.iter().zip(logs).enumerate() {
        let at: Vec<[f64; 2]> = tr
            .nodes
            .iter()
            .filter_map(|n| ground_truth_at(&log.ground_truth, n.t))
            .collect();
        if at.len() >= 2 {
            with_truth.push(k);
            owner.extend(std::iter::repeat_n(k, at.len()));
            points.extend(at);
        }
    }
    if with_truth.len() < 2 {
        return None;
    }
    let tree: ImmutableKdTree<f64, 2> = ImmutableKdTree::new_from_slice(&points);
    // Per ordered pair of walks, the nodes of the first near the second.
    let mut near: std::collections::BTreeMap<(usize, usize), usize> = Default::default();
    for (i, p) in points.iter().enumerate() {
        let mut others: Vec<usize> = tree
            .within_unsorted::<SquaredEuclidean>(p, radius * radius)
            .iter()
            .map(|nb| owner[nb.item as usize])
            .filter(|&w| w != owner[i])
            .collect();
        others.sort_unstable();
        others.dedup();
        for w in others {
            *near.entry((owner[i], w)).or_default() += 1;
        }
    }
    let mut root: Vec<usize> = (0..tracks.len()).collect();
    fn find(root: &mut [usize], mut x: usize) -> usize {
        while root[x] != x {
            root[x] = root[root[x]];
            x = root[x];
        }
        x
    }
    for (&(a, b), &count) in &near {
        if count >= min_nodes {
            let (ra, rb) = (find(&mut root, a), find(&mut root, b));
            root[ra.max(rb)] = ra.min(rb);
        }
    }
    // Sizes in users, each once: a user's log split into two walks is one walker.
    let mut users: Vec<std::collections::BTreeSet<&str>> = vec![Default::default(); tracks.len()];
    for &k in &with_truth {
        let r = find(&mut root, k);
        users[r].insert(tracks[k].user.as_str());
    }
    let size: Vec<usize> = users.iter().map(|u| u.len()).collect();
    // The largest group's root: ties by the lowest root, so the group named repeats.
    let biggest = (0..tracks.len())
        .filter(|&r| size[r] > 0)
        .max_by_key(|&r| (size[r], std::cmp::Reverse(r)));
    let largest_walks = biggest.map_or(Vec::new(), |b| {
        users[b].iter().map(|u| u.to_string()).collect()
    });
    let walkers: std::collections::BTreeSet<&str> = with_truth
        .iter()
        .map(|&k| tracks[k].user.as_str())
        .collect();
    let mut groups: Vec<usize> = size.into_iter().filter(|&s| s > 0).collect();
    groups.sort_unstable_by(|a, b| b.cmp(a));
    Some(Overlap {
        radius,
        min_nodes,
        walks: walkers.len(),
        groups,
        largest_walks,
    })
}
