//! Reading and writing pose graphs: g2o in 2-D (`VERTEX_SE2`, `EDGE_SE2`, `EDGE_PRIOR_SE2`, `FIX`) and
//! 3-D (`VERTEX_SE3:QUAT`, `EDGE_SE3:QUAT`, `FIX`), and TORO (`VERTEX2`, `EDGE2`).
pub mod edges;
pub mod g2o;
pub mod g2o3;
mod records;
pub mod toro;

use crate::error::{Error, Result};
use crate::graph::{PoseGraph, PoseGraph3};
use crate::variables::{Pose, Pose2};
use std::io::{BufRead, BufReader};
use std::path::Path;

/// A graph file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GraphFormat {
    /// g2o's `VERTEX_SE2` / `EDGE_SE2` records.
    G2o,
    /// TORO's `VERTEX2` / `EDGE2` records.
    Toro,
    /// g2o's `VERTEX_SE3:QUAT` / `EDGE_SE3:QUAT` records.
    G2o3,
}

/// A graph as read from a file, with what the reader noticed along the way.
#[derive(Debug)]
pub struct LoadedGraph<P: Pose = Pose2> {
    /// The graph, every edge in its kind's default group.
    pub graph: PoseGraph<P>,
    /// The format it was read as.
    pub format: GraphFormat,
    /// True when the file had no vertices and the initial guess was composed from the odometry chain.
    pub composed_initial_guess: bool,
    /// What the reader noticed, as sentences.
    pub warnings: Vec<String>,
}

/// Reads a 2-D g2o or TORO file, choosing the format from its first record.
pub fn read_graph(path: &Path) -> Result<LoadedGraph> {
    let format = sniff_format(path)?;
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let reader = BufReader::new(file);
    match format {
        GraphFormat::G2o => g2o::read(reader, path),
        GraphFormat::Toro => toro::read(reader, path),
        GraphFormat::G2o3 => Err(Error::Invalid(format!(
            "{}: a 3-D graph (EDGE_SE3:QUAT): read it with io::read_graph3",
            path.display()
        ))),
    }
}

/// Reads a 3-D g2o file.
pub fn read_graph3(path: &Path) -> Result<LoadedGraph<crate::Pose3>> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    g2o3::read(BufReader::new(file), path)
}

/// The format of a graph file, from its first record: what [`read_graph`] or [`read_graph3`] reads.
pub fn sniff_format(path: &Path) -> Result<GraphFormat> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let mut reader = BufReader::new(file);
    let mut line = String::new();
    let mut lineno = 0;
    loop {
        line.clear();
        lineno += 1;
        let n = reader
            .read_line(&mut line)
            .map_err(|e| records::read_error(path, lineno, e))?;
        if n == 0 {
            return Err(Error::parse(
                path,
                lineno,
                "empty file: no vertices or edges",
            ));
        }
        let tag = line.split_whitespace().next();
        match tag {
            None => continue,
            Some(t) if t.starts_with('#') => continue,
            Some("VERTEX2") | Some("EDGE2") => return Ok(GraphFormat::Toro),
            Some(t)
                if t.starts_with("VERTEX_SE3")
                    || t.starts_with("EDGE_SE3")
                    || t == "PARAMS_SE3OFFSET" =>
            {
                return Ok(GraphFormat::G2o3)
            }
            Some(_) => return Ok(GraphFormat::G2o),
        }
    }
}

/// Writes a graph as g2o.
pub fn write_g2o(graph: &PoseGraph, path: &Path) -> Result<()> {
    let mut bytes = Vec::new();
    g2o::write(graph, &mut bytes).expect("writing into memory cannot fail");
    // Written whole, then moved into place: a failed write never leaves a truncated graph.
    write_file_atomically(path, &bytes)
}

/// Writes a 3-D graph as g2o.
pub fn write_g2o3(graph: &PoseGraph3, path: &Path) -> Result<()> {
    let mut bytes = Vec::new();
    g2o3::write(graph, &mut bytes).expect("writing into memory cannot fail");
    write_file_atomically(path, &bytes)
}

/// Writes a file whole, then moves it into place: a failed write never leaves a truncated file.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, bytes).map_err(|e| Error::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))
}
