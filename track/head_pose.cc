// Rigid head pose (see track/head_pose.h).
#include "track/head_pose.h"

#include <Eigen/Cholesky>
#include <cmath>

#include "core/errors.h"

namespace facerig {

double HeadPose::AngleTo(const HeadPose& other) const {
  const Eigen::AngleAxisd d(rotation.transpose() * other.rotation);
  return std::abs(d.angle()) * 180.0 / M_PI;
}

double HeadPose::DistanceAt(const HeadPose& other, const Eigen::Vector3d& centre) const {
  return (Apply(centre) - other.Apply(centre)).norm();
}

HeadPose PoseFromPoints(const RowMatrixX3d& rig_points, const RowMatrixX3d& take_points) {
  if (rig_points.rows() < 3 || rig_points.rows() != take_points.rows())
    throw InvalidInput("a head pose needs at least 3 point pairs, got " +
                       std::to_string(rig_points.rows()) + " and " +
                       std::to_string(take_points.rows()) + ", PoseFromPoints");
  const Eigen::Matrix<double, 3, Eigen::Dynamic> a = rig_points.transpose();
  const Eigen::Matrix<double, 3, Eigen::Dynamic> b = take_points.transpose();
  const Eigen::Vector3d ca = a.rowwise().mean(), cb = b.rowwise().mean();
  const Eigen::Matrix3d cov = (b.colwise() - cb) * (a.colwise() - ca).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Vector3d s = svd.singularValues();
  if (!(s(1) > 1e-9 * std::max(1.0, s(0))))
    throw InvalidInput(
        "the head pose's point pairs are collinear, PoseFromPoints; "
        "give points that span the face");
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) d(2, 2) = -1;
  HeadPose p;
  p.rotation = svd.matrixU() * d * svd.matrixV().transpose();
  p.translation = cb - p.rotation * ca;
  return p;
}

bool PoseStepOptions::Check() const {
  return point_weight >= 0 && point_weight <= 1 && robust_mm > 0 && std::isfinite(robust_mm);
}

HeadPose PoseStep(const std::vector<PlanePair>& pairs, const PoseStepOptions& options) {
  if (!options.Check()) throw InvalidInput("pose step options out of range, PoseStepOptions");
  // Linearised about the pairs' weighted centre, so rotation and translation are well
  // conditioned: model' = model + w x (model - c) + tau.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double wsum = 0;
  int used = 0;
  for (const auto& p : pairs)
    if (p.weight > 0) {
      c += p.weight * p.model;
      wsum += p.weight;
      ++used;
    }
  if (used < 6 || wsum <= 0) return {};
  c /= wsum;
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  const double pw = options.point_weight;
  for (const auto& p : pairs) {
    if (p.weight <= 0) continue;
    const Eigen::Vector3d q = p.model - c, r = p.model - p.target;
    const double plane = p.normal.dot(r);
    const double mag = std::sqrt(plane * plane + pw * r.squaredNorm());
    const double w = p.weight * (mag > options.robust_mm ? options.robust_mm / mag : 1.0);
    // Rows: the plane residual n.(r + w x q + tau), and sqrt(pw) (r + w x q + tau) per axis.
    Eigen::Matrix<double, 6, 1> j;
    j << q.cross(p.normal), p.normal;
    A += w * j * j.transpose();
    b -= w * j * plane;
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Vector3d e = Eigen::Vector3d::Unit(axis);
      Eigen::Matrix<double, 6, 1> k;
      k << q.cross(e), e;
      A += w * pw * k * k.transpose();
      b -= w * pw * k * r(axis);
    }
  }
  const Eigen::Matrix<double, 6, 1> x = A.ldlt().solve(b);
  if (!x.allFinite()) return {};
  const Eigen::Vector3d omega = x.head<3>();
  HeadPose d;
  const double angle = omega.norm();
  if (angle > 0) d.rotation = Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
  // model' = R (model - c) + c + tau
  d.translation = c - d.rotation * c + x.tail<3>();
  return d;
}

HeadPose Compose(const HeadPose& a, const HeadPose& b) {
  HeadPose p;
  // Re-projected onto SO(3): a take composes thousands of poses, and the velocity start
  // (track_take.cc) amplifies any drift from orthonormality.
  p.rotation = Eigen::Quaterniond(a.rotation * b.rotation).normalized().toRotationMatrix();
  p.translation = a.rotation * b.translation + a.translation;
  return p;
}

}  // namespace facerig
