// Rigid head pose of a take's frame: the map from the rig's frame to the take's frame,
// take = rotation * rig + translation (mm). Estimated from landmark pairs (Umeyama, no scale)
// and refined by weighted point-to-plane ICP steps (linearised rotation, 6 unknowns).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "core/mesh.h"

namespace facerig {

struct HeadPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& rig) const { return rotation * rig + translation; }
  Eigen::Vector3d Inverse(const Eigen::Vector3d& take) const {
    return rotation.transpose() * (take - translation);
  }
  /// Angle (degrees) of rotation^T * other.rotation, and the distance between where the two
  /// poses put `centre` (mm): how far apart two poses are at the face.
  double AngleTo(const HeadPose& other) const;
  double DistanceAt(const HeadPose& other, const Eigen::Vector3d& centre) const;
};

/// Rigid pose (no scale) taking rig points to take points (#P by 3 each, P >= 3, not
/// collinear). Throws InvalidInput on other shapes or degenerate points.
HeadPose PoseFromPoints(const RowMatrixX3d& rig_points, const RowMatrixX3d& take_points);

/// One point pair of a point-to-plane ICP step: a model point in the take's frame, its
/// closest point on the frame and the frame's unit normal there, and a weight (>= 0).
struct PlanePair {
  Eigen::Vector3d model, target, normal;
  double weight = 1.0;
};

struct PoseStepOptions {
  /// Share of the point-to-point distance added to the point-to-plane one (keeps sliding
  /// along a flat region bounded), in [0, 1].
  double point_weight = 0.05;
  /// Pairs whose residual is over `robust_mm` are down-weighted (Huber), > 0.
  double robust_mm = 1.0;
  bool Check() const;
};

/// The pose correction `delta` (applied as delta * pose) that minimises the weighted
/// point-to-plane distances of `pairs` (linearised about the identity, then made a rotation).
/// Fewer than 6 pairs with weight: the identity.
HeadPose PoseStep(const std::vector<PlanePair>& pairs, const PoseStepOptions& options = {});

/// a * b: first b, then a.
HeadPose Compose(const HeadPose& a, const HeadPose& b);

}  // namespace facerig
