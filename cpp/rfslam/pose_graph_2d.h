// rfslam's 2D pose-graph residuals for Ceres Solver (2.1 and later: Manifold API only).
//
// Header-only and independent of Rust: a team with an existing ceres::Problem can add rfslam's edges to it
// directly. The objective is g2o's:
//
//   e = toVector(Z^-1 (Xi^-1 Xj)) = [R(dth)^T (R_i^T (t_j - t_i) - dt) ; wrap(th_j - th_i - dth)]
//   chi2 = sum e^T Omega e,
//
// with each pose one 3-vector parameter block (x, y, theta). Residuals are whitened by the *upper*
// Cholesky factor U = L^T of the information (Omega = L L^T = U^T U, r = U e). (Ceres's own
// pose_graph_2d example uses the lower factor, which minimises a different function on anisotropic
// information.)
#ifndef RFSLAM_POSE_GRAPH_2D_H_
#define RFSLAM_POSE_GRAPH_2D_H_

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Core>
#include <Eigen/Cholesky>
#include <ceres/ceres.h>
#include <ceres/manifold.h>

namespace rfslam {

// Wraps an angle to [-pi, pi). The same formula as rfslam's Rust `wrap_angle`.
inline double WrapAngle(double a) {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kTwoPi = 2.0 * kPi;
  return a - kTwoPi * std::floor((a + kPi) / kTwoPi);
}

// The manifold of a planar pose stored as (x, y, theta): Euclidean in x and y, the angle wrapped after
// each update. The tangent space is R^3 and both Jacobians are the identity.
class Pose2Manifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 3; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    x_plus_delta[0] = x[0] + delta[0];
    x_plus_delta[1] = x[1] + delta[1];
    x_plus_delta[2] = WrapAngle(x[2] + delta[2]);
    return true;
  }
  bool PlusJacobian(const double* /*x*/, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jacobian);
    j.setIdentity();
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    y_minus_x[0] = y[0] - x[0];
    y_minus_x[1] = y[1] - x[1];
    y_minus_x[2] = WrapAngle(y[2] - x[2]);
    return true;
  }
  bool MinusJacobian(const double* /*x*/, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jacobian);
    j.setIdentity();
    return true;
  }
};

// The upper factor U (row-major) of an information matrix, Omega = U^T U. Throws std::invalid_argument
// if Omega is not symmetric positive definite.
inline Eigen::Matrix3d SqrtInformationUpper(const Eigen::Matrix3d& information) {
  if (!information.allFinite()) throw std::invalid_argument("information matrix has a non-finite entry");
  Eigen::LLT<Eigen::Matrix3d> llt(0.5 * (information + information.transpose()));
  if (llt.info() != Eigen::Success) throw std::invalid_argument("information matrix is not positive definite");
  return llt.matrixU();
}

// Relative-pose residual between two pose blocks, with analytic Jacobians.
class RelativePose2Error : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  // `measurement` is (dx, dy, dtheta) of Xi^-1 Xj; `sqrt_information_upper` is U with Omega = U^T U.
  RelativePose2Error(const Eigen::Vector3d& measurement, const Eigen::Matrix3d& sqrt_information_upper)
      : z_(measurement), u_(sqrt_information_upper) {
    const double s = std::sin(z_[2]), c = std::cos(z_[2]);
    rz_t_ << c, s, -s, c;
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    const double* xi = parameters[0];
    const double* xj = parameters[1];
    const double si = std::sin(xi[2]), ci = std::cos(xi[2]);
    const double dx = xj[0] - xi[0], dy = xj[1] - xi[1];
    const double ax = ci * dx + si * dy;
    const double ay = -si * dx + ci * dy;
    const Eigen::Vector2d u(ax - z_[0], ay - z_[1]);
    Eigen::Vector3d e;
    e.head<2>() = rz_t_ * u;
    e[2] = WrapAngle(xj[2] - xi[2] - z_[2]);
    Eigen::Map<Eigen::Vector3d> r(residuals);
    r = u_ * e;
    if (jacobians == nullptr) return true;
    Eigen::Matrix2d ri_t;
    ri_t << ci, si, -si, ci;
    const Eigen::Matrix2d m = rz_t_ * ri_t;
    if (jacobians[0] != nullptr) {
      Eigen::Matrix3d d;
      d.setZero();
      d.topLeftCorner<2, 2>() = -m;
      d.block<2, 1>(0, 2) = rz_t_ * Eigen::Vector2d(ay, -ax);
      d(2, 2) = -1.0;
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jacobians[0]);
      j = u_ * d;
    }
    if (jacobians[1] != nullptr) {
      Eigen::Matrix3d d;
      d.setZero();
      d.topLeftCorner<2, 2>() = m;
      d(2, 2) = 1.0;
      Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> j(jacobians[1]);
      j = u_ * d;
    }
    return true;
  }

 private:
  Eigen::Vector3d z_;
  Eigen::Matrix3d u_;
  Eigen::Matrix2d rz_t_;
};

// Unary prior on one pose block: the relative-pose residual with Xi the identity.
class PosePrior2Error : public ceres::SizedCostFunction<3, 3> {
 public:
  PosePrior2Error(const Eigen::Vector3d& measurement, const Eigen::Matrix3d& sqrt_information_upper)
      : between_(measurement, sqrt_information_upper) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    static const double kOrigin[3] = {0.0, 0.0, 0.0};
    const double* params[2] = {kOrigin, parameters[0]};
    double* jac[2] = {nullptr, jacobians != nullptr ? jacobians[0] : nullptr};
    return between_.Evaluate(params, residuals, jacobians != nullptr ? jac : nullptr);
  }

 private:
  RelativePose2Error between_;
};

// Dynamic covariance scaling (Agarwal et al., ICRA 2013) as a loss on s = |U e|^2 = e^T Omega e: the
// edge's information is scaled by DCS's d^2, d = min(1, 2 phi / (phi + s)), which is rho'(s) for
//   rho(s) = s                           for s <= phi
//   rho(s) = 3 phi - 4 phi^2 / (phi + s)  otherwise (bounded by 3 phi)
//   rho'(s) = 4 phi^2 / (phi + s)^2,  rho''(s) = -8 phi^2 / (phi + s)^3.
// The same rho as rfslam's Rust `RobustLoss::Dcs`.
class DcsLoss : public ceres::LossFunction {
 public:
  explicit DcsLoss(double phi) : phi_(phi) {
    // As the Rust losses' SCALE_RANGE: phi^2 must not overflow.
    if (!(phi >= 1e-150 && phi <= 1e150)) throw std::invalid_argument("DCS phi must lie within 1e-150 and 1e150");
  }
  void Evaluate(double s, double rho[3]) const override {
    if (s <= phi_) {
      rho[0] = s;
      rho[1] = 1.0;
      rho[2] = 0.0;
      return;
    }
    const double q = phi_ + s, p2 = phi_ * phi_;
    rho[0] = 3.0 * phi_ - 4.0 * p2 / q;
    rho[1] = std::max(4.0 * p2 / (q * q), std::numeric_limits<double>::min());
    rho[2] = -8.0 * p2 / (q * q * q);
  }

 private:
  double phi_;
};

// Graduated non-convexity (Yang et al., RA-L 2020) is an outer loop, not a loss: solve, then set each
// loop's weight from its residual s = e^T Omega e, a threshold c2 and the control parameter mu, and
// solve again (e.g. with a ceres::LossFunctionWrapper around a ceres::ScaledLoss(nullptr, w, ...)).
// TLS starts at mu = c2 / (2 s_max - c2) and multiplies mu by 1.4 each round until the weights are
// all 0 or 1; GM starts at mu = 2 s_max / c2 and divides by 1.4 down to 1. rfslam's Rust
// `optimizers::solve` runs this loop for both backends; these are its weights.
//   TLS: w = 1 for s <= mu/(mu+1) c2, 0 for s >= (mu+1)/mu c2, else sqrt(c2 mu (mu+1) / s) - mu
//   GM:  w = (mu c2 / (s + mu c2))^2
inline double GncTlsWeight(double s, double c2, double mu) {
  if (s <= mu / (mu + 1.0) * c2) return 1.0;
  if (s >= (mu + 1.0) / mu * c2) return 0.0;
  return std::min(1.0, std::max(0.0, std::sqrt(c2 * mu * (mu + 1.0) / s) - mu));
}
inline double GncGmWeight(double s, double c2, double mu) {
  const double m = mu * c2;
  return (m / (s + m)) * (m / (s + m));
}

// Adds the edge Xi -> Xj to `problem`, whitened by the information matrix. `pose_i` and `pose_j` are
// 3-double blocks (x, y, theta); `manifold` (e.g. a Pose2Manifold owned by the caller) is set on both.
// `loss` may be null; ownership of it follows the problem's options. Throws on invalid input instead of
// letting Ceres abort.
inline ceres::ResidualBlockId AddRelativePose2Edge(ceres::Problem* problem, double* pose_i, double* pose_j,
                                                   const Eigen::Vector3d& measurement,
                                                   const Eigen::Matrix3d& information,
                                                   ceres::LossFunction* loss, ceres::Manifold* manifold) {
  if (pose_i == pose_j) throw std::invalid_argument("an edge must join two different poses");
  if (!measurement.allFinite()) throw std::invalid_argument("edge measurement is not finite");
  auto* cost = new RelativePose2Error(measurement, SqrtInformationUpper(information));
  ceres::ResidualBlockId id = problem->AddResidualBlock(cost, loss, pose_i, pose_j);
  if (manifold != nullptr) {
    problem->SetManifold(pose_i, manifold);
    problem->SetManifold(pose_j, manifold);
  }
  return id;
}

}  // namespace rfslam

#endif  // RFSLAM_POSE_GRAPH_2D_H_
