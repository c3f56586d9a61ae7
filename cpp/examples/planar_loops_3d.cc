// rfslam's planar WiFi loops on a phone's drifting 3D visual-inertial trajectory.
//
//   c++ -std=c++17 -O2 -I cpp -I /usr/include/eigen3 cpp/examples/planar_loops_3d.cc \
//       -lceres -lglog -o planar_loops_3d
//
// A person walks a 40 m x 20 m corridor loop twice, phone held at z ~ 1.4 m. The 3D odometry has
// small noise and a yaw drift bias; a few WiFi loops say "the same place" (5 m std, heading free)
// between the two passes. Deterministic: a fixed-seed std::mt19937 with our own normal draws.
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <utility>
#include <vector>

#include "rfslam/pose_graph_3d.h"

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kLap = 120;  // Poses per lap: one a metre round a 120 m perimeter.
constexpr double kLength = 40.0, kWidth = 20.0;

using Block = std::array<double, 7>;  // [x, y, z, qx, qy, qz, qw]

struct Pose {
  Eigen::Vector3d t;
  Eigen::Quaterniond q;
  Pose operator*(const Pose& o) const { return {t + q * o.t, q * o.q}; }
  Pose Inverse() const { return {-(q.conjugate() * t), q.conjugate()}; }
  Block ToBlock() const { return {t[0], t[1], t[2], q.x(), q.y(), q.z(), q.w()}; }
};

// Standard normal draws from std::mt19937's exactly specified 32-bit output (Box–Muller).
class Normal {
 public:
  explicit Normal(std::uint32_t seed) : g_(seed) {}
  double operator()() {
    const double u1 = (static_cast<double>(g_()) + 0.5) / 4294967296.0;
    const double u2 = (static_cast<double>(g_()) + 0.5) / 4294967296.0;
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }

 private:
  std::mt19937 g_;
};

// The true pose k: s metres along the rectangle, heading along the side, small roll, pitch and bob.
Pose Truth(int k) {
  const double s = k % kLap;
  double x, y, yaw;
  if (s < kLength) {
    x = s, y = 0.0, yaw = 0.0;
  } else if (s < kLength + kWidth) {
    x = kLength, y = s - kLength, yaw = 0.5 * kPi;
  } else if (s < 2 * kLength + kWidth) {
    x = kLength - (s - kLength - kWidth), y = kWidth, yaw = kPi;
  } else {
    x = 0.0, y = kWidth - (s - 2 * kLength - kWidth), yaw = -0.5 * kPi;
  }
  const double roll = 0.03 * std::sin(0.7 * k), pitch = 0.05 * std::sin(0.3 * k);
  const Eigen::Quaterniond q = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                               Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX());
  return {Eigen::Vector3d(x, y, 1.4 + 0.02 * std::sin(1.9 * k)), q};
}

double Horizontal(const Block& a, const Block& b) { return std::hypot(a[0] - b[0], a[1] - b[1]); }

struct Metrics {
  double gap, rmse;
};

Metrics Measure(const std::vector<Block>& est, const std::vector<Block>& truth,
                const std::vector<std::pair<int, int>>& loops) {
  double gap = 0.0, sq = 0.0;
  for (const auto& [i, j] : loops) gap += Horizontal(est[i], est[j]);  // The truth's gap is 0.
  for (size_t k = 0; k < est.size(); ++k) sq += std::pow(Horizontal(est[k], truth[k]), 2);
  return {gap / loops.size(), std::sqrt(sq / est.size())};
}

}  // namespace

int main() {
  const int n = 2 * kLap + 1;  // Two laps, back at the start.
  std::vector<Pose> truth;
  for (int k = 0; k < n; ++k) truth.push_back(Truth(k));

  // Odometry: the true relative pose, then translation noise (3 cm) and a rotation perturbation
  // (roll/pitch 0.3 deg, yaw 0.6 deg noise plus a 0.29 deg a step yaw bias: ~34 deg a lap).
  Normal normal(20240611u);
  rfslam::Pose3Manifold manifold;
  std::vector<Pose> odometry;
  for (int k = 0; k + 1 < n; ++k) {
    const Block z = (truth[k].Inverse() * truth[k + 1]).ToBlock();
    const double d[6] = {0.03 * normal(), 0.03 * normal(), 0.03 * normal(),
                         0.005 * normal(), 0.005 * normal(), 0.01 * normal() + 0.005};
    Block zn;
    manifold.Plus(z.data(), d, zn.data());
    odometry.push_back({Eigen::Vector3d(zn[0], zn[1], zn[2]), Eigen::Quaterniond(zn[6], zn[3], zn[4], zn[5])});
  }
  // g2o's rotation error is vec(q) ~ angle / 2: information 1 / (std / 2)^2. Yaw is unobservable for
  // a VIO, so its stated std (0.02 rad) is looser than roll and pitch (0.005 rad).
  Eigen::Matrix<double, 6, 1> odo_diag;
  odo_diag << 1 / 9e-4, 1 / 9e-4, 1 / 9e-4, 1 / 6.25e-6, 1 / 6.25e-6, 1 / 1e-4;
  const Eigen::Matrix<double, 6, 6> odo_info = odo_diag.asDiagonal();

  // Dead reckoning from the true start: also the optimum without loops.
  std::vector<Block> truth_blocks, est;
  Pose p = truth[0];
  for (int k = 0; k < n; ++k) {
    truth_blocks.push_back(truth[k].ToBlock());
    est.push_back(p.ToBlock());
    if (k + 1 < n) p = p * odometry[k];
  }
  std::vector<std::pair<int, int>> loops;
  for (int k = 0; k < kLap; k += 20) loops.push_back({k, k + kLap});  // Six places, both passes.
  const Metrics before = Measure(est, truth_blocks, loops);

  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  try {
    for (int k = 0; k + 1 < n; ++k) {
      rfslam::AddRelativePose3Edge(&problem, est[k].data(), est[k + 1].data(), odometry[k].t, odometry[k].q,
                                   odo_info, nullptr, &manifold);
    }
    // rfslam's WiFi loop: same place, ~5 m std, heading left free.
    const Eigen::Matrix3d loop_info = Eigen::Vector3d(1.0 / 25, 1.0 / 25, 1e-6).asDiagonal();
    for (const auto& [i, j] : loops) {
      rfslam::AddPlanarPose3Edge(&problem, est[i].data(), est[j].data(), Eigen::Vector3d::Zero(), loop_info,
                                 nullptr, &manifold);
    }
    // The planar anchor (x, y, yaw) at the start: 0.1 m, 0.01 rad.
    const Eigen::Matrix3d anchor_info = Eigen::Vector3d(100.0, 100.0, 1e4).asDiagonal();
    rfslam::AddPlanarPose3Prior(&problem, est[0].data(), Eigen::Vector3d(0.0, 0.0, 0.0), anchor_info, nullptr,
                                &manifold);
    // The planar edges leave z, roll and pitch of the whole trajectory free: a weak 3D prior fixes them.
    Eigen::Matrix<double, 6, 1> gauge;
    gauge << 1e-6, 1e-6, 100.0, 1e4, 1e4, 1e-6;
    rfslam::AddPose3Prior(&problem, est[0].data(), truth[0].t, truth[0].q,
                          Eigen::Matrix<double, 6, 6>(gauge.asDiagonal()), nullptr, &manifold);
  } catch (const std::invalid_argument& ex) {
    std::fprintf(stderr, "planar_loops_3d: %s\n", ex.what());
    return 1;
  }

  ceres::Solver::Options options;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const Metrics after = Measure(est, truth_blocks, loops);

  std::printf("Poses: %d, loops: %zu\n", n, loops.size());
  std::printf("Initial chi2: %.9g\n", 2.0 * summary.initial_cost);
  std::printf("Final chi2: %.9g\n", 2.0 * summary.final_cost);
  std::printf("Iterations: %d\n", summary.num_successful_steps + summary.num_unsuccessful_steps);
  std::printf("Loop gap before: %.3f m\n", before.gap);
  std::printf("Loop gap after: %.3f m\n", after.gap);
  std::printf("Planar RMSE before: %.3f m\n", before.rmse);
  std::printf("Planar RMSE after: %.3f m\n", after.rmse);
  return summary.IsSolutionUsable() ? 0 : 1;
}
