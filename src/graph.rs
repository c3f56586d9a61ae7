//! The pose graph, SE(2) or SE(3): vertices (poses), edges (relative measurements with information)
//! and the gauge.
use crate::residuals::Residual;
use crate::variables::{Pose, Pose2};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What an edge measures. Everything else about where an edge came from is its group ([`GroupId`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EdgeKind {
    /// Motion between consecutive poses of one trajectory (wheel, visual or pedestrian odometry).
    Odometry,
    /// Any other relative measurement `Xi^-1 Xj`: a loop closure, a link between trajectories.
    Loop,
    /// A unary prior on one pose, relative to the world origin.
    Prior,
}

crate::names!(EdgeKind, "edge kind" {
    Odometry => "odometry",
    Loop => "loop",
    Prior => "prior",
});

/// A group of edges, named by the caller (e.g. `wifi_loop`): robust losses, variance components and
/// the summary's counts are per group. Every edge of a group has the group's kind. An edge added
/// without a group is in its kind's default group, named after the kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct GroupId(u16);

impl GroupId {
    /// The group's index in [`PoseGraph::groups`].
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A named group of edges of one kind.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Group {
    /// Letters, digits, `_`, `-` and `.` only, so it can be written in any text format.
    pub name: String,
    /// The group's kind.
    pub kind: EdgeKind,
}

#[derive(Clone, Debug, PartialEq)]
/// A pose to estimate.
pub struct Vertex<P: Pose = Pose2> {
    /// The id the input gave (g2o/TORO vertex id).
    pub id: u64,
    /// Its current estimate (the initial guess before a solve).
    pub pose: P,
    /// Held constant by every backend.
    pub fixed: bool,
}

/// A measurement `z` of `Xi^-1 Xj`, or of `Xj` itself when `from` is `None` (a prior).
#[derive(Clone, Debug, PartialEq)]
pub struct Edge<P: Pose = Pose2> {
    /// Vertex index (not id) of `Xi`; `None` for a unary prior.
    pub from: Option<usize>,
    /// Vertex index (not id) of `Xj`.
    pub to: usize,
    /// The measured relative pose (or absolute pose, for a prior).
    pub measurement: P,
    /// The measurement's information (inverse covariance).
    pub information: P::Information,
    /// What the edge measures (its group's kind).
    pub kind: EdgeKind,
    /// The group it was added to.
    pub group: GroupId,
}

/// Why a graph cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GraphError {
    #[error("duplicate vertex id {0}")]
    /// Two vertices with one id.
    DuplicateVertex(u64),
    #[error("edge refers to unknown vertex id {0}")]
    /// An edge names a vertex id the graph does not have.
    UnknownVertex(u64),
    #[error("edge joins vertex {0} to itself")]
    /// An edge from a vertex to itself.
    SelfLoop(u64),
    #[error("vertex {0} has a non-finite pose")]
    /// A vertex pose with NaN or infinity.
    NonFinitePose(u64),
    #[error("edge measurement is not finite")]
    /// A measurement with NaN or infinity.
    NonFiniteMeasurement,
    #[error("a prior has one vertex and every other edge two, but a {0} edge was given {1}")]
    /// A prior given two vertices, or a relative edge one.
    WrongArity(EdgeKind, &'static str),
    #[error("edge group {0:?} exists with kind {1}, asked for with kind {2}")]
    /// A group name reused with another kind.
    GroupKind(String, EdgeKind, EdgeKind),
    #[error("edge group name {0:?} must be letters, digits, '_', '-' or '.'")]
    /// A group name that is not a plain word.
    GroupName(String),
    #[error("more than 65536 edge groups")]
    /// More groups than a `GroupId` can count.
    TooManyGroups,
}

/// A connected component of the graph, for gauge handling and reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Component {
    /// Vertex ids of the component's first vertex (in input order) and the count.
    pub first_id: u64,
    /// How many vertices it has.
    pub vertices: usize,
    /// Whether something already anchors it (a fixed vertex or a prior edge).
    pub anchored: bool,
}

#[derive(Clone, Debug, PartialEq)]
/// A pose graph of [`Pose2`] (the default) or [`Pose3`](crate::Pose3): vertices in the order added,
/// edges, edge groups.
pub struct PoseGraph<P: Pose = Pose2> {
    vertices: Vec<Vertex<P>>,
    edges: Vec<Edge<P>>,
    index: BTreeMap<u64, usize>,
    groups: Vec<Group>,
}

/// A graph of poses in space.
pub type PoseGraph3 = PoseGraph<crate::variables::Pose3>;

impl<P: Pose> Default for PoseGraph<P> {
    fn default() -> Self {
        PoseGraph {
            vertices: Vec::new(),
            edges: Vec::new(),
            index: BTreeMap::new(),
            groups: Vec::new(),
        }
    }
}

impl<P: Pose> PoseGraph<P> {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a vertex; returns its index.
    pub fn add_vertex(&mut self, id: u64, pose: P) -> Result<usize, GraphError> {
        if !pose.is_finite() {
            return Err(GraphError::NonFinitePose(id));
        }
        if self.index.contains_key(&id) {
            return Err(GraphError::DuplicateVertex(id));
        }
        let idx = self.vertices.len();
        self.vertices.push(Vertex {
            id,
            pose,
            fixed: false,
        });
        self.index.insert(id, idx);
        Ok(idx)
    }

    /// The group named `name` with kind `kind`, added if there is none. Fails when the name is taken
    /// by another kind or is not a plain word.
    pub fn add_group(&mut self, name: &str, kind: EdgeKind) -> Result<GroupId, GraphError> {
        if let Some(g) = self.group_id(name) {
            let have = self.groups[g.index()].kind;
            return if have == kind {
                Ok(g)
            } else {
                Err(GraphError::GroupKind(name.into(), have, kind))
            };
        }
        let plain = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
        if name.is_empty() || !name.chars().all(plain) {
            return Err(GraphError::GroupName(name.into()));
        }
        let id = u16::try_from(self.groups.len()).map_err(|_| GraphError::TooManyGroups)?;
        self.groups.push(Group {
            name: name.into(),
            kind,
        });
        Ok(GroupId(id))
    }

    /// The group named `name`, if there is one.
    pub fn group_id(&self, name: &str) -> Option<GroupId> {
        self.groups
            .iter()
            .position(|g| g.name == name)
            .map(|i| GroupId(i as u16))
    }

    /// The graph's groups, indexed by [`GroupId::index`], in the order they were added.
    pub fn groups(&self) -> &[Group] {
        &self.groups
    }

    /// One group.
    pub fn group(&self, id: GroupId) -> &Group {
        &self.groups[id.index()]
    }

    /// Adds an edge between vertex ids (`from = None` for a prior on `to`) to its kind's default group.
    pub fn add_edge(
        &mut self,
        from: Option<u64>,
        to: u64,
        measurement: P,
        information: P::Information,
        kind: EdgeKind,
    ) -> Result<usize, GraphError> {
        let group = self.add_group(kind.name(), kind)?;
        self.add_edge_in(group, from, to, measurement, information)
    }

    /// Adds an edge to `group`, with the group's kind: a prior (`from = None`) or a relative pose
    /// `Xi^-1 Xj` between vertex ids.
    pub fn add_edge_in(
        &mut self,
        group: GroupId,
        from: Option<u64>,
        to: u64,
        measurement: P,
        information: P::Information,
    ) -> Result<usize, GraphError> {
        let kind = self.groups[group.index()].kind;
        match (kind, from) {
            (EdgeKind::Prior, Some(_)) => return Err(GraphError::WrongArity(kind, "two vertices")),
            (EdgeKind::Odometry | EdgeKind::Loop, None) => {
                return Err(GraphError::WrongArity(kind, "one vertex"))
            }
            _ => {}
        }
        if !measurement.is_finite() {
            return Err(GraphError::NonFiniteMeasurement);
        }
        if from == Some(to) {
            return Err(GraphError::SelfLoop(to));
        }
        let from = match from {
            Some(id) => Some(self.vertex_index(id).ok_or(GraphError::UnknownVertex(id))?),
            None => None,
        };
        let to = self.vertex_index(to).ok_or(GraphError::UnknownVertex(to))?;
        self.edges.push(Edge {
            from,
            to,
            measurement,
            information,
            kind,
            group,
        });
        Ok(self.edges.len() - 1)
    }

    /// Holds a vertex constant in every solve (or frees it).
    pub fn set_fixed(&mut self, id: u64, fixed: bool) -> Result<(), GraphError> {
        let i = self.vertex_index(id).ok_or(GraphError::UnknownVertex(id))?;
        self.vertices[i].fixed = fixed;
        Ok(())
    }

    /// The index of the vertex with id `id`.
    pub fn vertex_index(&self, id: u64) -> Option<usize> {
        self.index.get(&id).copied()
    }

    /// The vertices, in the order added.
    pub fn vertices(&self) -> &[Vertex<P>] {
        &self.vertices
    }

    /// The edges, in the order added.
    pub fn edges(&self) -> &[Edge<P>] {
        &self.edges
    }

    /// Moves one edge into another group, taking that group's kind (a file that does not say which
    /// edges are odometry, say, is told so). A prior stays a prior and a relative edge relative.
    pub fn set_group(&mut self, edge: usize, group: GroupId) -> Result<(), GraphError> {
        let kind = self.groups[group.index()].kind;
        match (kind, self.edges[edge].from) {
            (EdgeKind::Prior, Some(_)) => return Err(GraphError::WrongArity(kind, "two vertices")),
            (EdgeKind::Odometry | EdgeKind::Loop, None) => {
                return Err(GraphError::WrongArity(kind, "one vertex"))
            }
            _ => {}
        }
        self.edges[edge].group = group;
        self.edges[edge].kind = kind;
        Ok(())
    }

    /// Replaces one edge's information (e.g. reweighted by variance-component estimation).
    pub fn set_information(&mut self, edge: usize, information: P::Information) {
        self.edges[edge].information = information;
    }

    /// Replaces one edge's measurement (e.g. odometry rescaled by an estimated track scale).
    pub fn set_measurement(&mut self, edge: usize, measurement: P) {
        self.edges[edge].measurement = measurement;
    }

    /// Keeps only the edges for which `keep(index, edge)` holds (the vertices stay): a graph without
    /// some measurements, e.g. loops held out to test the others.
    pub fn retain_edges(&mut self, mut keep: impl FnMut(usize, &Edge<P>) -> bool) {
        let mut i = 0;
        self.edges.retain(|e| {
            i += 1;
            keep(i - 1, e)
        });
    }

    /// How many vertices are held fixed.
    pub fn num_fixed(&self) -> usize {
        self.vertices.iter().filter(|v| v.fixed).count()
    }

    /// Every vertex's pose, in vertex order.
    pub fn poses(&self) -> Vec<P> {
        self.vertices.iter().map(|v| v.pose).collect()
    }

    /// Replaces every pose (e.g. with a solver's result). Panics if the length differs: a programming error.
    pub fn set_poses(&mut self, poses: &[P]) {
        assert_eq!(
            poses.len(),
            self.vertices.len(),
            "pose count must match vertex count"
        );
        for (v, p) in self.vertices.iter_mut().zip(poses) {
            v.pose = *p;
        }
    }

    /// Connected components (through edges; priors anchor), in order of their first vertex.
    pub fn components(&self) -> Vec<Component> {
        let n = self.vertices.len();
        let mut parent: Vec<usize> = (0..n).collect();
        fn find(p: &mut [usize], mut x: usize) -> usize {
            while p[x] != x {
                p[x] = p[p[x]];
                x = p[x];
            }
            x
        }
        for e in &self.edges {
            if let Some(f) = e.from {
                let (a, b) = (find(&mut parent, f), find(&mut parent, e.to));
                if a != b {
                    // The smaller index becomes the root, so roots are first vertices.
                    let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                    parent[hi] = lo;
                }
            }
        }
        let mut root_of = vec![0; n];
        for (i, r) in root_of.iter_mut().enumerate() {
            *r = find(&mut parent, i);
        }
        let mut anchored = vec![false; n];
        for (i, v) in self.vertices.iter().enumerate() {
            if v.fixed {
                anchored[root_of[i]] = true;
            }
        }
        for e in &self.edges {
            if e.from.is_none() {
                anchored[root_of[e.to]] = true;
            }
        }
        let mut count = vec![0usize; n];
        for &r in &root_of {
            count[r] += 1;
        }
        (0..n)
            .filter(|&i| root_of[i] == i)
            .map(|r| Component {
                first_id: self.vertices[r].id,
                vertices: count[r],
                anchored: anchored[r],
            })
            .collect()
    }

    /// Holds the first vertex of every component that nothing anchors, so the problem has a unique
    /// minimum. Returns the ids it fixed.
    pub fn fix_gauge(&mut self) -> Vec<u64> {
        let mut fixed = Vec::new();
        for c in self.components() {
            if !c.anchored {
                let i = self.index[&c.first_id];
                self.vertices[i].fixed = true;
                fixed.push(c.first_id);
            }
        }
        fixed
    }

    /// A human-readable warning when the graph falls apart into components that cannot share one frame,
    /// else `None`. Components with a prior all sit in the priors' frame; each one without is solved in
    /// a frame of its own, and those are the ones named. (Call it before `fix_gauge`, which anchors
    /// every component.)
    pub fn components_warning(&self) -> Option<String> {
        let comps = self.components();
        let free: Vec<&Component> = comps.iter().filter(|c| !c.anchored).collect();
        if comps.len() <= 1 || free.is_empty() {
            return None;
        }
        let shown: Vec<String> = free
            .iter()
            .take(10)
            .map(|c| format!("from vertex {} ({} vertices)", c.first_id, c.vertices))
            .collect();
        let more = if free.len() > 10 {
            format!(" and {} more", free.len() - 10)
        } else {
            String::new()
        };
        let which = if free.len() == comps.len() {
            "each solved in its own frame".to_string()
        } else {
            format!(
                "{} with no prior, each solved in its own frame (the others are held in one frame by priors or fixed vertices)",
                free.len()
            )
        };
        Some(format!(
            "the graph has {} connected components, {which}: {}{}",
            comps.len(),
            shown.join(", "),
            more
        ))
    }
}

impl<P: Residual> PoseGraph<P> {
    /// The objective `sum e^T Omega e` at the given poses.
    pub fn chi2_at(&self, poses: &[P]) -> f64 {
        self.edges.iter().map(|e| edge_chi2(e, poses)).sum()
    }

    /// The objective at the graph's own poses.
    pub fn chi2(&self) -> f64 {
        self.chi2_at(&self.poses())
    }
}

/// One edge's contribution `e^T Omega e`.
pub fn edge_chi2<P: Residual>(edge: &Edge<P>, poses: &[P]) -> f64 {
    P::edge_chi2(
        edge.from.map(|i| &poses[i]),
        &poses[edge.to],
        &edge.measurement,
        &edge.information,
    )
}

#[cfg(test)]
mod tests;
