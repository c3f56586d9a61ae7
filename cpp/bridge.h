// The Rust <-> C++ boundary of rfslam's Ceres backend: the whole graph crosses in one call as flat arrays.
#pragma once

#include "rust/cxx.h"

namespace rfslam {
namespace ffi {

struct CeresOptions;
struct CeresSummary;
struct LossSpec;

// Solves in place. `poses` holds 3 doubles per vertex; edge k joins `edge_from[k]` (-1 for a prior) to
// `edge_to[k]` with measurement `measurements[3k..3k+3]` and upper square-root information
// `sqrt_info[9k..9k+9]` (row-major); `edge_loss[k]` indexes `losses` (255: none). Throws
// `elimination_group` (empty, or one per vertex) becomes `linear_solver_ordering`. Throws
// std::invalid_argument / std::runtime_error on bad input or a Ceres failure; cxx turns them into Err.
CeresSummary solve_pose_graph_2d(rust::Slice<double> poses, rust::Slice<const uint8_t> fixed,
                                 rust::Slice<const int64_t> edge_from, rust::Slice<const uint32_t> edge_to,
                                 rust::Slice<const double> measurements, rust::Slice<const double> sqrt_info,
                                 rust::Slice<const uint8_t> edge_loss, rust::Slice<const LossSpec> losses,
                                 const CeresOptions& options, rust::Slice<const int32_t> elimination_group);

// The poses' marginal covariances at `poses` (same graph arrays as above): 9 row-major values per vertex
// into `covariances`, NaN for a fixed vertex. Throws std::runtime_error when J^T J is rank deficient.
void pose_graph_2d_covariances(rust::Slice<double> poses, rust::Slice<const uint8_t> fixed,
                               rust::Slice<const int64_t> edge_from, rust::Slice<const uint32_t> edge_to,
                               rust::Slice<const double> measurements, rust::Slice<const double> sqrt_info,
                               rust::Slice<const uint8_t> edge_loss, rust::Slice<const LossSpec> losses,
                               int32_t threads, rust::Slice<double> covariances);

}  // namespace ffi
}  // namespace rfslam
