//! The 3-D counterpart of LAGO, shared by every backend: chordal rotation initialisation (Martinez-Cantin
//! and Carlone et al., "Initialization techniques for 3D SLAM", ICRA 2015), then positions.
//!
//! Rotations first, relaxed from SO(3) to all 3x3 matrices: `min sum w ||Rj - Ri Rij||_F^2`, whose rows
//! decouple (`row_r(Rj)^T = Rij^T row_r(Ri)^T`), so one factorisation on the 3x3-block graph serves the
//! three rows. Each vertex's matrix is then projected to the nearest rotation (SVD). Positions next, with
//! the rotations held: g2o's translation error `Rz^T (Ri^T (tj - ti) - tz)` is linear in the positions,
//! so one more solve on the same graph is its minimum under the translation block of the information
//! (the block coupling translation and rotation errors is left out). `w` is the mean of the rotation
//! part's information diagonal.
use super::initialization::Assembler;
use super::SolverOptions;
use crate::graph::PoseGraph3;
use crate::linear::ordering::{amd_order, Analysis};
use crate::linear::{BlockPattern, FillOrdering, SparseCholesky};
use crate::variables::Pose3;
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Chordal rotations, then positions, for a graph whose every component is anchored, in the
/// minimiser's fill-reducing order (`analysis`; AMD without one).
pub(crate) fn chordal(
    graph: &PoseGraph3,
    options: &SolverOptions,
    analysis: Option<&Analysis>,
) -> Result<Vec<Pose3>, String> {
    let (pattern, block_of, free) = BlockPattern::of_free_poses(graph);
    let mut poses = graph.poses();
    if free.is_empty() {
        return Ok(poses);
    }
    let p3 = pattern.resized(3);
    let amd;
    let (ordering, blocks) = match analysis {
        Some(a) => (a.ordering, &a.blocks),
        None => {
            amd = amd_order(pattern.block_symbolic())?;
            (FillOrdering::Amd, &amd)
        }
    };
    let mut solver = SparseCholesky::with_blocks(p3.clone(), options.threads, ordering, blocks)?;

    // Rotations: the same matrix for the three rows, one right-hand side per row.
    let mut sys = Assembler::new(&p3);
    let mut rhs = [
        vec![0.0; p3.dim()],
        vec![0.0; p3.dim()],
        vec![0.0; p3.dim()],
    ];
    let rot = |p: &Pose3| p.q.to_rotation_matrix().into_inner();
    for e in graph.edges() {
        let m = e.information.matrix();
        let w = (m[(3, 3)] + m[(4, 4)] + m[(5, 5)]) / 3.0;
        let rz = rot(&e.measurement);
        let bi = e.from.and_then(|i| block_of[i]);
        let bj = block_of[e.to];
        match (e.from, bi, bj) {
            // Both free: e = x_j - Rz^T x_i.
            (Some(_), Some(a), Some(c)) => {
                add_identity(&mut sys, a, w);
                add_identity(&mut sys, c, w);
                for x in 0..3 {
                    for y in 0..3 {
                        sys.coupling(a, c, x, y, -w * rz[(x, y)])?;
                    }
                }
            }
            // Xi fixed: x_j = Rz^T x_i, known.
            (Some(i), None, Some(c)) => {
                add_identity(&mut sys, c, w);
                let target = rz.transpose() * rot(&poses[i]).transpose();
                add_rows(&mut rhs, c, w, &target);
            }
            // Xj fixed: x_i = Rz x_j.
            (Some(_), Some(a), None) => {
                add_identity(&mut sys, a, w);
                let target = rz * rot(&poses[e.to]).transpose();
                add_rows(&mut rhs, a, w, &target);
            }
            // A prior: Rj = Rz.
            (None, _, Some(c)) => {
                add_identity(&mut sys, c, w);
                add_rows(&mut rhs, c, w, &rz.transpose());
            }
            _ => {}
        }
    }
    for (r, x) in rhs.iter_mut().enumerate() {
        sys.solve_for(&mut solver, &format!("rotation row {r}"), x)?;
    }
    for (blk, &v) in free.iter().enumerate() {
        // Column r of `m` holds row r of the relaxed rotation.
        let m = Matrix3::from_fn(|k, r| rhs[r][3 * blk + k]);
        poses[v].q = nearest_rotation(&m.transpose())
            .ok_or("a relaxed rotation has no nearest rotation (its SVD failed)")?;
    }

    // Positions, rotations held.
    let mut sys = Assembler::new(&p3);
    for e in graph.edges() {
        let m = e.information.matrix();
        let omega = m.fixed_view::<3, 3>(0, 0).into_owned();
        let rz = rot(&e.measurement);
        let (w, c) = match e.from {
            Some(i) => {
                let ri = rot(&poses[i]);
                let a = ri * rz;
                (a * omega * a.transpose(), ri * e.measurement.t)
            }
            None => (rz * omega * rz.transpose(), e.measurement.t),
        };
        let bi = e.from.and_then(|i| block_of[i]);
        let bj = block_of[e.to];
        // e = tj - ti - c in the W metric; a fixed end (or the origin) moves to the right-hand side.
        let ti = e.from.map_or(Vector3::zeros(), |i| poses[i].t);
        let tj = poses[e.to].t;
        match (e.from, bi, bj) {
            (Some(_), Some(a), Some(b)) => {
                add_block(&mut sys, a, &w);
                add_block(&mut sys, b, &w);
                for x in 0..3 {
                    for y in 0..3 {
                        sys.coupling(a, b, x, y, -w[(x, y)])?;
                    }
                }
                add_rhs(&mut sys, b, &(w * c));
                add_rhs(&mut sys, a, &-(w * c));
            }
            (_, None, Some(b)) => {
                add_block(&mut sys, b, &w);
                add_rhs(&mut sys, b, &(w * (ti + c)));
            }
            (Some(_), Some(a), None) => {
                add_block(&mut sys, a, &w);
                add_rhs(&mut sys, a, &(w * (tj - c)));
            }
            _ => {}
        }
    }
    let mut t = sys.rhs.clone();
    sys.solve_for(&mut solver, "position", &mut t)?;
    for (blk, &v) in free.iter().enumerate() {
        poses[v].t = Vector3::new(t[3 * blk], t[3 * blk + 1], t[3 * blk + 2]);
    }
    Ok(poses)
}

fn add_identity(sys: &mut Assembler<'_>, a: u32, w: f64) {
    for k in 0..3 {
        sys.diagonal(a, k, k, w);
    }
}

fn add_block(sys: &mut Assembler<'_>, a: u32, w: &Matrix3<f64>) {
    for x in 0..3 {
        for y in x..3 {
            sys.diagonal(a, x, y, w[(x, y)]);
        }
    }
}

fn add_rhs(sys: &mut Assembler<'_>, a: u32, v: &Vector3<f64>) {
    for k in 0..3 {
        sys.rhs[3 * a as usize + k] += v[k];
    }
}

/// `w` times the target's columns (each one row of the rotation sought) into the rows' right-hand sides.
fn add_rows(rhs: &mut [Vec<f64>; 3], a: u32, w: f64, target_t: &Matrix3<f64>) {
    for (r, x) in rhs.iter_mut().enumerate() {
        for k in 0..3 {
            x[3 * a as usize + k] += w * target_t[(k, r)];
        }
    }
}

/// The rotation nearest to `m` in the Frobenius norm: `U diag(1, 1, det(U V^T)) V^T`. Scaled to unit
/// size first (the nearest rotation does not change), with a bounded SVD, so no input can overflow
/// or loop.
fn nearest_rotation(m: &Matrix3<f64>) -> Option<UnitQuaternion<f64>> {
    let size = m.amax();
    if !(size.is_finite() && size > 0.0) {
        return None;
    }
    let svd = (m / size).try_svd(true, true, f64::EPSILON, 100)?;
    let (u, v_t) = (svd.u?, svd.v_t?);
    let d = (u * v_t).determinant().signum();
    let r = u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * v_t;
    r.iter()
        .all(|x| x.is_finite())
        .then(|| UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r)))
}
