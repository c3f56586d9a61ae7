//! Seeded starts (beyond the paper): which walks seed the map, and what the growth reports. The rounds
//! themselves run the whole anchored pipeline, so they live in `crate::pipeline` (its `seeded` glue).
use crate::config::{PlacementConfig, StartConfig};
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::stages::evaluate::ErrorStats;
use crate::stages::localize::LocalizedWalk;
use serde::{Deserialize, Serialize};

/// A walk the seeded protocol placed onto the map.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlacedWalk {
    /// The walk.
    pub user: String,
    /// The round that placed it (1: on the seeds' map).
    pub round: usize,
    /// Its localisation's margin then (the log-likelihood over the best fit 6 m or more away); null
    /// when no place that far fits at all.
    pub margin: Option<f64>,
}

/// A walk a start protocol did not place (seeded, or unknown starts' placement), and why.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UnplacedWalk {
    /// The walk.
    pub user: String,
    /// Why.
    pub reason: String,
}

/// What the seeded protocol did (`report.json`'s `seeded`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeededReport {
    /// The walks anchored at their first waypoint.
    pub seeds: Vec<String>,
    /// The walks placed onto the map, most confident first within a round.
    pub placed: Vec<PlacedWalk>,
    /// The walks not placed, with the reason; those with a track are still localised on the last map
    /// (`localized`), unsure.
    pub unplaced: Vec<UnplacedWalk>,
    /// Rounds of placing and solving run.
    pub rounds: usize,
    /// With ground truth: the placed walks' position errors at every ground-truth sample (no
    /// alignment: the seeds' frame is the floor's).
    pub placed_errors: Option<ErrorStats>,
    /// With ground truth: the share of placed walks whose median error is over 10 m; null with none.
    pub placed_beyond_10m: Option<f64>,
}

/// The seed walks: `start.seed_walks` by name, else a `start.seed_fraction` of the walks with a
/// waypoint (at least one), drawn with `start.seed_draw`.
pub fn seeds(ds: &Dataset, s: &StartConfig) -> Result<Vec<usize>> {
    let with_waypoint: Vec<usize> = (0..ds.users.len())
        .filter(|&u| !ds.users[u].ground_truth.is_empty())
        .collect();
    if !s.seed_walks.is_empty() {
        return (s.seed_walks.iter())
            .map(|name| {
                let u = ds.users.iter().position(|u| &u.name == name);
                u.filter(|&u| !ds.users[u].ground_truth.is_empty())
                    .ok_or_else(|| {
                        Error::Options(format!(
                            "start.seed_walks: {name:?} is not a walk of {} with a waypoint",
                            ds.source.display()
                        ))
                    })
            })
            .collect();
    }
    if with_waypoint.is_empty() {
        return Err(Error::Invalid(format!(
            "{}: start.protocol = \"seeded\", but no walk has a waypoint to anchor it at",
            ds.source.display()
        )));
    }
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(s.seed_draw);
    let mut keyed: Vec<(u64, usize)> = (with_waypoint.iter())
        .map(|&u| (rng.random::<u64>(), u))
        .collect();
    keyed.sort_unstable();
    let k = ((s.seed_fraction * with_waypoint.len() as f64).round() as usize).max(1);
    let mut chosen: Vec<usize> = keyed.into_iter().take(k).map(|(_, u)| u).collect();
    chosen.sort_unstable();
    Ok(chosen)
}

/// How sure a localised walk must be to join the map: its least margin and share of nodes matched,
/// with the keys that set them.
#[derive(Clone, Copy, Debug)]
pub struct Confidence {
    /// The least margin (the log-likelihood over the best fit 6 m or more away).
    pub margin: f64,
    /// The key `margin` comes from, for the reasons.
    pub margin_key: &'static str,
    /// The least share of the walk's nodes matched near where it fits best.
    pub matched: f64,
    /// The key `matched` comes from.
    pub matched_key: &'static str,
}

impl Confidence {
    /// Seeded starts' growth: `start.grow_margin`, `start.grow_matched`.
    pub fn seeded(s: &StartConfig) -> Confidence {
        Confidence {
            margin: s.grow_margin,
            margin_key: "start.grow_margin",
            matched: s.grow_matched,
            matched_key: "start.grow_matched",
        }
    }

    /// Unknown starts' walks localised on the placed walks' map: `placement.localize_margin`,
    /// `placement.localize_matched`.
    pub fn unknown(p: &PlacementConfig) -> Confidence {
        Confidence {
            margin: p.localize_margin,
            margin_key: "placement.localize_margin",
            matched: p.localize_matched,
            matched_key: "placement.localize_matched",
        }
    }
}

/// Why a walk localised on the map is not confident enough to join it (`None`: it is): its margin
/// or its share of nodes matched under `c`'s, or with a floor plan too few of its nodes in the
/// walkable area (`inside`, the share; `start.grow_inside`).
pub fn not_confident(
    w: &LocalizedWalk,
    c: Confidence,
    s: &StartConfig,
    inside: Option<f64>,
) -> Option<String> {
    let (margin, nodes) = (w.placed.fit.margin, w.placed.poses.len());
    if margin < c.margin {
        return Some(format!(
            "its best place has margin {margin:.1}, under {} ({}): a place 6 m or more away fits almost as well",
            c.margin_key, c.margin
        ));
    }
    if (w.placed.matched as f64) < c.matched * nodes as f64 {
        return Some(format!(
            "{} of its {nodes} nodes matched the map where it fits best, under {} ({}): it is mostly off the map so far",
            w.placed.matched, c.matched_key, c.matched
        ));
    }
    match inside {
        Some(share) if share < s.grow_inside => Some(format!(
            "{:.0} % of its nodes lie in the floor plan's walkable area, under start.grow_inside ({}): it would cross walls",
            100.0 * share,
            s.grow_inside
        )),
        _ => None,
    }
}
