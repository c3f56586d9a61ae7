//! Line-level parsing shared by the g2o and TORO readers: fields, numbers and the initial guess.
use crate::error::{Error, Result};
use crate::graph::{EdgeKind, PoseGraph};
use crate::noise::{Information, Information6};
use crate::variables::{Pose, Pose2};
use std::collections::{BTreeMap, VecDeque};
use std::path::Path;

/// The largest magnitude of a number in a graph file: its square times an information entry of the
/// same size stays finite (CSAIL's information reaches 4e8).
const MAX_MAGNITUDE: f64 = 1e15;

/// The fields of one line, with the position for error messages.
pub(crate) struct Fields<'a> {
    pub file: &'a Path,
    pub line: usize,
    pub tag: &'a str,
    pub rest: Vec<&'a str>,
}

impl<'a> Fields<'a> {
    pub fn err(&self, reason: impl Into<String>) -> Error {
        Error::parse(self.file, self.line, reason)
    }

    pub fn expect_len(&self, n: usize, layout: &str) -> Result<()> {
        if self.rest.len() != n {
            return Err(self.err(format!(
                "{} needs {} values ({}), found {}",
                self.tag,
                n,
                layout,
                self.rest.len()
            )));
        }
        Ok(())
    }

    pub fn id(&self, k: usize) -> Result<u64> {
        self.rest[k].parse::<u64>().map_err(|_| {
            self.err(format!(
                "{}: field {} ({:?}) is not a vertex id (a non-negative integer)",
                self.tag,
                k + 2,
                self.rest[k]
            ))
        })
    }

    pub fn num(&self, k: usize) -> Result<f64> {
        let s = self.rest[k];
        let v = s.parse::<f64>().map_err(|_| {
            self.err(format!(
                "{}: field {} ({:?}) is not a number",
                self.tag,
                k + 2,
                s
            ))
        })?;
        if !v.is_finite() {
            return Err(self.err(format!(
                "{}: field {} is {} (NaN and infinity are not allowed)",
                self.tag,
                k + 2,
                s
            )));
        }
        // Squared and weighted, a larger value overflows the cost (1e160 m squared is infinite).
        if v.abs() > MAX_MAGNITUDE {
            return Err(self.err(format!(
                "{}: field {} is {}, beyond +-{MAX_MAGNITUDE:e} (metres, radians and information entries)",
                self.tag,
                k + 2,
                s
            )));
        }
        Ok(v)
    }

    pub fn nums<const N: usize>(&self, start: usize) -> Result<[f64; N]> {
        let mut out = [0.0; N];
        for (i, o) in out.iter_mut().enumerate() {
            *o = self.num(start + i)?;
        }
        Ok(out)
    }

    pub fn information(&self, upper: [f64; 6]) -> Result<Information> {
        Information::from_upper_triangle(upper)
            .map_err(|e| self.err(format!("{}: {}", self.tag, e)))
    }

    /// A 6x6 information from its 21 upper-triangle entries, row by row.
    pub fn information6(&self, upper: [f64; 21]) -> Result<Information6> {
        Information6::from_upper_rows(&upper)
            .expect("21 entries")
            .map_err(|e| self.err(format!("{}: {}", self.tag, e)))
    }
}

/// A read failure at `line`: bytes that are not text are the file's fault, anything else the system's.
pub(crate) fn read_error(file: &Path, line: usize, e: std::io::Error) -> Error {
    match e.kind() {
        std::io::ErrorKind::InvalidData => {
            Error::parse(file, line, "the line is not valid UTF-8 text")
        }
        _ => Error::io(file, e),
    }
}

/// Iterates the records of a stream: skips blank lines and `#` comments, reports I/O errors with the path.
pub(crate) fn for_each_record<R: std::io::BufRead>(
    mut reader: R,
    file: &Path,
    mut f: impl FnMut(Fields<'_>) -> Result<()>,
) -> Result<()> {
    let mut buf = String::new();
    let mut line = 0usize;
    loop {
        buf.clear();
        let n = reader
            .read_line(&mut buf)
            .map_err(|e| read_error(file, line + 1, e))?;
        if n == 0 {
            return Ok(());
        }
        line += 1;
        let mut it = buf.split_whitespace();
        let Some(tag) = it.next() else { continue };
        if tag.starts_with('#') {
            continue;
        }
        f(Fields {
            file,
            line,
            tag,
            rest: it.collect(),
        })?;
    }
}

/// An edge as read, before vertex ids are resolved (vertices may come after edges).
pub(crate) struct RawEdge<P: Pose> {
    pub line: usize,
    pub from: Option<u64>,
    pub to: u64,
    pub measurement: P,
    pub information: P::Information,
}

/// Collects records and builds the graph once the whole file is read.
pub(crate) struct GraphBuilder<P: Pose = Pose2> {
    pub graph: PoseGraph<P>,
    pub vertex_lines: BTreeMap<u64, usize>,
    pub edges: Vec<RawEdge<P>>,
    pub fixes: Vec<(usize, u64)>,
}

impl<P: Pose> Default for GraphBuilder<P> {
    fn default() -> Self {
        GraphBuilder {
            graph: PoseGraph::default(),
            vertex_lines: BTreeMap::new(),
            edges: Vec::new(),
            fixes: Vec::new(),
        }
    }
}

impl<P: Pose> GraphBuilder<P> {
    /// A `FIX id...` record.
    pub fn fix(&mut self, f: &Fields<'_>) -> Result<()> {
        if f.rest.is_empty() {
            return Err(f.err("FIX needs at least one vertex id"));
        }
        for k in 0..f.rest.len() {
            self.fixes.push((f.line, f.id(k)?));
        }
        Ok(())
    }

    pub fn vertex(&mut self, f: &Fields<'_>, id: u64, pose: P) -> Result<()> {
        if let Some(first) = self.vertex_lines.get(&id) {
            return Err(f.err(format!(
                "duplicate vertex id {id} (first defined on line {first})"
            )));
        }
        self.graph
            .add_vertex(id, pose)
            .map_err(|e| f.err(e.to_string()))?;
        self.vertex_lines.insert(id, f.line);
        Ok(())
    }

    pub fn edge(
        &mut self,
        f: &Fields<'_>,
        from: Option<u64>,
        to: u64,
        measurement: P,
        information: P::Information,
    ) -> Result<()> {
        if from == Some(to) {
            return Err(f.err(format!("{}: edge joins vertex {to} to itself", f.tag)));
        }
        self.edges.push(RawEdge {
            line: f.line,
            from,
            to,
            measurement,
            information,
        });
        Ok(())
    }

    /// Resolves ids, composes an initial guess when the file has no vertices, applies `FIX`.
    pub fn finish(self, file: &Path, format: super::GraphFormat) -> Result<super::LoadedGraph<P>> {
        let (graph, composed) = self.build(file)?;
        let mut warnings = Vec::new();
        if composed {
            warnings.push(format!(
                "{}: no vertices: initial guess composed from the odometry chain",
                file.display()
            ));
        }
        Ok(super::LoadedGraph {
            graph,
            format,
            composed_initial_guess: composed,
            warnings,
        })
    }

    fn build(mut self, file: &Path) -> Result<(PoseGraph<P>, bool)> {
        let composed = self.graph.vertices().is_empty();
        if composed {
            if self.edges.is_empty() {
                return Err(Error::parse(
                    file,
                    0,
                    "the file has no vertices and no edges",
                ));
            }
            for (id, pose) in compose_initial_guess(&self.edges) {
                self.graph
                    .add_vertex(id, pose)
                    .expect("ids are unique and poses finite");
            }
        }
        for e in self.edges {
            let kind = classify(e.from, e.to);
            self.graph
                .add_edge(e.from, e.to, e.measurement, e.information, kind)
                .map_err(|err| Error::parse(file, e.line, err.to_string()))?;
        }
        for (line, id) in self.fixes {
            self.graph
                .set_fixed(id, true)
                .map_err(|err| Error::parse(file, line, format!("FIX: {err}")))?;
        }
        Ok((self.graph, composed))
    }
}

/// Files carry no edge kinds: consecutive ids are odometry, other pairs loop closures, unary ones priors.
fn classify(from: Option<u64>, to: u64) -> EdgeKind {
    match from {
        None => EdgeKind::Prior,
        Some(i) if i.abs_diff(to) == 1 => EdgeKind::Odometry,
        Some(_) => EdgeKind::Loop,
    }
}

/// Initial poses for a file with edges only: the first id at the origin, then the odometry chain
/// `i -> i+1` composed, then vertices the chain does not reach through the fewest other edges (a 0-1
/// breadth-first search: sequential edges cost nothing, so whole chains are composed before any loop edge
/// is used). Each part no edge reaches starts again at the origin; the gauge and components warning
/// handle it.
fn compose_initial_guess<P: Pose>(edges: &[RawEdge<P>]) -> Vec<(u64, P)> {
    let mut adj: BTreeMap<u64, Vec<(u64, P)>> = BTreeMap::new();
    for e in edges {
        adj.entry(e.to).or_default();
        if let Some(i) = e.from {
            adj.entry(i).or_default().push((e.to, e.measurement));
            adj.entry(e.to)
                .or_default()
                .push((i, e.measurement.inverse()));
        }
    }
    let mut placed: BTreeMap<u64, P> = BTreeMap::new();
    let ids: Vec<u64> = adj.keys().copied().collect();
    for &root in &ids {
        if placed.contains_key(&root) {
            continue;
        }
        let mut queue = VecDeque::from([(root, P::IDENTITY)]);
        while let Some((cur, pose)) = queue.pop_front() {
            if placed.contains_key(&cur) {
                continue;
            }
            placed.insert(cur, pose);
            for &(n, z) in &adj[&cur] {
                if placed.contains_key(&n) {
                    continue;
                }
                let candidate = (n, pose.compose(&z));
                if n.abs_diff(cur) == 1 {
                    queue.push_front(candidate);
                } else {
                    queue.push_back(candidate);
                }
            }
        }
    }
    placed.into_iter().collect()
}

/// A `FIX` line naming the fixed vertices, when there are any.
pub(crate) fn write_fixed<P: Pose, W: std::io::Write>(
    graph: &PoseGraph<P>,
    w: &mut W,
) -> std::io::Result<()> {
    let fixed: Vec<String> = graph
        .vertices()
        .iter()
        .filter(|v| v.fixed)
        .map(|v| v.id.to_string())
        .collect();
    if fixed.is_empty() {
        return Ok(());
    }
    writeln!(w, "FIX {}", fixed.join(" "))
}
