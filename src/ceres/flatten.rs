//! The graph as the bridge's flat arrays: poses, edges, square-root informations and one loss object
//! per distinct loss.
use super::ffi;
use crate::error::{Error, Result};
use crate::graph::{PoseGraph, PoseGraph3};
use crate::optimizers::SolverOptions;
use crate::robust::RobustLoss;
use crate::variables::Pose;

/// One loss object per distinct loss the groups use (the first is the trivial loss), and each
/// group's index into them.
fn loss_table<P: Pose>(
    graph: &PoseGraph<P>,
    options: &SolverOptions,
) -> Result<(Vec<ffi::LossSpec>, Vec<u32>)> {
    if graph.vertices().len() > u32::MAX as usize || graph.edges().len() > u32::MAX as usize {
        return Err(Error::Invalid(
            "too large a graph for the Ceres backend".into(),
        ));
    }
    let mut losses = vec![ffi::LossSpec {
        kind: ffi::LossKind::Trivial,
        scale: 1.0,
    }];
    let mut loss_index = Vec::with_capacity(graph.groups().len());
    for loss in options.robust.per_group(graph) {
        let spec = match loss {
            Some(RobustLoss::Huber(a)) => (ffi::LossKind::Huber, a),
            Some(RobustLoss::Cauchy(a)) => (ffi::LossKind::Cauchy, a),
            Some(RobustLoss::Dcs(phi)) => (ffi::LossKind::Dcs, phi),
            Some(l @ (RobustLoss::GncTls(_) | RobustLoss::GncGm(_))) => {
                return Err(crate::optimizers::gnc_outside_solve(l))
            }
            // A policy gives the trivial loss as none.
            Some(RobustLoss::Trivial) | None => (ffi::LossKind::Trivial, 1.0),
        };
        let at = losses
            .iter()
            .position(|l| l.kind == spec.0 && l.scale.to_bits() == spec.1.to_bits())
            .unwrap_or_else(|| {
                losses.push(ffi::LossSpec {
                    kind: spec.0,
                    scale: spec.1,
                });
                losses.len() - 1
            });
        loss_index.push(at as u32);
    }
    Ok((losses, loss_index))
}

/// Every array of a flat graph, whatever its dimension.
struct Flat {
    poses: Vec<f64>,
    fixed: Vec<bool>,
    edge_is_prior: Vec<bool>,
    edge_from: Vec<u32>,
    edge_to: Vec<u32>,
    measurements: Vec<f64>,
    sqrt_info: Vec<f64>,
    edge_loss: Vec<u32>,
    losses: Vec<ffi::LossSpec>,
}

/// The flat arrays, each pose and measurement as `values`, each information as the row-major
/// entries of its upper square root.
fn flat<P: Pose, const N: usize, const D: usize>(
    graph: &PoseGraph<P>,
    options: &SolverOptions,
    values: impl Fn(&P) -> [f64; N],
    sqrt: impl Fn(&P::Information) -> nalgebra::SMatrix<f64, D, D>,
) -> Result<Flat> {
    let (losses, loss_index) = loss_table(graph, options)?;
    let m = graph.edges().len();
    let mut f = Flat {
        poses: graph
            .vertices()
            .iter()
            .flat_map(|v| values(&v.pose))
            .collect(),
        fixed: graph.vertices().iter().map(|v| v.fixed).collect(),
        edge_is_prior: Vec::with_capacity(m),
        edge_from: Vec::with_capacity(m),
        edge_to: Vec::with_capacity(m),
        measurements: Vec::with_capacity(N * m),
        sqrt_info: Vec::with_capacity(D * D * m),
        edge_loss: Vec::with_capacity(m),
        losses,
    };
    for e in graph.edges() {
        f.edge_is_prior.push(e.from.is_none());
        f.edge_from.push(e.from.unwrap_or(0) as u32);
        f.edge_to.push(e.to as u32);
        f.measurements.extend(values(&e.measurement));
        let u = sqrt(&e.information);
        for r in 0..D {
            for c in 0..D {
                f.sqrt_info.push(u[(r, c)]);
            }
        }
        f.edge_loss.push(loss_index[e.group.index()]);
    }
    Ok(f)
}

pub(super) fn flatten(graph: &PoseGraph, options: &SolverOptions) -> Result<ffi::Graph2d> {
    let f = flat(graph, options, |p| p.to_array(), |i| *i.sqrt_upper())?;
    Ok(ffi::Graph2d {
        poses: f.poses,
        fixed: f.fixed,
        edge_is_prior: f.edge_is_prior,
        edge_from: f.edge_from,
        edge_to: f.edge_to,
        measurements: f.measurements,
        sqrt_info: f.sqrt_info,
        edge_loss: f.edge_loss,
        losses: f.losses,
    })
}

pub(super) fn flatten3(graph: &PoseGraph3, options: &SolverOptions) -> Result<ffi::Graph3d> {
    let f = flat(graph, options, |p| p.to_xyz_quat(), |i| *i.sqrt_upper())?;
    Ok(ffi::Graph3d {
        poses: f.poses,
        fixed: f.fixed,
        edge_is_prior: f.edge_is_prior,
        edge_from: f.edge_from,
        edge_to: f.edge_to,
        measurements: f.measurements,
        sqrt_info: f.sqrt_info,
        edge_loss: f.edge_loss,
        losses: f.losses,
    })
}
