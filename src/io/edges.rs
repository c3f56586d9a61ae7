//! The edge sidecar `graph_edges.csv`: what a g2o file cannot say about its edges, one row per edge in
//! the file's edge order: `edge,kind,group,loss,from,to` (`from` empty for a prior, `loss` as
//! `cauchy:1`, `huber:0.5` or `none`). Read back onto the same g2o file, it restores every edge's kind
//! and group (g2o takes consecutive ids for odometry) and each group's robust loss, so a solve of the
//! file is the solve that wrote it. After a robust solve a seventh column, `weight`, gives every
//! edge's final weight (its loss's `rho'`, DCS's `d^2` or GNC's weight; below 0.1 it was rejected);
//! the reader takes either form and ignores the weights.
use crate::error::{Error, Result};
use crate::graph::{EdgeKind, PoseGraph};
use crate::robust::{RobustLoss, RobustPolicy};
use std::fmt::Write as _;
use std::path::Path;

/// The sidecar's header line.
pub const EDGES_HEADER: &str = "edge,kind,group,loss,from,to";

/// The header of a sidecar with each edge's final weight.
pub const WEIGHTED_EDGES_HEADER: &str = "edge,kind,group,loss,from,to,weight";

/// The sidecar of `graph` under `policy`, as text.
pub fn edges_csv(graph: &PoseGraph, policy: &RobustPolicy) -> String {
    sidecar(graph, policy, None)
}

/// The sidecar with a `weight` column: `weights` per edge, as
/// [`crate::SolveSummary::edge_weights`] (empty: no robust loss, every weight 1).
pub fn weighted_edges_csv(graph: &PoseGraph, policy: &RobustPolicy, weights: &[f64]) -> String {
    sidecar(graph, policy, Some(weights))
}

/// Writes [`weighted_edges_csv`] whole, then moves it into place.
pub fn write_weighted_edges_csv(
    graph: &PoseGraph,
    policy: &RobustPolicy,
    weights: &[f64],
    path: &Path,
) -> Result<()> {
    super::write_file_atomically(path, weighted_edges_csv(graph, policy, weights).as_bytes())
}

fn sidecar(graph: &PoseGraph, policy: &RobustPolicy, weights: Option<&[f64]>) -> String {
    let losses = policy.per_group(graph);
    let vs = graph.vertices();
    let header = if weights.is_some() {
        WEIGHTED_EDGES_HEADER
    } else {
        EDGES_HEADER
    };
    let mut s = format!("{header}\n");
    for (k, e) in graph.edges().iter().enumerate() {
        let group = graph.group(e.group);
        let loss = losses[e.group.index()].unwrap_or(RobustLoss::Trivial);
        let from = e.from.map_or(String::new(), |i| vs[i].id.to_string());
        let _ = write!(
            s,
            "{k},{},{},{loss},{from},{}",
            e.kind.name(),
            group.name,
            vs[e.to].id
        );
        match weights {
            Some(w) => {
                let _ = writeln!(s, ",{}", w.get(k).copied().unwrap_or(1.0));
            }
            None => s.push('\n'),
        }
    }
    s
}

/// Writes the sidecar whole, then moves it into place.
pub fn write_edges_csv(graph: &PoseGraph, policy: &RobustPolicy, path: &Path) -> Result<()> {
    super::write_file_atomically(path, edges_csv(graph, policy).as_bytes())
}

/// Reads the sidecar at `path` onto `graph` (read from the g2o file it was written with): puts every
/// edge into its group and returns the groups' losses. Every row must match its edge's kind and
/// vertices, and every edge must have its row.
pub fn read_edges_csv(path: &Path, graph: &mut PoseGraph) -> Result<RobustPolicy> {
    let text = crate::error::read_text(path)?;
    apply_edges_csv(&text, path, graph)
}

/// [`read_edges_csv`] on text; `path` names it in errors.
pub fn apply_edges_csv(text: &str, path: &Path, graph: &mut PoseGraph) -> Result<RobustPolicy> {
    let err = |line: usize, reason: String| Error::parse(path, line, reason);
    // A spreadsheet's UTF-8 byte-order mark, as the dataset readers allow it.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text.lines().enumerate();
    let fields = match lines.next() {
        Some((_, h)) if h.trim_end() == EDGES_HEADER => 6,
        Some((_, h)) if h.trim_end() == WEIGHTED_EDGES_HEADER => 7,
        _ => {
            return Err(err(
                1,
                format!("the first line must be {EDGES_HEADER:?} or {WEIGHTED_EDGES_HEADER:?}"),
            ))
        }
    };
    let mut policy = RobustPolicy::none();
    let mut loss_of: std::collections::BTreeMap<String, RobustLoss> = Default::default();
    let mut rows = 0;
    for (i, line) in lines {
        let line_no = i + 1;
        if line.trim().is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != fields {
            return Err(err(
                line_no,
                format!("{} fields, expected {fields}", f.len()),
            ));
        }
        if fields == 7 && !f[6].parse::<f64>().is_ok_and(|w| (0.0..=1.0).contains(&w)) {
            return Err(err(
                line_no,
                format!("weight {:?} is not a number in [0, 1]", f[6]),
            ));
        }
        let edge: usize = f[0]
            .parse()
            .map_err(|_| err(line_no, format!("edge index {:?} is not a number", f[0])))?;
        if edge != rows {
            return Err(err(
                line_no,
                format!("edge {edge} where edge {rows} was expected (rows in edge order)"),
            ));
        }
        let Some(e) = graph.edges().get(edge) else {
            return Err(err(
                line_no,
                format!(
                    "edge {edge}: the graph has only {} edges",
                    graph.edges().len()
                ),
            ));
        };
        let kind = EdgeKind::from_name(f[1]).ok_or_else(|| {
            err(
                line_no,
                format!("unknown kind {:?} (odometry, loop or prior)", f[1]),
            )
        })?;
        let vs = graph.vertices();
        let ends = (
            e.from.map(|i| vs[i].id.to_string()).unwrap_or_default(),
            vs[e.to].id.to_string(),
        );
        if ends.0 != f[4] || ends.1 != f[5] {
            return Err(err(
                line_no,
                format!(
                    "edge {edge} joins {}->{} in the graph, {}->{} here: not this graph's sidecar",
                    ends.0, ends.1, f[4], f[5]
                ),
            ));
        }
        let loss: RobustLoss = f[3].parse().map_err(|m| err(line_no, m))?;
        match loss_of.get(f[2]) {
            Some(l) if *l != loss => {
                return Err(err(
                    line_no,
                    format!("group {:?} has two losses, {l} and {loss}", f[2]),
                ))
            }
            Some(_) => {}
            None => {
                loss_of.insert(f[2].to_string(), loss);
                policy.set_group(f[2], Some(loss));
            }
        }
        let group = graph
            .add_group(f[2], kind)
            .map_err(|m| err(line_no, m.to_string()))?;
        graph
            .set_group(edge, group)
            .map_err(|m| err(line_no, m.to_string()))?;
        rows += 1;
    }
    if rows != graph.edges().len() {
        return Err(err(
            0,
            format!("{rows} rows for a graph of {} edges", graph.edges().len()),
        ));
    }
    Ok(policy)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Information, Pose2};

    fn graph() -> PoseGraph {
        let mut g = PoseGraph::new();
        for id in 0..3 {
            g.add_vertex(id, Pose2::new(id as f64, 0.0, 0.0)).unwrap();
        }
        let i = Information::identity();
        let wifi = g.add_group("wifi", EdgeKind::Loop).unwrap();
        g.add_edge(Some(0), 1, Pose2::new(1.0, 0.0, 0.0), i, EdgeKind::Odometry)
            .unwrap();
        g.add_edge(Some(1), 2, Pose2::new(1.0, 0.0, 0.0), i, EdgeKind::Odometry)
            .unwrap();
        g.add_edge_in(wifi, Some(0), 2, Pose2::new(2.0, 0.0, 0.0), i)
            .unwrap();
        g.add_edge(None, 0, Pose2::IDENTITY, i, EdgeKind::Prior)
            .unwrap();
        g
    }

    #[test]
    fn round_trip_through_g2o() {
        let g = graph();
        let mut policy = RobustPolicy::none();
        policy.set_group("wifi", Some(RobustLoss::Cauchy(1.5)));
        let text = edges_csv(&g, &policy);
        assert_eq!(
            text,
            "edge,kind,group,loss,from,to\n0,odometry,odometry,none,0,1\n1,odometry,odometry,none,1,2\n\
             2,loop,wifi,cauchy:1.5,0,2\n3,prior,prior,none,,0\n"
        );
        let mut bytes = Vec::new();
        crate::io::g2o::write(&g, &mut bytes).unwrap();
        let mut back = crate::io::g2o::read(&bytes[..], Path::new("g.g2o"))
            .unwrap()
            .graph;
        let read = apply_edges_csv(&text, Path::new("graph_edges.csv"), &mut back).unwrap();
        let named = |g: &PoseGraph| -> Vec<(String, Option<RobustLoss>)> {
            let losses = read.per_group(g);
            g.edges()
                .iter()
                .map(|e| (g.group(e.group).name.clone(), losses[e.group.index()]))
                .collect()
        };
        assert_eq!(back.vertices(), g.vertices());
        assert_eq!(named(&back), named(&g));
        assert_eq!(named(&g)[2], ("wifi".into(), Some(RobustLoss::Cauchy(1.5))));
        // With weights, and a loss of the GNC family: read back the same.
        policy.set_group("wifi", Some(RobustLoss::GncTls(30.0)));
        let weighted = weighted_edges_csv(&g, &policy, &[1.0, 1.0, 0.0, 1.0]);
        assert!(
            weighted.contains("2,loop,wifi,gnc:tls:30,0,2,0\n"),
            "{weighted}"
        );
        let read = apply_edges_csv(&weighted, Path::new("w.csv"), &mut back).unwrap();
        assert_eq!(
            read.per_group(&back)[back.group_id("wifi").unwrap().index()],
            Some(RobustLoss::GncTls(30.0))
        );
        let bad = weighted.replace(",0,2,0\n", ",0,2,x\n");
        assert!(apply_edges_csv(&bad, Path::new("w.csv"), &mut back).is_err());
    }

    #[test]
    fn a_sidecar_of_another_graph_is_refused() {
        let g = graph();
        let text = edges_csv(&g, &RobustPolicy::none())
            .replace("2,loop,wifi,none,0,2", "2,loop,wifi,none,1,2");
        let e = apply_edges_csv(&text, Path::new("e.csv"), &mut g.clone())
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("e.csv:4") && e.contains("not this graph's sidecar"),
            "{e}"
        );
        let short: String = text.lines().take(3).map(|l| format!("{l}\n")).collect();
        let e = apply_edges_csv(&short, Path::new("e.csv"), &mut g.clone())
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 rows for a graph of 4 edges"), "{e}");
        let e = apply_edges_csv("a,b\n", Path::new("e.csv"), &mut g.clone())
            .unwrap_err()
            .to_string();
        assert!(e.contains("e.csv:1"), "{e}");
    }
}
