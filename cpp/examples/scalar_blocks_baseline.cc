// A baseline in the structure of Ceres's own pose_graph_2d example, for speed comparisons: three scalar
// parameter blocks per pose (x, y, yaw), automatic differentiation, an angle manifold on the yaw, and
// SPARSE_NORMAL_CHOLESKY with Levenberg–Marquardt. Unlike that example it whitens residuals with the
// upper Cholesky factor and rotates the translation error by the measured angle, so it minimises the same
// g2o objective as rfslam and reaches the same optimum.
//
//   c++ -std=c++17 -O2 -I /usr/include/eigen3 cpp/examples/scalar_blocks_baseline.cc -lceres -lglog -o baseline
//   ./baseline graph.g2o [max_iterations]
#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <ceres/autodiff_manifold.h>
#include <ceres/ceres.h>

namespace {

template <typename T>
T Wrap(const T& a) {
  const T two_pi(2.0 * M_PI);
  return a - two_pi * ceres::floor((a + T(M_PI)) / two_pi);
}

struct AnglePlus {
  template <typename T>
  bool Plus(const T* x, const T* delta, T* out) const {
    *out = Wrap(*x + *delta);
    return true;
  }
  template <typename T>
  bool Minus(const T* y, const T* x, T* out) const {
    *out = Wrap(*y - *x);
    return true;
  }
};

struct Error {
  Error(double dx, double dy, double dth, const Eigen::Matrix3d& u) : dx(dx), dy(dy), dth(dth), u(u) {}
  template <typename T>
  bool operator()(const T* xa, const T* ya, const T* tha, const T* xb, const T* yb, const T* thb, T* r) const {
    const T c = ceres::cos(*tha), s = ceres::sin(*tha);
    const T ax = c * (*xb - *xa) + s * (*yb - *ya) - T(dx);
    const T ay = -s * (*xb - *xa) + c * (*yb - *ya) - T(dy);
    const T cz(std::cos(dth)), sz(std::sin(dth));
    const T e0 = cz * ax + sz * ay, e1 = -sz * ax + cz * ay, e2 = Wrap(*thb - *tha - T(dth));
    for (int i = 0; i < 3; ++i) r[i] = T(u(i, 0)) * e0 + T(u(i, 1)) * e1 + T(u(i, 2)) * e2;
    return true;
  }
  double dx, dy, dth;
  Eigen::Matrix3d u;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: " << argv[0] << " GRAPH.g2o [max_iterations]\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  if (!in) {
    std::cerr << argv[1] << ": cannot open\n";
    return 1;
  }
  std::map<long, std::array<double, 3>> poses;
  struct Edge { long i, j; double dx, dy, dth; Eigen::Matrix3d info; };
  std::vector<Edge> edges;
  std::string line, tag;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    if (!(s >> tag)) continue;
    if (tag == "VERTEX_SE2") {
      long id;
      std::array<double, 3> p;
      if (s >> id >> p[0] >> p[1] >> p[2]) poses[id] = p;
    } else if (tag == "EDGE_SE2") {
      Edge e;
      double u[6];
      if (s >> e.i >> e.j >> e.dx >> e.dy >> e.dth >> u[0] >> u[1] >> u[2] >> u[3] >> u[4] >> u[5]) {
        e.info << u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5];
        edges.push_back(e);
      }
    }
  }
  if (poses.empty()) {
    std::cerr << argv[1] << ": no VERTEX_SE2 lines (this baseline does not compose odometry)\n";
    return 1;
  }
  const auto start = std::chrono::steady_clock::now();
  ceres::Problem problem;
  ceres::Manifold* angle = new ceres::AutoDiffManifold<AnglePlus, 1, 1>;
  for (const Edge& e : edges) {
    auto a = poses.find(e.i), b = poses.find(e.j);
    if (a == poses.end() || b == poses.end()) continue;
    Eigen::LLT<Eigen::Matrix3d> llt(e.info);
    const Eigen::Matrix3d u = llt.matrixU();
    auto* cost = new ceres::AutoDiffCostFunction<Error, 3, 1, 1, 1, 1, 1, 1>(new Error(e.dx, e.dy, e.dth, u));
    problem.AddResidualBlock(cost, nullptr, &a->second[0], &a->second[1], &a->second[2], &b->second[0], &b->second[1],
                             &b->second[2]);
    problem.SetManifold(&a->second[2], angle);
    problem.SetManifold(&b->second[2], angle);
  }
  auto& first = poses.begin()->second;
  for (double& v : first) problem.SetParameterBlockConstant(&v);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  options.max_num_iterations = argc > 2 ? std::atoi(argv[2]) : 50;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout.precision(10);
  std::cout << "final_chi2 " << 2.0 * summary.final_cost << "\n";
  std::cout << "iterations " << summary.num_successful_steps + summary.num_unsuccessful_steps << "\n";
  std::cout << "solve_seconds " << summary.total_time_in_seconds << "\n";
  std::cout << "build_and_solve_seconds " << total << "\n";
  return summary.IsSolutionUsable() ? 0 : 1;
}
