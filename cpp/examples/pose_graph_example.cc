// Using rfslam's 2D pose-graph residuals in a plain C++ Ceres program, without Rust.
//
//   c++ -std=c++17 -O2 -I cpp -I /usr/include/eigen3 cpp/examples/pose_graph_example.cc \
//       -lceres -lglog -o pose_graph_example
//   ./pose_graph_example graph.g2o [walkable_distance.txt [SIGMA]]
//
// Reads VERTEX_SE2 / EDGE_SE2 lines, holds the first vertex fixed, solves with Levenberg–Marquardt on
// SuiteSparse and prints the g2o chi2 before and after. With a floor plan's distance field (rfslam
// writes walkable_distance.txt with --floor-plan), every vertex also gets the walkable-area residual
// (walkable_area.h, SIGMA metres, 0.1 by default), and the share of vertices inside is printed before
// and after.
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>

#include "rfslam/pose_graph_2d.h"
#include "rfslam/walkable_area.h"

int main(int argc, char** argv) {
  if (argc < 2 || argc > 4) {
    std::cerr << "usage: " << argv[0] << " GRAPH.g2o [WALKABLE_DISTANCE.txt [SIGMA]]\n";
    return 2;
  }
  std::ifstream in(argv[1]);
  if (!in) {
    std::cerr << argv[1] << ": cannot open\n";
    return 1;
  }
  std::map<long, std::array<double, 3>> poses;  // std::map: stable addresses for Ceres.
  struct Edge {
    long i, j;
    Eigen::Vector3d z;
    Eigen::Matrix3d info;
  };
  std::vector<Edge> edges;
  std::string line;
  int lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    std::istringstream s(line);
    std::string tag;
    if (!(s >> tag) || tag[0] == '#') continue;
    if (tag == "VERTEX_SE2") {
      long id;
      std::array<double, 3> p;
      if (!(s >> id >> p[0] >> p[1] >> p[2])) {
        std::cerr << argv[1] << ":" << lineno << ": malformed VERTEX_SE2\n";
        return 1;
      }
      poses[id] = p;
    } else if (tag == "EDGE_SE2") {
      Edge e;
      double u[6];
      if (!(s >> e.i >> e.j >> e.z[0] >> e.z[1] >> e.z[2] >> u[0] >> u[1] >> u[2] >> u[3] >> u[4] >> u[5])) {
        std::cerr << argv[1] << ":" << lineno << ": malformed EDGE_SE2\n";
        return 1;
      }
      e.info << u[0], u[1], u[2], u[1], u[3], u[4], u[2], u[4], u[5];
      edges.push_back(e);
    }
  }
  if (poses.empty()) {
    std::cerr << argv[1] << ": no VERTEX_SE2 lines\n";
    return 1;
  }

  rfslam::Pose2Manifold manifold;  // Outlives the problem; the problem does not own it.
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  try {
    for (const Edge& e : edges) {
      auto pi = poses.find(e.i), pj = poses.find(e.j);
      if (pi == poses.end() || pj == poses.end()) {
        std::cerr << argv[1] << ": edge " << e.i << " -> " << e.j << " refers to an unknown vertex\n";
        return 1;
      }
      rfslam::AddRelativePose2Edge(&problem, pi->second.data(), pj->second.data(), e.z, e.info, nullptr,
                                   &manifold);
    }
  } catch (const std::exception& ex) {
    std::cerr << argv[1] << ": " << ex.what() << "\n";
    return 1;
  }
  problem.SetParameterBlockConstant(poses.begin()->second.data());
  std::unique_ptr<rfslam::WalkableArea> area;
  auto inside = [&]() {
    int n = 0;
    for (const auto& p : poses) n += area->field().At(p.second[0], p.second[1]) <= 0.0;
    return static_cast<double>(n) / poses.size();
  };
  if (argc >= 3) {
    try {
      area = std::make_unique<rfslam::WalkableArea>(rfslam::ReadWalkableDistanceField(argv[2]));
      const double sigma = argc == 4 ? std::stod(argv[3]) : 0.1;
      for (auto& p : poses) rfslam::AddWalkableAreaResidual(&problem, *area, p.second.data(), sigma);
    } catch (const std::exception& ex) {
      std::cerr << ex.what() << "\n";
      return 1;
    }
    std::cout << "inside_before " << inside() << "\n";
  }

  ceres::Solver::Options options;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  std::cout << summary.BriefReport() << "\n";
  std::cout.precision(17);
  std::cout << "initial_chi2 " << 2.0 * summary.initial_cost << "\n";
  std::cout << "final_chi2 " << 2.0 * summary.final_cost << "\n";
  std::cout << "iterations " << summary.num_successful_steps + summary.num_unsuccessful_steps << "\n";
  if (area) std::cout << "inside_after " << inside() << "\n";
  return summary.IsSolutionUsable() ? 0 : 1;
}
