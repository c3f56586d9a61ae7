// rfslam's walkable-area residual for Ceres Solver (2.1 and later), header-only and independent of
// Rust: it keeps a planar pose block (x, y, theta) of pose_graph_2d.h in a floor plan's walkable area.
//
// The area comes as a distance field: on a regular grid, the distance (m) from each cell's centre to
// the nearest walkable cell's centre, 0 inside. rfslam writes it as `walkable_distance.txt` beside a run's outputs
// when a floor plan is used (docs/FLOOR_PLAN.md). The residual is
//
//   r = max(0, d(x, y)) / sigma,
//
// d the field interpolated bicubically (Keys' cubic convolution, Ceres's BiCubicInterpolator) at the
// pose's position: zero inside the area, the distance outside, with r^2 continuously differentiable.
// Beyond the grid the field holds its edge values (Ceres's Grid2D), so a pose far off the plan feels
// no pull; rfslam's grid reaches a cell and the plan's tolerance past the floor outline.
#ifndef RFSLAM_WALKABLE_AREA_H_
#define RFSLAM_WALKABLE_AREA_H_

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

namespace rfslam {

// A distance field: `distance[j * nx + i]` at the centre of cell (i, j), that is at
// (origin_x + (i + 0.5) cell, origin_y + (j + 0.5) cell).
struct WalkableDistanceField {
  double origin_x = 0.0;
  double origin_y = 0.0;
  double cell = 1.0;
  int nx = 0;
  int ny = 0;
  std::vector<double> distance;

  // The value of the cell holding (x, y), the nearest edge cell's beyond the grid.
  double At(double x, double y) const {
    int i = static_cast<int>(std::floor((x - origin_x) / cell));
    int j = static_cast<int>(std::floor((y - origin_y) / cell));
    i = std::min(std::max(i, 0), nx - 1);
    j = std::min(std::max(j, 0), ny - 1);
    return distance[static_cast<size_t>(j) * nx + i];
  }
};

// Reads rfslam's `walkable_distance.txt`: comment lines (#), the line `rfslam-walkable-distance 1`,
// the line `origin_x origin_y cell nx ny`, then ny rows of nx distances (row j at increasing y).
// Throws std::runtime_error naming the file and line of the first problem.
inline WalkableDistanceField ReadWalkableDistanceField(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open");
  WalkableDistanceField f;
  std::string line;
  int lineno = 0;
  int stage = 0;  // 0: the format line, 1: the grid line, 2: the rows.
  auto fail = [&](const std::string& what) {
    throw std::runtime_error(path + ":" + std::to_string(lineno) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream s(line);
    if (stage == 0) {
      std::string tag;
      int version = 0;
      if (!(s >> tag >> version) || tag != "rfslam-walkable-distance" || version != 1)
        fail("expected `rfslam-walkable-distance 1`");
      stage = 1;
    } else if (stage == 1) {
      if (!(s >> f.origin_x >> f.origin_y >> f.cell >> f.nx >> f.ny))
        fail("expected `origin_x origin_y cell nx ny`");
      if (!(std::isfinite(f.origin_x) && std::isfinite(f.origin_y) && f.cell > 0.0 &&
            std::isfinite(f.cell) && f.nx > 0 && f.ny > 0 && f.nx <= 100000 && f.ny <= 100000))
        fail("the grid needs a positive cell and 1 to 100000 cells each way");
      f.distance.reserve(static_cast<size_t>(f.nx) * f.ny);
      stage = 2;
    } else {
      if (f.distance.size() == static_cast<size_t>(f.nx) * f.ny) fail("more rows than ny");
      for (int i = 0; i < f.nx; ++i) {
        double d;
        if (!(s >> d) || !std::isfinite(d) || d < 0.0)
          fail("row " + std::to_string(f.distance.size() / f.nx) + " needs " + std::to_string(f.nx) +
               " distances, finite and not negative");
        f.distance.push_back(d);
      }
      std::string extra;
      if (s >> extra) fail("more than nx distances in a row");
    }
  }
  if (stage < 2) fail("no grid");
  if (f.distance.size() != static_cast<size_t>(f.nx) * f.ny)
    fail("fewer rows than ny (" + std::to_string(f.distance.size() / f.nx) + " of " +
         std::to_string(f.ny) + ")");
  return f;
}

// The field ready for residuals: owns the values, the grid and the interpolator. Keep it alive, and
// unmoved, while a problem holds its residuals.
class WalkableArea {
 public:
  explicit WalkableArea(WalkableDistanceField field) : field_(std::move(field)) {
    if (field_.nx <= 0 || field_.ny <= 0 || field_.distance.size() != size_t(field_.nx) * field_.ny)
      throw std::invalid_argument("walkable area: the field's size does not match nx x ny");
    grid_ = std::make_unique<Grid>(field_.distance.data(), 0, field_.ny, 0, field_.nx);
    interpolator_ = std::make_unique<Interpolator>(*grid_);
  }
  WalkableArea(const WalkableArea&) = delete;
  WalkableArea& operator=(const WalkableArea&) = delete;

  const WalkableDistanceField& field() const { return field_; }

  // d at (x, y): the grid's row and column coordinates are the cell centres'.
  template <typename T>
  void Distance(const T& x, const T& y, T* d) const {
    const T col = (x - field_.origin_x) / field_.cell - 0.5;
    const T row = (y - field_.origin_y) / field_.cell - 0.5;
    interpolator_->Evaluate(row, col, d);
  }

 private:
  using Grid = ceres::Grid2D<double, 1>;
  using Interpolator = ceres::BiCubicInterpolator<Grid>;
  WalkableDistanceField field_;
  std::unique_ptr<Grid> grid_;
  std::unique_ptr<Interpolator> interpolator_;
};

// r = max(0, d(x, y)) / sigma on a pose block (x, y, theta); the heading is untouched.
class WalkableAreaError {
 public:
  WalkableAreaError(const WalkableArea& area, double sigma) : area_(area), inv_sigma_(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    T d;
    area_.Distance(pose[0], pose[1], &d);
    residual[0] = d > T(0.0) ? d * inv_sigma_ : T(0.0);
    return true;
  }

  static ceres::CostFunction* Create(const WalkableArea& area, double sigma) {
    return new ceres::AutoDiffCostFunction<WalkableAreaError, 1, 3>(new WalkableAreaError(area, sigma));
  }

 private:
  const WalkableArea& area_;
  double inv_sigma_;
};

// Adds the residual on `pose` (x, y, theta). Throws std::invalid_argument for a sigma that is not
// positive and finite.
inline ceres::ResidualBlockId AddWalkableAreaResidual(ceres::Problem* problem, const WalkableArea& area,
                                                     double* pose, double sigma) {
  if (!(sigma > 0.0 && std::isfinite(sigma)))
    throw std::invalid_argument("walkable area: sigma must be positive and finite");
  return problem->AddResidualBlock(WalkableAreaError::Create(area, sigma), nullptr, pose);
}

}  // namespace rfslam

#endif  // RFSLAM_WALKABLE_AREA_H_
