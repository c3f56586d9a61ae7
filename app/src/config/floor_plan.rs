//! The floor plan section (beyond the paper; optional, off by default): where the plan is, what of it
//! is walkable, and the map matching that feeds it into the graph.
use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

/// The most particles per walk the map matching takes (the default is 1000).
const PARTICLES_MAX: usize = 100_000;
/// The most rounds of matching, or of the distance residual, and solving.
const ROUNDS_MAX: usize = 20;

/// How the plan enters the graph (docs/FLOOR_PLAN.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PlanMethod {
    /// Map matching: a particle filter per walk, its matched positions as priors.
    Match,
    /// The distance to the walkable area as a residual on every node.
    Distance,
    /// The matching, then the distance residual.
    Both,
}

impl PlanMethod {
    /// Whether the walks are map-matched.
    pub fn matches(self) -> bool {
        self != PlanMethod::Distance
    }

    /// Whether the distance residual is in the graph.
    pub fn distance(self) -> bool {
        self != PlanMethod::Match
    }
}

/// The floor plan as an input (`crate::stages::floor_plan`): off unless `path` is set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(deny_unknown_fields, default)]
pub struct FloorPlanConfig {
    /// The floor plan: a GeoJSON file (ILC's lon/lat `geojson_map.json`, or one in metres in the walks'
    /// frame with "units": "m"), or "auto" for an ILC floor's own geojson_map.json; unset, no plan is
    /// used and the run is map-free (see docs/FLOOR_PLAN.md).
    pub path: Option<String>,
    /// Plan: rooms with these names (case-insensitive) are walkable, not cut from the area; a
    /// feature's own "walkable": true|false overrides (default: ILC's escalators, rest areas and
    /// entrances).
    pub walkable_rooms: Vec<String>,
    /// Plan: a point this close to the walkable area counts as in it when matching, m.
    pub tolerance: f64,
    /// Plan: the raster cell of the walkable area (larger for a plan over 16 million cells), m.
    pub cell: f64,
    /// Plan: particles per walk in the map matching.
    pub particles: usize,
    /// Plan: standard deviation of a walk's step scale about the estimate's.
    pub scale_sigma: f64,
    /// Plan: random walk of a walk's heading offset, rad per square root of metre walked.
    pub heading_sigma: f64,
    /// Plan: position noise per step, as a fraction of the step's length.
    pub step_sigma: f64,
    /// Plan: spread of the particles about the walk's anchored start, m.
    pub start_sigma: f64,
    /// Plan: a matched position outside the walkable area moves to its nearest walkable point when
    /// that is at most this far, m.
    pub snap: f64,
    /// Plan: standard deviation of the prior each matched position puts on its node in the second
    /// solve, m.
    pub prior_sigma: f64,
    /// Plan: how the plan enters the graph: "match" (each walk map-matched, the matched positions as
    /// priors), "distance" (each node's distance to the walkable area as a residual) or "both" (the
    /// matching, then the distance).
    pub method: PlanMethod,
    /// Plan: rounds of matching and solving (each matches the last solve's walks).
    pub rounds: usize,
    /// Plan: also match a walk's own dead reckoning from its solved start, and take it when it
    /// crosses fewer walls (loses fewer steps) than where the solve put the walk.
    pub dead_reckoning: bool,
    /// Plan: standard deviation of the distance residual, m (at least 0.001).
    pub distance_sigma: f64,
    /// Plan: most solves with the distance residual (it stops earlier once no node has a term, or
    /// the terms are the last solve's).
    pub distance_rounds: usize,
    /// Plan: the map matching's random seed (results are reproducible for one seed).
    pub seed: u64,
}

impl Default for FloorPlanConfig {
    fn default() -> Self {
        FloorPlanConfig {
            path: None,
            walkable_rooms: ["zidongfuti", "xiuxiqu", "churukou"]
                .map(String::from)
                .to_vec(),
            tolerance: 1.0,
            cell: 0.25,
            particles: 1000,
            scale_sigma: 0.05,
            heading_sigma: 0.02,
            step_sigma: 0.1,
            start_sigma: 0.5,
            snap: 2.0,
            prior_sigma: 1.0,
            method: PlanMethod::Both,
            rounds: 1,
            dead_reckoning: true,
            distance_sigma: 0.01,
            distance_rounds: 5,
            seed: 0,
        }
    }
}

impl FloorPlanConfig {
    /// Left as the defaults: not written with a run's config (so a run without a plan hashes and
    /// reports as it did before the section existed).
    pub fn is_default(&self) -> bool {
        *self == FloorPlanConfig::default()
    }

    /// Whether a plan is used.
    pub fn is_enabled(&self) -> bool {
        self.path.is_some()
    }

    /// The problems with the settings, as messages.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        let positive = [
            ("tolerance", self.tolerance, true),
            ("cell", self.cell, false),
            ("scale_sigma", self.scale_sigma, true),
            ("heading_sigma", self.heading_sigma, true),
            ("step_sigma", self.step_sigma, true),
            ("start_sigma", self.start_sigma, true),
            ("snap", self.snap, true),
            ("prior_sigma", self.prior_sigma, false),
            ("distance_sigma", self.distance_sigma, false),
        ];
        for (key, v, zero_ok) in positive {
            let ok = v.is_finite() && (v > 0.0 || (zero_ok && v == 0.0));
            if !ok {
                let what = if zero_ok {
                    "zero or positive"
                } else {
                    "positive"
                };
                out.push(format!("floor_plan.{key} must be {what}, got {v}"));
            }
        }
        if self.distance_sigma > 0.0 && self.distance_sigma < 1e-3 {
            // Below a millimetre the wall prior's stiff direction swamps its free ones in f64.
            out.push(format!(
                "floor_plan.distance_sigma must be at least 0.001 m, got {}",
                self.distance_sigma
            ));
        }
        if self.cell > 5.0 {
            out.push(format!(
                "floor_plan.cell must be at most 5 m, got {}",
                self.cell
            ));
        }
        // Each round is a match or a solve of the whole floor, and each particle a walk's copy per
        // step: beyond these a run takes hours or aborts on allocation.
        for (key, v, max) in [
            ("particles", self.particles, PARTICLES_MAX),
            ("rounds", self.rounds, ROUNDS_MAX),
            ("distance_rounds", self.distance_rounds, ROUNDS_MAX),
        ] {
            if key == "distance_rounds" && self.method == PlanMethod::Match {
                continue; // the matching alone never reads it
            }
            if v == 0 {
                out.push(format!("floor_plan.{key} must be at least 1, got 0"));
            } else if v > max {
                out.push(format!("floor_plan.{key} must be at most {max}, got {v}"));
            }
        }
        if self.path.as_deref() == Some("") {
            out.push("floor_plan.path is empty: give a file, \"auto\", or leave it unset".into());
        }
        out
    }
}
