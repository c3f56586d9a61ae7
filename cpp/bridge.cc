// rfslam's Ceres backend: builds a ceres::Problem from flat arrays with the residuals of
// rfslam/pose_graph_2d.h, solves it with Levenberg–Marquardt or the dogleg and reports Ceres's summary back.
#include "rfslam-graph/cpp/bridge.h"

#include <atomic>
#include <climits>
#include <cstdlib>
#include <dlfcn.h>

#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "rfslam-graph/cpp/rfslam/pose_graph_2d.h"
#include "rfslam-graph/cpp/rfslam/pose_graph_3d.h"
#include "rfslam-graph/src/ceres/mod.rs.h"

// Declared for its address only (BlasLibrary): CHOLMOD calls it, rfslam does not.
extern "C" void dgemm_(const char*, const char*, const int*, const int*, const int*, const double*,
                       const double*, const int*, const double*, const int*, const double*, double*,
                       const int*);

namespace rfslam {
namespace ffi {
namespace {

// Non-zero while a one-thread solve runs (SerialLibraries): OpenMP regions outside any team then run
// inline (GOMP_parallel, below). Counted per thread, so that a solve's summary says whether any did.
std::atomic<int> inline_openmp{0};
thread_local unsigned long inlined_regions = 0;

ceres::LinearSolverType ToCeres(LinearSolverKind kind) {
  switch (kind) {
    case LinearSolverKind::SparseNormalCholesky: return ceres::SPARSE_NORMAL_CHOLESKY;
    case LinearSolverKind::DenseNormalCholesky: return ceres::DENSE_NORMAL_CHOLESKY;
    case LinearSolverKind::DenseQr: return ceres::DENSE_QR;
    case LinearSolverKind::Cgnr: return ceres::CGNR;
  }
  throw std::invalid_argument("unknown linear solver " + std::to_string(static_cast<int>(kind)));
}

// While a one-thread solve runs, the libraries under CHOLMOD run on one thread too, and their settings
// are restored after (the first of concurrent solves sets them, the last restores):
// - Debian's CHOLMOD is built with OpenMP and opens a 4-thread region per supernode, whatever Ceres's
//   num_threads says; on a pose graph's small supernodes the wake-ups cost more than they save (the
//   100k crowd's linear solver: 31.5 s against 21.4 s serial, docs/SOLVER.md). OpenMP's
//   max-active-levels 0 runs its regions serially, and rfslam's GOMP_parallel runs them inline.
// - OpenBLAS's pthread build (the serial one is not safe when two solves call it at once) starts one
//   thread per core.
// The symbols are looked up at run time: without OpenMP or OpenBLAS there is nothing to set.
class SerialLibraries {
 public:
  explicit SerialLibraries(bool serial) : active_(serial) {
    if (!active_) return;
    State& st = Shared();
    std::lock_guard<std::mutex> lock(st.mutex);
    if (st.users++ > 0) return;
    inline_openmp.store(1);
    st.omp.Take("omp_get_max_active_levels", "omp_set_max_active_levels", 0);
    st.blas.Take("openblas_get_num_threads", "openblas_set_num_threads", 1);
  }
  ~SerialLibraries() {
    if (!active_) return;
    State& st = Shared();
    std::lock_guard<std::mutex> lock(st.mutex);
    if (--st.users > 0) return;
    inline_openmp.store(0);
    st.omp.Restore();
    st.blas.Restore();
  }
  SerialLibraries(const SerialLibraries&) = delete;
  SerialLibraries& operator=(const SerialLibraries&) = delete;

 private:
  // An integer setting reached through a getter and a setter in some loaded library.
  struct Setting {
    void (*set)(int) = nullptr;
    int saved = 0;
    void Take(const char* getter, const char* setter, int value) {
      auto get = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, getter));
      set = reinterpret_cast<void (*)(int)>(dlsym(RTLD_DEFAULT, setter));
      if (get == nullptr || set == nullptr) {
        set = nullptr;
        return;
      }
      saved = get();
      set(value);
    }
    void Restore() {
      if (set != nullptr) set(saved);
    }
  };
  struct State {
    std::mutex mutex;
    int users = 0;
    Setting omp, blas;
  };
  static State& Shared() {
    static State state;
    return state;
  }
  const bool active_;
};

// The file that CHOLMOD's BLAS calls bind to (the first `dgemm_` in the process's global scope, after
// following Debian's alternatives), for the summary: it sets the speed of the sparse factorisation.
std::string BlasLibrary() {
  Dl_info info;
  if (dladdr(reinterpret_cast<void*>(&dgemm_), &info) == 0 || info.dli_fname == nullptr) return "unknown";
  char resolved[PATH_MAX];
  return realpath(info.dli_fname, resolved) != nullptr ? std::string(resolved) : std::string(info.dli_fname);
}

// The loss of `spec`; null for the trivial loss.
std::unique_ptr<ceres::LossFunction> MakeLoss(const LossSpec& spec) {
  if (spec.kind == LossKind::Trivial) return nullptr;
  // As RobustLoss::check (SCALE_RANGE): Cauchy's a^2 and 1 / a^2 must not overflow.
  if (!(spec.scale >= 1e-150 && spec.scale <= 1e150)) {
    throw std::invalid_argument("robust loss scale must lie within 1e-150 and 1e150");
  }
  switch (spec.kind) {
    case LossKind::Huber: return std::make_unique<ceres::HuberLoss>(spec.scale);
    case LossKind::Cauchy: return std::make_unique<ceres::CauchyLoss>(spec.scale);
    case LossKind::Dcs: return std::make_unique<DcsLoss>(spec.scale);
    default: break;
  }
  throw std::invalid_argument("unknown robust loss " + std::to_string(static_cast<int>(spec.kind)));
}

// A literal, not a std::string: Build checks every value, and a string per call (allocated, copied,
// freed) was most of city10000's problem setup.
void Check(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(what);
}

// Throws naming `what` and the first non-finite value's index.
void CheckFinite(const rust::Vec<double>& values, const char* what) {
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      throw std::invalid_argument(std::string(what) + " " + std::to_string(i) + " is not finite");
    }
  }
}

// A ceres::Problem over `poses` with the graph's residuals, and what it refers to: the losses, the 3-D
// manifold and the 2-D cost functions (it owns the 3-D ones). `stride` doubles per pose block.
struct BuiltProblem {
  std::vector<std::unique_ptr<ceres::LossFunction>> losses;
  Pose3Manifold manifold3;
  // The 2-D residuals live here, one array each, not one allocation per edge that Ceres owns and
  // counts in a table: with those, building and freeing city10000's problem took a tenth of its solve.
  std::vector<std::optional<RelativePose2Error>> between;
  std::vector<std::optional<PosePrior2Error>> priors;
  // Last, so it goes first: it refers to everything above.
  std::unique_ptr<ceres::Problem> problem;
  size_t stride = 3;
};

// `owns_costs`: whether the problem owns the cost functions it is given (the 3-D ones).
std::unique_ptr<BuiltProblem> NewProblem(const rust::Vec<LossSpec>& specs, bool owns_costs) {
  auto built = std::make_unique<BuiltProblem>();
  for (const LossSpec& spec : specs) built->losses.push_back(MakeLoss(spec));
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.cost_function_ownership = owns_costs ? ceres::TAKE_OWNERSHIP : ceres::DO_NOT_TAKE_OWNERSHIP;
  // Build and Build3 check every edge before Ceres sees it, and the pose blocks are disjoint by
  // construction: Ceres's own checks (a sorted copy per residual) would only repeat them.
  problem_options.disable_all_safety_checks = true;
  built->problem = std::make_unique<ceres::Problem>(problem_options);
  return built;
}

// The edge checks Ceres would CHECK-fail (abort) on, as exceptions.
// The message is built only for a bad edge: per edge, four strings cost a third of the problem's setup.
void CheckEdge(size_t k, bool prior, uint32_t from, uint32_t to, size_t n, uint32_t loss, size_t losses) {
  const char* why = !(to < n)                ? " refers to a vertex out of range"
                    : !(prior || from < n)   ? " has a bad start"
                    : !(prior || from != to) ? " joins a vertex to itself"
                    : !(loss < losses)       ? " has a bad loss index"
                                             : nullptr;
  if (why != nullptr) throw std::invalid_argument("edge " + std::to_string(k) + why);
}

// The 3-D graph's problem: one 7-double block per pose, g2o's EDGE_SE3:QUAT residual (autodiff).
std::unique_ptr<BuiltProblem> Build3(Graph3d& g) {
  const size_t n = g.fixed.size();
  const size_t m = g.edge_to.size();
  Check(g.poses.size() == 7 * n, "poses must hold 7 values per vertex");
  Check(g.edge_from.size() == m && g.edge_is_prior.size() == m && g.measurements.size() == 7 * m &&
            g.sqrt_info.size() == 36 * m && g.edge_loss.size() == m,
        "edge arrays have inconsistent lengths");
  CheckFinite(g.poses, "pose value");
  CheckFinite(g.measurements, "measurement value");
  CheckFinite(g.sqrt_info, "square-root information entry");
  auto built = NewProblem(g.losses, true);
  built->stride = 7;
  ceres::Problem& problem = *built->problem;
  double* p = g.poses.data();
  for (size_t i = 0; i < n; ++i) {
    problem.AddParameterBlock(p + 7 * i, 7, &built->manifold3);
    if (g.fixed[i]) problem.SetParameterBlockConstant(p + 7 * i);
  }
  for (size_t k = 0; k < m; ++k) {
    const bool prior = g.edge_is_prior[k];
    const uint32_t from = g.edge_from[k], to = g.edge_to[k];
    CheckEdge(k, prior, from, to, n, g.edge_loss[k], built->losses.size());
    ceres::LossFunction* loss = built->losses[g.edge_loss[k]].get();
    const double* z = g.measurements.data() + 7 * k;
    const Eigen::Vector3d t(z[0], z[1], z[2]);
    const Eigen::Quaterniond q(z[6], z[3], z[4], z[5]);
    const Eigen::Map<const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>> u(g.sqrt_info.data() + 36 * k);
    if (prior) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<Pose3PriorError, 6, 7>(
                                   new Pose3PriorError(t, q, u)),
                               loss, p + 7 * to);
    } else {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RelativePose3Error, 6, 7, 7>(
                                   new RelativePose3Error(t, q, u)),
                               loss, p + 7 * from, p + 7 * to);
    }
  }
  return built;
}

std::unique_ptr<BuiltProblem> Build(Graph2d& g) {
  // Everything Ceres would CHECK-fail (abort) on is checked here first, so it becomes an exception.
  const size_t n = g.fixed.size();
  const size_t m = g.edge_to.size();
  Check(g.poses.size() == 3 * n, "poses must hold 3 values per vertex");
  Check(g.edge_from.size() == m && g.edge_is_prior.size() == m && g.measurements.size() == 3 * m &&
            g.sqrt_info.size() == 9 * m && g.edge_loss.size() == m,
        "edge arrays have inconsistent lengths");
  CheckFinite(g.poses, "pose value");
  CheckFinite(g.measurements, "measurement value");
  CheckFinite(g.sqrt_info, "square-root information entry");

  auto built = NewProblem(g.losses, false);
  ceres::Problem& problem = *built->problem;
  size_t priors = 0, betweens = 0;
  for (bool prior : g.edge_is_prior) priors += prior ? 1 : 0;
  // Sized once, never resized: Ceres keeps pointers into them (and a cost function cannot move).
  built->priors = std::vector<std::optional<PosePrior2Error>>(priors);
  built->between = std::vector<std::optional<RelativePose2Error>>(m - priors);
  priors = 0;

  double* p = g.poses.data();
  for (size_t i = 0; i < n; ++i) {
    // No manifold: Pose2Manifold's Jacobian is the identity, and Ceres would still multiply every
    // Jacobian block by it and ask its sizes by virtual calls (city10000's Jacobians 12.4 against 9.0 ms,
    // docs/EXPERIMENTS.md). The residual wraps its angle; src/ceres/mod.rs wraps the returned ones.
    problem.AddParameterBlock(p + 3 * i, 3);
    if (g.fixed[i]) problem.SetParameterBlockConstant(p + 3 * i);
  }
  for (size_t k = 0; k < m; ++k) {
    const bool prior = g.edge_is_prior[k];
    const uint32_t from = g.edge_from[k], to = g.edge_to[k];
    CheckEdge(k, prior, from, to, n, g.edge_loss[k], built->losses.size());
    ceres::LossFunction* loss = built->losses[g.edge_loss[k]].get();
    const Eigen::Vector3d z(g.measurements[3 * k], g.measurements[3 * k + 1], g.measurements[3 * k + 2]);
    const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> u(g.sqrt_info.data() + 9 * k);
    if (prior) {
      auto& cost = built->priors[priors++].emplace(z, u);
      problem.AddResidualBlock(&cost, loss, p + 3 * to);
    } else {
      auto& cost = built->between[betweens++].emplace(z, u);
      problem.AddResidualBlock(&cost, loss, p + 3 * from, p + 3 * to);
    }
  }
  return built;
}

// Solves a built problem over `n` pose blocks at `p` (each `built.stride` doubles).
CeresSummary Solve(BuiltProblem& built, double* p, size_t n, const CeresOptions& o,
                   rust::Slice<const int32_t> elimination_group) {
  ceres::Problem& problem = *built.problem;
  const size_t stride = built.stride;

  ceres::Solver::Options options;
  options.minimizer_type = ceres::TRUST_REGION;
  switch (o.trust_region_strategy) {
    case StrategyKind::LevenbergMarquardt: options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT; break;
    case StrategyKind::Dogleg:
      options.trust_region_strategy_type = ceres::DOGLEG;
      options.dogleg_type = ceres::TRADITIONAL_DOGLEG;
      break;
    default:
      throw std::invalid_argument("unknown trust region strategy " +
                                  std::to_string(static_cast<int>(o.trust_region_strategy)));
  }
  options.linear_solver_type = ToCeres(o.linear_solver);
  options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  if (!elimination_group.empty()) {
    Check(elimination_group.size() == n, "elimination groups must be given for every vertex");
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    for (size_t i = 0; i < n; ++i) ordering->AddElementToGroup(p + stride * i, elimination_group[i]);
    options.linear_solver_ordering = ordering;
  }
  options.max_num_iterations = o.max_iterations;
  options.num_threads = o.threads;
  options.function_tolerance = o.function_tolerance;
  options.gradient_tolerance = o.gradient_tolerance;
  options.parameter_tolerance = o.parameter_tolerance;
  options.initial_trust_region_radius = o.initial_trust_region_radius;
  options.max_trust_region_radius = o.max_trust_region_radius;
  options.min_trust_region_radius = o.min_trust_region_radius;
  options.min_relative_decrease = o.min_relative_decrease;
  options.min_lm_diagonal = o.min_lm_diagonal;
  options.max_lm_diagonal = o.max_lm_diagonal;
  options.max_solver_time_in_seconds = o.max_solver_time_seconds;
  options.logging_type = ceres::SILENT;
  options.minimizer_progress_to_stdout = false;
  if (options.linear_solver_type == ceres::SPARSE_NORMAL_CHOLESKY &&
      !ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    throw std::runtime_error("this Ceres was built without SuiteSparse (install Debian's libceres-dev)");
  }
  std::string why;
  if (!options.IsValid(&why)) throw std::invalid_argument("invalid Ceres options: " + why);

  ceres::Solver::Summary s;
  inlined_regions = 0;
  {
    const SerialLibraries serial(o.threads == 1);
    ceres::Solve(options, &problem, &s);
  }
  const bool inlined = inlined_regions > 0;

  CeresSummary out;
  switch (s.termination_type) {
    case ceres::CONVERGENCE: out.termination = TerminationKind::Convergence; break;
    case ceres::NO_CONVERGENCE: out.termination = TerminationKind::NoConvergence; break;
    case ceres::FAILURE: out.termination = TerminationKind::Failure; break;
    case ceres::USER_SUCCESS: out.termination = TerminationKind::UserSuccess; break;
    case ceres::USER_FAILURE: out.termination = TerminationKind::UserFailure; break;
  }
  out.message = s.message;
  out.initial_cost = s.initial_cost;
  out.final_cost = s.final_cost;
  out.successful_steps = s.num_successful_steps;
  out.unsuccessful_steps = s.num_unsuccessful_steps;
  out.free_parameter_blocks = s.num_parameter_blocks_reduced;
  out.preprocessor_seconds = s.preprocessor_time_in_seconds;
  out.minimizer_seconds = s.minimizer_time_in_seconds;
  out.postprocessor_seconds = s.postprocessor_time_in_seconds;
  out.total_seconds = s.total_time_in_seconds;
  out.residual_evaluation_seconds = s.residual_evaluation_time_in_seconds;
  out.jacobian_evaluation_seconds = s.jacobian_evaluation_time_in_seconds;
  out.linear_solver_seconds = s.linear_solver_time_in_seconds;
  std::ostringstream ls;
  ls << ceres::LinearSolverTypeToString(s.linear_solver_type_used);
  if (s.linear_solver_type_used == ceres::SPARSE_NORMAL_CHOLESKY) {
    ls << " (" << ceres::SparseLinearAlgebraLibraryTypeToString(s.sparse_linear_algebra_library_type)
       << (elimination_group.empty() ? ", AMD" : ", rfslam nested dissection")
       << (inlined ? ", OpenMP inline" : "") << ", BLAS " << BlasLibrary()
       << ")";
  }
  out.linear_solver = ls.str();
  out.full_report = s.FullReport();
  for (const ceres::IterationSummary& it : s.iterations) {
    CeresIteration row;
    row.iteration = it.iteration;
    row.cost = it.cost;
    row.cost_change = it.cost_change;
    row.gradient_max_norm = it.gradient_max_norm;
    row.step_norm = it.step_norm;
    row.relative_decrease = it.relative_decrease;
    row.trust_region_radius = it.trust_region_radius;
    row.step_is_successful = it.step_is_successful;
    row.iteration_seconds = it.iteration_time_in_seconds;
    out.iterations.push_back(row);
  }
  return out;
}

// Fills `covariances` (9 row-major values per vertex; NaN for a fixed one) with ceres::Covariance
// (sparse QR, the loss functions applied) at `poses`.
void Covariances(Graph2d& g, int32_t threads, rust::Slice<double> covariances) {
  const size_t n = g.fixed.size();
  Check(covariances.size() == 9 * n, "covariances must hold 9 values per vertex");
  auto built = Build(g);
  double* p = g.poses.data();
  ceres::Covariance::Options co;
  co.num_threads = threads;
  co.algorithm_type = ceres::SPARSE_QR;
  co.sparse_linear_algebra_library_type =
      ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ? ceres::SUITE_SPARSE
                                                                            : ceres::EIGEN_SPARSE;
  co.apply_loss_function = true;
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> blocks;
  for (size_t i = 0; i < n; ++i) {
    if (!g.fixed[i]) blocks.emplace_back(p + 3 * i, p + 3 * i);
  }
  bool computed;
  {
    const SerialLibraries serial(threads == 1);
    computed = covariance.Compute(blocks, built->problem.get());
  }
  if (!computed) {
    throw std::runtime_error(
        "ceres::Covariance failed: J^T J at the estimate is rank deficient (some pose is not pinned by its "
        "edges)");
  }
  for (size_t i = 0; i < n; ++i) {
    double* out = covariances.data() + 9 * i;
    if (g.fixed[i]) {
      for (int k = 0; k < 9; ++k) out[k] = std::numeric_limits<double>::quiet_NaN();
    } else if (!covariance.GetCovarianceBlock(p + 3 * i, p + 3 * i, out)) {
      throw std::runtime_error("ceres::Covariance has no block for vertex " + std::to_string(i));
    }
  }
}

}  // namespace

void pose_graph_2d_covariances(Graph2d& graph, int32_t threads, rust::Slice<double> covariances) {
  try {
    Covariances(graph, threads, covariances);
  } catch (const std::exception&) {
    throw;
  } catch (...) {
    throw std::runtime_error("unknown C++ exception in the Ceres backend");
  }
}

CeresSummary solve_pose_graph_2d(Graph2d& graph, const CeresOptions& options,
                                 rust::Slice<const int32_t> elimination_group) {
  // cxx converts std::exception into Err; anything else is wrapped so nothing escapes unhandled.
  try {
    auto built = Build(graph);
    return Solve(*built, graph.poses.data(), graph.fixed.size(), options, elimination_group);
  } catch (const std::exception&) {
    throw;
  } catch (...) {
    throw std::runtime_error("unknown C++ exception in the Ceres backend");
  }
}

CeresSummary solve_pose_graph_3d(Graph3d& graph, const CeresOptions& options,
                                 rust::Slice<const int32_t> elimination_group) {
  try {
    auto built = Build3(graph);
    return Solve(*built, graph.poses.data(), graph.fixed.size(), options, elimination_group);
  } catch (const std::exception&) {
    throw;
  } catch (...) {
    throw std::runtime_error("unknown C++ exception in the Ceres backend");
  }
}

}  // namespace ffi
}  // namespace rfslam

namespace {
using ParallelEntry = void (*)(void (*)(void*), void*, unsigned, unsigned);

// libgomp's own GOMP_parallel: the next definition after this one, or libgomp's if it was loaded first.
ParallelEntry LibgompParallel() {
  void* f = dlvsym(RTLD_NEXT, "GOMP_parallel", "GOMP_4.0");
  if (f == nullptr) {
    if (void* gomp = dlopen("libgomp.so.1", RTLD_NOLOAD | RTLD_LAZY)) f = dlvsym(gomp, "GOMP_parallel", "GOMP_4.0");
  }
  return reinterpret_cast<ParallelEntry>(f);
}
}  // namespace

// GCC's entry for `#pragma omp parallel`, which CHOLMOD's supernodal factorisation enters a few times
// per supernode. A serial region in libgomp still builds a one-thread team and ends it at a barrier (a
// malloc and a futex syscall each): a sixth of the Ceres backend's solve on city10000 (docs/SOLVER.md).
// While a one-thread solve runs, a region entered outside any team runs its body inline, as an orphaned
// construct (one thread, number 0): what the serial region computes. Inside a team the body would see
// that team's size and split its loops, so libgomp's own runs there, as everywhere else. rfslam's
// executables export this definition (build.rs), which CHOLMOD's versioned reference then binds to.
extern "C" void GOMP_parallel(void (*fn)(void*), void* data, unsigned num_threads, unsigned flags) {
  static const ParallelEntry real = LibgompParallel();
  static const auto level = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "omp_get_level"));
  const bool outside_team = level == nullptr || level() == 0;
  if (real == nullptr || (outside_team && rfslam::ffi::inline_openmp.load(std::memory_order_relaxed) != 0)) {
    ++rfslam::ffi::inlined_regions;
    fn(data);
    return;
  }
  real(fn, data, num_threads, flags);
}
