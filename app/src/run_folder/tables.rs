//! The run folder's tables: each walk's trajectory, the loops and the radio map, as CSV (one header
//! constant per file, written with `csv::Writer`, so names are quoted where they must be) and the
//! radio map also as JSON.
use super::safe;
use crate::dataset::Dataset;
use crate::error::{Error, Result};
use crate::pipeline::PipelineResult;
use crate::stages::evaluate::ground_truth_at;
use crate::stages::loops::LoopKind;
use serde::Serialize;
use std::path::Path;

fn io(path: &Path) -> impl Fn(std::io::Error) -> Error + '_ {
    move |e| Error::io(path, e)
}

/// The columns of `trajectories/NAME.csv` (and, with `solver.marginals`, [`COVARIANCE_COLUMNS`]).
pub const TRAJECTORY_HEADER: [&str; 9] = [
    "t",
    "x",
    "y",
    "theta",
    "odometry_x",
    "odometry_y",
    "odometry_theta",
    "truth_x",
    "truth_y",
];

/// A node's position covariance, m^2, appended to its trajectory and radio-map rows with
/// `solver.marginals`.
pub const COVARIANCE_COLUMNS: [&str; 3] = ["cov_xx", "cov_xy", "cov_yy"];

/// The columns of `loops.csv`: every loop, track link and chain link.
/// `xy_variance` is the loop's own per-axis variance; `along_variance` and `across_variance` are the
/// graph's, along and across the first node's heading (its shape and its pair's share in them).
pub const LOOPS_HEADER: [&str; 10] = [
    "kind",
    "user_a",
    "t_a",
    "user_b",
    "t_b",
    "similarity",
    "xy_variance",
    "along_variance",
    "across_variance",
    "fitness",
];

/// The columns of `radio_map.csv`: one row per reading (and [`COVARIANCE_COLUMNS`] with
/// `solver.marginals`).
pub const RADIO_MAP_HEADER: [&str; 6] = ["user", "t", "x", "y", "bssid", "rss_dbm"];

/// A CSV file being written, its errors naming it.
struct Table<'a, W: std::io::Write> {
    path: &'a Path,
    w: csv::Writer<std::io::BufWriter<W>>,
}

impl<'a> Table<'a, std::fs::File> {
    fn create(path: &'a Path, header: &[&str], covariances: bool) -> Result<Self> {
        let file = std::fs::File::create(path).map_err(io(path))?;
        Table::on(file, path, header, covariances)
    }
}

impl<'a, W: std::io::Write> Table<'a, W> {
    fn on(sink: W, path: &'a Path, header: &[&str], covariances: bool) -> Result<Self> {
        let w = csv::WriterBuilder::new()
            .flexible(false)
            .from_writer(std::io::BufWriter::with_capacity(1 << 20, sink));
        let mut t = Table { path, w };
        let cov: &[&str] = if covariances {
            &COVARIANCE_COLUMNS
        } else {
            &[]
        };
        t.row(header.iter().chain(cov))?;
        Ok(t)
    }

    fn row<I, T>(&mut self, fields: I) -> Result<()>
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        self.w
            .write_record(fields)
            .map_err(|e| Error::Invalid(format!("{}: {e}", self.path.display())))
    }

    /// Flushes everything and gives the sink back.
    fn finish(self) -> Result<W> {
        let path = self.path;
        let buffered = self
            .w
            .into_inner()
            .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
        let mut sink = buffered
            .into_inner()
            .map_err(|e| Error::io(path, e.into_error()))?;
        sink.flush().map_err(io(path))?;
        Ok(sink)
    }
}

/// Node `k` of track `t`'s covariance `[xx, xy, yy]` as fields, with `solver.marginals`.
fn covariance_fields(r: &PipelineResult, t: usize, k: usize) -> Vec<String> {
    r.estimate
        .covariances
        .as_ref()
        .map_or(Vec::new(), |c| c[t][k].iter().map(f64::to_string).collect())
}

/// One CSV per walk: estimate, odometry and ground truth at every node; the walks localised on the map
/// too (with no waypoint under anchored starts, so no truth there).
pub(super) fn write_trajectories(r: &PipelineResult, ds: &Dataset, traj: &Path) -> Result<()> {
    let cov = r.estimate.covariances.is_some();
    for (t, tr) in r.motion.tracks.iter().enumerate() {
        let log = &ds.users[r.motion.user_of_track[t]];
        let path = traj.join(format!("{}.csv", safe(&tr.user)));
        let mut w = Table::create(&path, &TRAJECTORY_HEADER, cov)?;
        for (k, n) in tr.nodes.iter().enumerate() {
            let e = r.estimate.poses[t][k];
            let g = ground_truth_at(&log.ground_truth, n.t);
            let mut row: Vec<String> = [n.t, e.x, e.y, e.theta, n.pose.x, n.pose.y, n.pose.theta]
                .iter()
                .map(f64::to_string)
                .collect();
            row.push(g.map_or(String::new(), |g| g[0].to_string()));
            row.push(g.map_or(String::new(), |g| g[1].to_string()));
            row.extend(covariance_fields(r, t, k));
            w.row(&row)?;
        }
        w.finish()?;
    }
    // Walks placed on the map: not in the graph, so no marginal covariance (the radio map gives
    // unknown starts' the variance they joined the map with).
    for wk in &r.localized {
        let log = &ds.users[wk.user];
        let path = traj.join(format!("{}.csv", safe(&wk.track.user)));
        let mut w = Table::create(&path, &TRAJECTORY_HEADER, cov)?;
        for (n, e) in wk.track.nodes.iter().zip(&wk.placed.poses) {
            let g = ground_truth_at(&log.ground_truth, n.t);
            let mut row: Vec<String> = [n.t, e.x, e.y, e.theta, n.pose.x, n.pose.y, n.pose.theta]
                .iter()
                .map(f64::to_string)
                .collect();
            row.push(g.map_or(String::new(), |g| g[0].to_string()));
            row.push(g.map_or(String::new(), |g| g[1].to_string()));
            row.extend(std::iter::repeat_n(String::new(), if cov { 3 } else { 0 }));
            w.row(&row)?;
        }
        w.finish()?;
    }
    Ok(())
}

/// Every loop, track link and chain link: kind, the two ends, similarity, variance, ICP fitness.
pub(super) fn write_loops(r: &PipelineResult, path: &Path) -> Result<()> {
    let mut w = Table::create(path, &LOOPS_HEADER, false)?;
    for l in &r.loops.edges {
        let (ta, tb) = (&r.motion.tracks[l.a.track], &r.motion.tracks[l.b.track]);
        let kind = match l.kind {
            LoopKind::Fingerprint => "fingerprint",
            LoopKind::Turning => "turning",
        };
        w.row([
            kind.to_string(),
            ta.user.clone(),
            ta.nodes[l.a.node].t.to_string(),
            tb.user.clone(),
            tb.nodes[l.b.node].t.to_string(),
            l.similarity.to_string(),
            l.xy_variance.to_string(),
            (l.graph_variance() * l.shape[0]).to_string(),
            (l.graph_variance() * l.shape[1]).to_string(),
            l.fitness.map_or(String::new(), |f| f.to_string()),
        ])?;
    }
    for &(a, t, var) in &r.solve.links {
        let (ta, tb) = (&r.motion.tracks[a], &r.motion.tracks[t]);
        w.row([
            "track_link".to_string(),
            ta.user.clone(),
            ta.nodes[0].t.to_string(),
            tb.user.clone(),
            tb.nodes[0].t.to_string(),
            String::new(),
            var.to_string(),
            var.to_string(),
            var.to_string(),
            String::new(),
        ])?;
    }
    for c in &r.joins.chain {
        let (a, b) = (&r.motion.tracks[c.from], &r.motion.tracks[c.to]);
        w.row([
            "chain_link".to_string(),
            a.user.clone(),
            a.nodes[a.nodes.len() - 1].t.to_string(),
            b.user.clone(),
            b.nodes[0].t.to_string(),
            String::new(),
            (c.sigma * c.sigma).to_string(),
            (c.sigma * c.sigma).to_string(),
            (c.sigma * c.sigma).to_string(),
            String::new(),
        ])?;
    }
    w.finish().map(|_| ())
}

pub(super) fn write_radio_map(
    r: &PipelineResult,
    ds: &Dataset,
    dir: &Path,
    format: super::RadioMapFormat,
) -> Result<()> {
    use super::RadioMapFormat as F;
    let csv = || -> Result<()> {
        match format {
            F::Both | F::Csv => {
                let path = dir.join("radio_map.csv");
                let file = std::fs::File::create(&path).map_err(io(&path))?;
                write_radio_map_csv(r, ds, file, &path).map(|_| ())
            }
            F::CsvGz => {
                let path = dir.join("radio_map.csv.gz");
                let file = std::fs::File::create(&path).map_err(io(&path))?;
                let gz = flate2::write::GzEncoder::new(file, flate2::Compression::default());
                let gz = write_radio_map_csv(r, ds, gz, &path)?;
                gz.finish().map(|_| ()).map_err(io(&path))
            }
            F::Json | F::None => Ok(()),
        }
    };
    let json = || match format {
        F::Both | F::Json => write_radio_map_json(r, ds, &dir.join("radio_map.json")),
        _ => Ok(()),
    };
    // A crowd's map is gigabytes: both files are streamed, side by side.
    let (csv, json) = rayon::join(csv, json);
    csv.and(json)
}

/// One row per reading (all readings of each scan, not only those above theta_r).
fn write_radio_map_csv<W: std::io::Write>(
    r: &PipelineResult,
    ds: &Dataset,
    sink: W,
    path: &Path,
) -> Result<W> {
    let mut w = Table::on(
        sink,
        path,
        &RADIO_MAP_HEADER,
        r.estimate.covariances.is_some(),
    )?;
    let mut f = ryu::Buffer::new();
    let mut row: Vec<String> = Vec::new();
    for m in map_nodes(r, ds) {
        // The node's part of every row, formatted once.
        let node: Vec<String> = std::iter::once(m.user.to_string())
            .chain(
                [m.t, m.pose.x, m.pose.y]
                    .iter()
                    .map(|v| f.format(*v).to_string()),
            )
            .collect();
        let tail: Vec<String> = m.cov.iter().flatten().map(f64::to_string).collect();
        for rd in &m.scan.readings {
            row.clear();
            row.extend(node.iter().cloned());
            row.push(ds.bssids.name(rd.bssid).to_string());
            row.push(f.format(rd.rss_dbm).to_string());
            row.extend(tail.iter().cloned());
            w.row(&row)?;
        }
    }
    w.finish()
}

/// A node of the radio map: where a scan was taken, by whom, and (with `solver.marginals`) how
/// well that place is known.
struct MapNode<'a> {
    user: &'a str,
    t: f64,
    pose: rfslam_graph::variables::Pose2,
    cov: Option<[f64; 3]>,
    scan: &'a crate::dataset::Scan,
}

/// The radio map's nodes: every solved walk's, then under unknown starts the walks localised on
/// their map (placed there only when sure), at the variance they joined it with
/// (`start.placed_xy_variance`). Under anchored starts a localised walk may be unsure, so it stays
/// out.
fn map_nodes<'a>(r: &'a PipelineResult, ds: &'a Dataset) -> impl Iterator<Item = MapNode<'a>> {
    let solved = r.motion.tracks.iter().enumerate().flat_map(move |(t, tr)| {
        let log = &ds.users[r.motion.user_of_track[t]];
        tr.nodes.iter().enumerate().map(move |(k, n)| MapNode {
            user: &tr.user,
            t: n.t,
            pose: r.estimate.poses[t][k],
            cov: r.estimate.covariances.as_ref().map(|c| c[t][k]),
            scan: &log.scans[n.scan],
        })
    });
    let grown = r.setup.protocol == crate::config::StartProtocol::Unknown;
    let v = r.setup.config.start.placed_xy_variance;
    let cov = r.estimate.covariances.is_some().then_some([v, 0.0, v]);
    let localized = (r.localized.iter().filter(move |_| grown)).flat_map(move |w| {
        let log = &ds.users[w.user];
        (w.track.nodes.iter().zip(&w.placed.poses)).map(move |(n, p)| MapNode {
            user: &w.track.user,
            t: n.t,
            pose: *p,
            cov,
            scan: &log.scans[n.scan],
        })
    });
    solved.chain(localized)
}

fn write_radio_map_json(r: &PipelineResult, ds: &Dataset, path: &Path) -> Result<()> {
    #[derive(Serialize)]
    struct Entry<'a> {
        user: &'a str,
        t: f64,
        x: f64,
        y: f64,
        theta: f64,
        /// With `solver.marginals`: the position covariance `[xx, xy, yy]`, m^2.
        #[serde(skip_serializing_if = "Option::is_none")]
        cov: Option<[f64; 3]>,
        /// `[bssid index, rss dBm]`, all readings of the scan (not only those above theta_r).
        readings: Vec<(u32, f64)>,
    }
    #[derive(Serialize)]
    struct RadioMap<'a> {
        frame: &'static str,
        bssids: Vec<&'a str>,
        /// How the run read fingerprints from the readings (`rfslam localize` reads walks the same way).
        fingerprint: &'a crate::config::FingerprintConfig,
        fingerprints: Vec<Entry<'a>>,
    }
    let mut map = RadioMap {
        frame: super::report::frame_of(r.setup.protocol),
        fingerprint: &r.setup.config.fingerprint,
        bssids: (0..ds.bssids.len() as u32)
            .map(|i| ds.bssids.name(i))
            .collect(),
        fingerprints: Vec::new(),
    };
    for m in map_nodes(r, ds) {
        map.fingerprints.push(Entry {
            user: m.user,
            t: m.t,
            x: m.pose.x,
            y: m.pose.y,
            theta: m.pose.theta,
            cov: m.cov,
            readings: (m.scan.readings.iter())
                .map(|r| (r.bssid, r.rss_dbm))
                .collect(),
        });
    }
    use std::io::Write as _;
    let file = std::fs::File::create(path).map_err(io(path))?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    serde_json::to_writer(&mut w, &map).map_err(|e| Error::io(path, std::io::Error::other(e)))?;
    w.flush().map_err(io(path))
}
