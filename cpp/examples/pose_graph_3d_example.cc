// Using rfslam's 3D pose-graph residuals in a plain C++ Ceres program, without Rust.
//
//   c++ -std=c++17 -O2 -I cpp -I /usr/include/eigen3 cpp/examples/pose_graph_3d_example.cc \
//       -lceres -lglog -o pose_graph_3d_example
//   ./pose_graph_3d_example graph.g2o
//
// Reads VERTEX_SE3:QUAT / EDGE_SE3:QUAT / FIX lines, holds the FIX vertices (or the file's first vertex)
// fixed, solves with Levenberg–Marquardt from the file's vertices and prints g2o's chi2 before and after.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "rfslam/pose_graph_3d.h"

namespace {

struct Edge {
  long i, j;
  Eigen::Vector3d t;
  Eigen::Quaterniond q;
  Eigen::Matrix<double, 6, 6> info;
  int line;
};

// True when nothing but whitespace is left on the line.
bool AtEnd(std::istringstream& s) {
  std::string extra;
  return !(s >> extra);
}

int Run(const char* path) {
  std::ifstream in(path);
  if (!in) {
    std::cerr << path << ": cannot open\n";
    return 1;
  }
  std::map<long, std::array<double, 7>> poses;  // std::map: stable addresses for Ceres.
  std::vector<Edge> edges;
  std::vector<std::pair<long, int>> fixed;  // (id, line)
  long first_id = 0;
  std::string line;
  int lineno = 0;
  auto fail = [&](const std::string& what) {
    std::cerr << path << ":" << lineno << ": " << what << "\n";
    return 1;
  };
  while (std::getline(in, line)) {
    ++lineno;
    std::istringstream s(line);
    std::string tag;
    if (!(s >> tag) || tag[0] == '#') continue;
    if (tag == "VERTEX_SE3:QUAT") {
      long id;
      std::array<double, 7> p;
      if (!(s >> id >> p[0] >> p[1] >> p[2] >> p[3] >> p[4] >> p[5] >> p[6]) || !AtEnd(s)) {
        return fail("malformed VERTEX_SE3:QUAT");
      }
      Eigen::Map<Eigen::Vector4d> q(p.data() + 3);
      const double n = q.norm();
      if (!std::isfinite(n) || !(n > 1e-12)) return fail("vertex quaternion cannot be normalised");
      q /= n;  // g2o normalises on read too.
      if (poses.empty()) first_id = id;
      if (!poses.emplace(id, p).second) return fail("duplicate vertex " + std::to_string(id));
    } else if (tag == "EDGE_SE3:QUAT") {
      Edge e;
      double u[21];
      if (!(s >> e.i >> e.j >> e.t[0] >> e.t[1] >> e.t[2] >> e.q.x() >> e.q.y() >> e.q.z() >> e.q.w())) {
        return fail("malformed EDGE_SE3:QUAT");
      }
      for (double& v : u) {
        if (!(s >> v)) return fail("malformed EDGE_SE3:QUAT (expected 21 information entries)");
      }
      if (!AtEnd(s)) return fail("malformed EDGE_SE3:QUAT (trailing fields)");
      for (int r = 0, k = 0; r < 6; ++r) {
        for (int c = r; c < 6; ++c, ++k) e.info(r, c) = e.info(c, r) = u[k];
      }
      e.line = lineno;
      edges.push_back(e);
    } else if (tag == "FIX") {
      long id;
      if (!(s >> id)) return fail("malformed FIX");
      do fixed.emplace_back(id, lineno);
      while (s >> id);
      if (!s.eof()) return fail("malformed FIX");  // Stopped at something other than the end.
    } else {
      return fail("unknown tag " + tag);
    }
  }
  if (poses.empty()) {
    std::cerr << path << ": no VERTEX_SE3:QUAT lines\n";
    return 1;
  }

  rfslam::Pose3Manifold manifold;  // Outlives the problem; the problem does not own it.
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  for (const Edge& e : edges) {
    lineno = e.line;
    auto pi = poses.find(e.i), pj = poses.find(e.j);
    if (pi == poses.end() || pj == poses.end()) return fail("edge refers to an unknown vertex");
    try {
      rfslam::AddRelativePose3Edge(&problem, pi->second.data(), pj->second.data(), e.t, e.q, e.info, nullptr,
                                   &manifold);
    } catch (const std::invalid_argument& ex) {
      return fail(ex.what());
    }
  }
  if (fixed.empty()) fixed.emplace_back(first_id, 0);
  for (const auto& [id, at] : fixed) {
    lineno = at;
    auto p = poses.find(id);
    if (p == poses.end()) return fail("FIX of an unknown vertex");
    // A vertex without edges is not in the problem; it stays where it is anyway.
    if (problem.HasParameterBlock(p->second.data())) problem.SetParameterBlockConstant(p->second.data());
  }

  ceres::Solver::Options options;
  options.minimizer_type = ceres::TRUST_REGION;
  options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
  options.max_num_iterations = 200;
  options.function_tolerance = 1e-12;
  options.gradient_tolerance = 1e-12;
  options.parameter_tolerance = 1e-12;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  // With no loss, Ceres's cost is half g2o's chi2.
  std::printf("Initial chi2: %.9g\n", 2.0 * summary.initial_cost);
  std::printf("Final chi2: %.9g\n", 2.0 * summary.final_cost);
  // Ceres reports -1 steps each when there is nothing to solve.
  std::printf("Iterations: %d\n", std::max(0, summary.num_successful_steps + summary.num_unsuccessful_steps));
  std::printf("Termination: %s\n", summary.message.c_str());
  return summary.IsSolutionUsable() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " GRAPH.g2o\n";
    return 2;
  }
  try {
    return Run(argv[1]);
  } catch (const std::exception& ex) {
    std::cerr << argv[1] << ": " << ex.what() << "\n";
    return 1;
  }
}
