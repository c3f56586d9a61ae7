// rfslam's 3D pose-graph residuals for Ceres Solver (2.1 and later: Manifold API only).
//
// Header-only and independent of Rust. A pose is ONE 7-double parameter block [x, y, z, qx, qy, qz, qw]
// (Eigen's quaternion coefficient order, unit norm). The objective is g2o's EDGE_SE3:QUAT:
//
//   E = Z^-1 Xi^-1 Xj = (R_z^T (R_i^T (t_j - t_i) - t_z), q_z^-1 q_i^-1 q_j)
//   e = [t(E) ; vec(q(E))], q(E) normalised and negated if its scalar part is negative (toVectorMQT)
//   chi2 = sum e^T Omega e,  r = U e with Omega = U^T U (the upper Cholesky factor, as in 2D).
//
// (Ceres's pose_graph_3d example uses 2 vec(q) and the lower factor: a different function.)
// WiFi loops and anchors are planar: AddPlanarPose3Edge / AddPlanarPose3Prior apply the 2D header's
// SE(2) error to the poses' (x, y, yaw).
#ifndef RFSLAM_POSE_GRAPH_3D_H_
#define RFSLAM_POSE_GRAPH_3D_H_

#include <cmath>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>
#include <ceres/manifold.h>

#include "rfslam/pose_graph_2d.h"

namespace rfslam {

// SE(3) as R^3 x S^3 with a right-multiplied rotation update; the tangent is (dt, w), w a rotation
// vector (angle |w|):
//   Plus(x, d)  = (t + d[0..3], q * Exp(d[3..6])),  Exp(w) = [cos(|w|/2), sin(|w|/2) w/|w|]
//   Minus(y, x) = (t_y - t_x, 2 Log(q_x^-1 q_y)), the shorter of the two rotations.
// rfslam's Rust backend uses the same tangent. (Ceres's EigenQuaternionManifold differs: it multiplies
// on the left, by [cos|d|, sin|d| d/|d|], d half the rotation vector.) Jacobians are at a unit q.
class Pose3Manifold : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 7; }
  int TangentSize() const override { return 6; }

  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    const Eigen::Quaterniond q(x[6], x[3], x[4], x[5]);  // A copy: the output may alias x.
    const Eigen::Vector3d w(delta[3], delta[4], delta[5]);
    const double theta = w.norm();
    // sin(theta/2)/theta, by its series near 0 (exactly 1/2 at 0).
    const double s = theta < 1e-6 ? 0.5 - theta * theta / 48.0 : std::sin(0.5 * theta) / theta;
    const Eigen::Quaterniond e(std::cos(0.5 * theta), s * w[0], s * w[1], s * w[2]);
    for (int k = 0; k < 3; ++k) x_plus_delta[k] = x[k] + delta[k];
    Eigen::Map<Eigen::Quaterniond>(x_plus_delta + 3) = (q * e).normalized();
    return true;
  }

  // d Plus / d delta at delta = 0: [I 0; 0 (1/2) Q(q) [I; 0]], Q(q) the left-multiplication matrix.
  bool PlusJacobian(const double* x, double* jacobian) const override {
    const double qx = x[3], qy = x[4], qz = x[5], qw = x[6];
    Eigen::Map<Eigen::Matrix<double, 7, 6, Eigen::RowMajor>> j(jacobian);
    j.setZero();
    j.topLeftCorner<3, 3>().setIdentity();
    j.bottomRightCorner<4, 3>() << qw, -qz, qy,  //
        qz, qw, -qx,                             //
        -qy, qx, qw,                             //
        -qx, -qy, -qz;
    j.bottomRightCorner<4, 3>() *= 0.5;
    return true;
  }

  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    const Eigen::Quaterniond qx(x[6], x[3], x[4], x[5]), qy(y[6], y[3], y[4], y[5]);
    Eigen::Quaterniond d = qx.conjugate() * qy;
    if (d.w() < 0.0) d.coeffs() = -d.coeffs();  // The shorter rotation.
    const double n = d.vec().norm();
    // 2 Log(d) = 2 atan2(|v|, w) v/|v|; atan2 stays accurate near 0 and pi.
    const double k = n < 1e-8 ? 2.0 / d.w() : 2.0 * std::atan2(n, d.w()) / n;
    for (int i = 0; i < 3; ++i) y_minus_x[i] = y[i] - x[i];
    for (int i = 0; i < 3; ++i) y_minus_x[3 + i] = k * d.vec()[i];
    return true;
  }

  // d Minus(y, x) / d y at y = x: [I 0; 0 2 [qw I - [v]x, -v]], the left inverse of PlusJacobian.
  bool MinusJacobian(const double* x, double* jacobian) const override {
    const double qx = x[3], qy = x[4], qz = x[5], qw = x[6];
    Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>> j(jacobian);
    j.setZero();
    j.topLeftCorner<3, 3>().setIdentity();
    j.bottomRightCorner<3, 4>() << qw, qz, -qy, -qx,  //
        -qz, qw, qx, -qy,                             //
        qy, -qx, qw, -qz;
    j.bottomRightCorner<3, 4>() *= 2.0;
    return true;
  }
};

// The upper factor U of a 6x6 information matrix, Omega = U^T U. Throws std::invalid_argument if
// Omega is not finite or not symmetric positive definite.
inline Eigen::Matrix<double, 6, 6> SqrtInformationUpper6(const Eigen::Matrix<double, 6, 6>& information) {
  if (!information.allFinite()) throw std::invalid_argument("information matrix has a non-finite entry");
  const Eigen::Matrix<double, 6, 6> sym = 0.5 * (information + information.transpose());
  Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt(sym);
  if (llt.info() != Eigen::Success) throw std::invalid_argument("information matrix is not positive definite");
  return llt.matrixU();
}

// g2o's EDGE_SE3:QUAT residual r = U e (formula at the top), for AutoDiffCostFunction<_, 6, 7, 7>.
class RelativePose3Error {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  // (dt, dq) is the measurement Z of Xi^-1 Xj; dq need not be unit; U with Omega = U^T U.
  RelativePose3Error(const Eigen::Vector3d& dt, const Eigen::Quaterniond& dq,
                     const Eigen::Matrix<double, 6, 6>& sqrt_information_upper)
      : t_z_(dt), q_z_inv_(dq.normalized().conjugate()), u_(sqrt_information_upper) {}

  template <typename T>
  bool operator()(const T* xi, const T* xj, T* residuals) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    using Quat = Eigen::Quaternion<T>;
    const Eigen::Map<const Vec3> ti(xi), tj(xj);
    // Normalised here so that the function does not depend on the blocks' norms.
    const Quat qi_inv = Eigen::Map<const Quat>(xi + 3).normalized().conjugate();
    const Quat qj = Eigen::Map<const Quat>(xj + 3).normalized();
    const Quat qz_inv = q_z_inv_.template cast<T>();
    const Vec3 t_e = qz_inv * (qi_inv * (tj - ti) - t_z_.template cast<T>());
    const Quat q_e = (qz_inv * (qi_inv * qj)).normalized();
    Eigen::Matrix<T, 6, 1> e;
    e.template head<3>() = t_e;
    // g2o's sign choice: a branch on the value; the derivative follows the chosen sign.
    e.template tail<3>() = q_e.w() < T(0.0) ? Vec3(-q_e.vec()) : Vec3(q_e.vec());
    Eigen::Map<Eigen::Matrix<T, 6, 1>> r(residuals);
    r = u_.template cast<T>() * e;
    return true;
  }

 private:
  Eigen::Vector3d t_z_;
  Eigen::Quaterniond q_z_inv_;
  Eigen::Matrix<double, 6, 6> u_;
};

// A unary prior: RelativePose3Error with Xi the identity. AutoDiffCostFunction<_, 6, 7>.
class Pose3PriorError {
 public:
  EIGEN_MAKE_ALIGNED_OPERATOR_NEW
  Pose3PriorError(const Eigen::Vector3d& t, const Eigen::Quaterniond& q,
                  const Eigen::Matrix<double, 6, 6>& sqrt_information_upper)
      : between_(t, q, sqrt_information_upper) {}
  template <typename T>
  bool operator()(const T* x, T* residuals) const {
    const T origin[7] = {T(0.0), T(0.0), T(0.0), T(0.0), T(0.0), T(0.0), T(1.0)};
    return between_(origin, x, residuals);
  }

 private:
  RelativePose3Error between_;
};

namespace internal3d {
inline double Value(double a) { return a; }
template <typename T, int N>
double Value(const ceres::Jet<T, N>& a) { return Value(a.a); }
// WrapAngle on the value; the derivative passes through unchanged (the shift is a constant).
template <typename T>
T WrapAngleT(const T& a) {
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kTwoPi = 2.0 * kPi;
  return a - T(kTwoPi * std::floor((Value(a) + kPi) / kTwoPi));
}
// (x, y, yaw) of a pose block, yaw = atan2(R(1,0), R(0,0)); both are quadratic in q, so the ratio does
// not depend on |q|. Undefined at pitch +-90 degrees: use a gravity-aligned body frame.
template <typename T>
void PlanarPart(const T* x, T* p) {
  using std::atan2;
  const T &qx = x[3], &qy = x[4], &qz = x[5], &qw = x[6];
  p[0] = x[0];
  p[1] = x[1];
  p[2] = atan2(T(2.0) * (qx * qy + qw * qz), qw * qw + qx * qx - qy * qy - qz * qz);
}
inline void CheckPose3Block(ceres::Problem* problem, const double* pose, const ceres::Manifold* manifold) {
  if (problem == nullptr) throw std::invalid_argument("problem is null");
  if (manifold != nullptr && manifold->AmbientSize() != 7) throw std::invalid_argument("manifold is not 7-D");
  if (pose == nullptr) throw std::invalid_argument("pose block is null");
  if (problem->HasParameterBlock(pose) && problem->ParameterBlockSize(pose) != 7) {
    throw std::invalid_argument("pose block is already in the problem with a size other than 7");
  }
}
inline void SetManifolds(ceres::Problem* problem, ceres::Manifold* manifold, double* a, double* b = nullptr) {
  if (manifold == nullptr) return;
  problem->SetManifold(a, manifold);
  if (b != nullptr) problem->SetManifold(b, manifold);
}
inline Eigen::Quaterniond CheckedUnit(const Eigen::Quaterniond& q) {
  const double n = q.coeffs().norm();
  if (!q.coeffs().allFinite() || !(n > 1e-12)) throw std::invalid_argument("quaternion cannot be normalised");
  return Eigen::Quaterniond(q.coeffs() / n);
}
}  // namespace internal3d

// The 2D header's SE(2) error on the planar parts of two 3D poses, r = U e (U of a 3x3 information).
// For AutoDiffCostFunction<_, 3, 7, 7>.
class PlanarPose3Error {
 public:
  // `measurement` is (dx, dy, dtheta) of the planar Xi^-1 Xj.
  PlanarPose3Error(const Eigen::Vector3d& measurement, const Eigen::Matrix3d& sqrt_information_upper)
      : z_(measurement), u_(sqrt_information_upper), cz_(std::cos(z_[2])), sz_(std::sin(z_[2])) {}

  template <typename T>
  bool operator()(const T* xi, const T* xj, T* residuals) const {
    using std::cos;
    using std::sin;
    T pi[3], pj[3];
    internal3d::PlanarPart(xi, pi);
    internal3d::PlanarPart(xj, pj);
    const T si = sin(pi[2]), ci = cos(pi[2]);
    const T dx = pj[0] - pi[0], dy = pj[1] - pi[1];
    const T ux = ci * dx + si * dy - T(z_[0]);
    const T uy = -si * dx + ci * dy - T(z_[1]);
    Eigen::Matrix<T, 3, 1> e;
    e[0] = T(cz_) * ux + T(sz_) * uy;
    e[1] = T(-sz_) * ux + T(cz_) * uy;
    e[2] = internal3d::WrapAngleT(pj[2] - pi[2] - T(z_[2]));
    Eigen::Map<Eigen::Matrix<T, 3, 1>> r(residuals);
    r = u_.template cast<T>() * e;
    return true;
  }

 private:
  Eigen::Vector3d z_;
  Eigen::Matrix3d u_;
  double cz_, sz_;
};

// A planar prior (an rfslam anchor): PlanarPose3Error with Xi the identity. AutoDiff<_, 3, 7>.
class PlanarPose3PriorError {
 public:
  PlanarPose3PriorError(const Eigen::Vector3d& measurement, const Eigen::Matrix3d& sqrt_information_upper)
      : between_(measurement, sqrt_information_upper) {}
  template <typename T>
  bool operator()(const T* x, T* residuals) const {
    const T origin[7] = {T(0.0), T(0.0), T(0.0), T(0.0), T(0.0), T(0.0), T(1.0)};
    return between_(origin, x, residuals);
  }

 private:
  PlanarPose3Error between_;
};

// Adds g2o's EDGE_SE3:QUAT Xi -> Xj with measurement (dt, dq). `pose_i`, `pose_j` are 7-double blocks;
// `manifold` (e.g. a Pose3Manifold owned by the caller) is set on both when non-null. `loss` may be
// null; its ownership follows the problem's options. Throws std::invalid_argument on invalid input
// instead of letting Ceres abort.
inline ceres::ResidualBlockId AddRelativePose3Edge(ceres::Problem* problem, double* pose_i, double* pose_j,
                                                   const Eigen::Vector3d& dt, const Eigen::Quaterniond& dq,
                                                   const Eigen::Matrix<double, 6, 6>& information,
                                                   ceres::LossFunction* loss, ceres::Manifold* manifold) {
  internal3d::CheckPose3Block(problem, pose_i, manifold);
  internal3d::CheckPose3Block(problem, pose_j, manifold);
  if (pose_i == pose_j) throw std::invalid_argument("an edge must join two different poses");
  if (!dt.allFinite()) throw std::invalid_argument("edge translation is not finite");
  const Eigen::Quaterniond q = internal3d::CheckedUnit(dq);
  auto* cost = new ceres::AutoDiffCostFunction<RelativePose3Error, 6, 7, 7>(
      new RelativePose3Error(dt, q, SqrtInformationUpper6(information)));
  ceres::ResidualBlockId id = problem->AddResidualBlock(cost, loss, pose_i, pose_j);
  internal3d::SetManifolds(problem, manifold, pose_i, pose_j);
  return id;
}

// A 3D prior on one pose: the edge above from the identity, measurement (t, q).
inline ceres::ResidualBlockId AddPose3Prior(ceres::Problem* problem, double* pose, const Eigen::Vector3d& t,
                                            const Eigen::Quaterniond& q,
                                            const Eigen::Matrix<double, 6, 6>& information,
                                            ceres::LossFunction* loss, ceres::Manifold* manifold) {
  internal3d::CheckPose3Block(problem, pose, manifold);
  if (!t.allFinite()) throw std::invalid_argument("prior translation is not finite");
  const Eigen::Quaterniond qn = internal3d::CheckedUnit(q);
  auto* cost = new ceres::AutoDiffCostFunction<Pose3PriorError, 6, 7>(
      new Pose3PriorError(t, qn, SqrtInformationUpper6(information)));
  ceres::ResidualBlockId id = problem->AddResidualBlock(cost, loss, pose);
  internal3d::SetManifolds(problem, manifold, pose);
  return id;
}

// A planar constraint (an rfslam WiFi loop) between two 3D poses: measurement (dx, dy, dtheta), 3x3
// information on the 2D error.
inline ceres::ResidualBlockId AddPlanarPose3Edge(ceres::Problem* problem, double* pose_i, double* pose_j,
                                                 const Eigen::Vector3d& measurement,
                                                 const Eigen::Matrix3d& information, ceres::LossFunction* loss,
                                                 ceres::Manifold* manifold) {
  internal3d::CheckPose3Block(problem, pose_i, manifold);
  internal3d::CheckPose3Block(problem, pose_j, manifold);
  if (pose_i == pose_j) throw std::invalid_argument("an edge must join two different poses");
  if (!measurement.allFinite()) throw std::invalid_argument("edge measurement is not finite");
  auto* cost = new ceres::AutoDiffCostFunction<PlanarPose3Error, 3, 7, 7>(
      new PlanarPose3Error(measurement, SqrtInformationUpper(information)));
  ceres::ResidualBlockId id = problem->AddResidualBlock(cost, loss, pose_i, pose_j);
  internal3d::SetManifolds(problem, manifold, pose_i, pose_j);
  return id;
}

// A planar prior (an rfslam anchor) on a 3D pose: measurement (x, y, theta).
inline ceres::ResidualBlockId AddPlanarPose3Prior(ceres::Problem* problem, double* pose,
                                                  const Eigen::Vector3d& measurement,
                                                  const Eigen::Matrix3d& information, ceres::LossFunction* loss,
                                                  ceres::Manifold* manifold) {
  internal3d::CheckPose3Block(problem, pose, manifold);
  if (!measurement.allFinite()) throw std::invalid_argument("prior measurement is not finite");
  auto* cost = new ceres::AutoDiffCostFunction<PlanarPose3PriorError, 3, 7>(
      new PlanarPose3PriorError(measurement, SqrtInformationUpper(information)));
  ceres::ResidualBlockId id = problem->AddResidualBlock(cost, loss, pose);
  internal3d::SetManifolds(problem, manifold, pose);
  return id;
}

}  // namespace rfslam

#endif  // RFSLAM_POSE_GRAPH_3D_H_
