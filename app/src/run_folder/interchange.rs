//! What a run writes for other tools: the pose graph before and after the solve in g2o, with the edge
//! and vertex sidecars that say what g2o cannot (each edge's group and loss, each vertex's user and
//! time), and every trajectory in TUM's format for evo.
use crate::dataset::{Dataset, UserLog};
use crate::error::{Error, Result};
use crate::pipeline::PipelineResult;
use crate::stages::evaluate::ground_truth_at;
use crate::stages::motion::Track;
use rfslam_graph::variables::Pose2;
use std::path::Path;

/// The columns of `graph_vertices.csv`.
pub const VERTICES_HEADER: [&str; 4] = ["vertex", "user", "node", "t"];

/// `graph.g2o` (solved, its gauge fixed), `graph_initial.g2o` (the initial guess the solve started
/// from, every edge), `graph_edges.csv` (with each edge's final weight) and `graph_vertices.csv`.
pub(super) fn write_graphs(r: &PipelineResult, dir: &Path) -> Result<()> {
    let mut solved = r.solve.graph.clone();
    solved.set_poses(&r.solve.solution.poses);
    for id in &r.solve.solution.summary.gauge_fixed {
        let _ = solved.set_fixed(*id, true);
    }
    rfslam_graph::io::write_g2o(&solved, &dir.join("graph.g2o"))?;
    rfslam_graph::io::write_g2o(&r.solve.graph, &dir.join("graph_initial.g2o"))?;
    let policy = crate::pipeline::solver_options(&r.setup.config).robust;
    // With a robust loss, each edge's final weight too (below 0.1: the solve rejected it).
    rfslam_graph::io::edges::write_weighted_edges_csv(
        &r.solve.graph,
        &policy,
        &r.solve.solution.summary.edge_weights,
        &dir.join("graph_edges.csv"),
    )?;
    let path = dir.join("graph_vertices.csv");
    let mut w = csv_writer(&path)?;
    record(&mut w, &path, VERTICES_HEADER)?;
    let ids = r.solve.graph.vertices();
    for (t, tr) in r.motion.tracks.iter().enumerate() {
        for (k, n) in tr.nodes.iter().enumerate() {
            let id = ids[r.solve.first_vertex[t] + k].id;
            record(
                &mut w,
                &path,
                [
                    id.to_string(),
                    tr.user.clone(),
                    k.to_string(),
                    n.t.to_string(),
                ],
            )?;
        }
    }
    flush(w, &path)
}

/// Per walk, `NAME.tum` (the estimate), `NAME.odometry.tum` and, where there is ground truth,
/// `NAME.truth.tum` (the truth interpolated at the nodes' times, so that evo associates it with the
/// estimate node for node; its orientation is the identity, since the truth has positions only).
pub(super) fn write_tum(r: &PipelineResult, ds: &Dataset, traj: &Path) -> Result<()> {
    for (t, tr) in r.motion.tracks.iter().enumerate() {
        let name = super::safe(&tr.user);
        let times: Vec<f64> = tr.nodes.iter().map(|n| n.t).collect();
        let odometry: Vec<Pose2> = tr.nodes.iter().map(|n| n.pose).collect();
        write_tum_file(
            &traj.join(format!("{name}.tum")),
            &times,
            &r.estimate.poses[t],
        )?;
        write_tum_file(
            &traj.join(format!("{name}.odometry.tum")),
            &times,
            &odometry,
        )?;
        write_truth(traj, &name, &ds.users[r.motion.user_of_track[t]], tr)?;
    }
    for w in &r.localized {
        let name = super::safe(&w.track.user);
        let times: Vec<f64> = w.track.nodes.iter().map(|n| n.t).collect();
        write_tum_file(&traj.join(format!("{name}.tum")), &times, &w.placed.poses)?;
        let odometry: Vec<Pose2> = w.track.nodes.iter().map(|n| n.pose).collect();
        write_tum_file(
            &traj.join(format!("{name}.odometry.tum")),
            &times,
            &odometry,
        )?;
        write_truth(traj, &name, &ds.users[w.user], &w.track)?;
    }
    Ok(())
}

/// `NAME.truth.tum`: the ground truth at the track's nodes, where the log has some.
fn write_truth(traj: &Path, name: &str, log: &UserLog, tr: &Track) -> Result<()> {
    let truth: Vec<(f64, Pose2)> = (tr.nodes.iter())
        .filter_map(|n| {
            ground_truth_at(&log.ground_truth, n.t).map(|g| (n.t, Pose2::new(g[0], g[1], 0.0)))
        })
        .collect();
    if !truth.is_empty() {
        let (times, poses): (Vec<f64>, Vec<Pose2>) = truth.into_iter().unzip();
        write_tum_file(&traj.join(format!("{name}.truth.tum")), &times, &poses)?;
    }
    Ok(())
}

/// TUM's `timestamp tx ty tz qx qy qz qw`, space-separated, one pose a line: z = 0 and the yaw as a
/// rotation about z.
pub fn tum_lines(times: &[f64], poses: &[Pose2]) -> String {
    let mut s = String::new();
    for (t, p) in times.iter().zip(poses) {
        let (qz, qw) = (0.5 * p.theta).sin_cos();
        s += &format!("{t} {} {} 0 0 0 {qz} {qw}\n", p.x, p.y);
    }
    s
}

fn write_tum_file(path: &Path, times: &[f64], poses: &[Pose2]) -> Result<()> {
    std::fs::write(path, tum_lines(times, poses)).map_err(|e| Error::io(path, e))
}

fn csv_writer(path: &Path) -> Result<csv::Writer<std::fs::File>> {
    csv::Writer::from_path(path).map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))
}

fn record<I, T>(w: &mut csv::Writer<std::fs::File>, path: &Path, fields: I) -> Result<()>
where
    I: IntoIterator<Item = T>,
    T: AsRef<[u8]>,
{
    w.write_record(fields)
        .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))
}

fn flush(mut w: csv::Writer<std::fs::File>, path: &Path) -> Result<()> {
    w.flush().map_err(|e| Error::io(path, e))
}

/// TUM lines back: `(t, pose)` per line; for tests and readers of a run folder.
pub fn read_tum(text: &str) -> std::result::Result<Vec<(f64, Pose2)>, String> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|(i, l)| {
            let f: Vec<f64> = l
                .split_whitespace()
                .map(|v| {
                    v.parse::<f64>()
                        .map_err(|_| format!("line {}: {v:?} is not a number", i + 1))
                })
                .collect::<std::result::Result<_, _>>()?;
            if f.len() != 8 {
                return Err(format!("line {}: {} fields, TUM has 8", i + 1, f.len()));
            }
            let yaw = 2.0 * f[6].atan2(f[7]);
            Ok((
                f[0],
                Pose2::new(f[1], f[2], rfslam_graph::variables::wrap_angle(yaw)),
            ))
        })
        .collect()
}
