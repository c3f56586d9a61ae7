// The Rust <-> C++ boundary of rfslam's Ceres backend: the whole graph crosses in one call as one
// struct of flat arrays (Graph2d, shared with Rust through cxx, as are the enums of every choice).
#pragma once

#include "rust/cxx.h"

namespace rfslam {
namespace ffi {

struct CeresOptions;
struct CeresSummary;
struct Graph2d;
struct Graph3d;

// Solves `graph` in place (its poses). `elimination_group` (empty, or one per vertex) becomes
// `linear_solver_ordering`. Throws std::invalid_argument / std::runtime_error on bad input or a Ceres
// failure; cxx turns them into Err.
CeresSummary solve_pose_graph_2d(Graph2d& graph, const CeresOptions& options,
                                 rust::Slice<const int32_t> elimination_group);

// The same for a 3-D graph: 7 pose values per vertex (x y z qx qy qz qw), g2o's EDGE_SE3:QUAT residual.
CeresSummary solve_pose_graph_3d(Graph3d& graph, const CeresOptions& options,
                                 rust::Slice<const int32_t> elimination_group);

// The poses' marginal covariances at `graph`'s poses: 9 row-major values per vertex into
// `covariances`, NaN for a fixed vertex. Throws std::runtime_error when J^T J is rank deficient.
void pose_graph_2d_covariances(Graph2d& graph, int32_t threads, rust::Slice<double> covariances);

}  // namespace ffi
}  // namespace rfslam
