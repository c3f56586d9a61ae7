//! The floor plan in the estimate (beyond the paper; optional): the walkable area ([`walkable`]),
//! each anchored walk matched on it ([`map_match`]) and the distance to it as a residual
//! ([`distance`]); the pipeline feeds either into the graph as priors and solves again.
pub mod distance;
pub mod map_match;
pub mod walkable;

pub use map_match::{match_walk, MatchOptions, Matched};
pub use walkable::{share_inside, PlanAreas, Polygon, WalkableArea};

/// What the plan did, for report.json: `None` there when the run had no plan.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FloorPlanReport {
    /// The plan's file.
    pub path: String,
    /// The walkable area's share of the floor outline.
    pub walkable_share: f64,
    /// Walks matched on the plan (anchored walks in the graph).
    pub walks_matched: usize,
    /// Steps at which every particle of a walk left the area, over all walks.
    pub lost_steps: usize,
    /// Walks matched from their own dead reckoning, which lost fewer steps than where the solve put
    /// them (`floor_plan.dead_reckoning`).
    #[serde(default)]
    pub walks_from_dead_reckoning: usize,
    /// Share of the ground-truth points in the walkable area (how well the plan fits the floor).
    pub ground_truth_inside: Option<f64>,
    /// Share of the matched positions (the second solve's priors) in the walkable area.
    pub matched_inside: Option<f64>,
    /// Share of the estimate's nodes in the walkable area.
    pub estimate_inside: Option<f64>,
    /// Why the plan was not used in the estimate, when it was not.
    pub not_used: Option<String>,
    /// The distance residual's rounds, when `floor_plan.method` has it (absent otherwise, so a
    /// matching run's report is as before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance: Option<DistanceReport>,
}

/// The distance residual's relinearisations.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DistanceReport {
    /// Solves with it.
    pub rounds: usize,
    /// Nodes outside the walkable area before the first solve and after each.
    pub outside: Vec<usize>,
}
