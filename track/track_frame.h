// Tracking one frame of a take with the rig as the deformation model: alternate closest
// points on the frame (rejected by distance, normal angle and the frame's borders), a rigid
// pose step on the regions that move least with expression, and the feature solve of
// track/feature_solve.h. Frames: the rig's (rest) frame and the take's, take = pose(rig).
#pragma once

#include <memory>
#include <vector>

#include "register/surface_locator.h"
#include "rig/rig.h"
#include "track/feature_solve.h"
#include "track/head_pose.h"

namespace facerig {

struct TrackFrameOptions {
  /// Closest-point rounds per frame (>= 1); the first `pose_rounds` of them move the pose only.
  int iterations = 10;
  int pose_rounds = 3;
  /// Correspondences farther than this (mm) or whose normals differ by more than the angle
  /// are rejected; so are frame points on the frame's border (holes, the cut edge).
  double max_distance_mm = 10.0;
  double max_normal_angle_deg = 60.0;
  bool reject_border = true;
  /// Pose step weight of vertices outside the stable region (the stable region has 1), [0, 1].
  double unstable_pose_weight = 0.05;
  /// Residual (mm) beyond which a correspondence is down-weighted in the feature solve (Huber).
  double robust_mm = 1.0;
  /// Weight of each landmark pull (rig landmark vertex to the landmark found on the frame),
  /// relative to one vertex's surface term (>= 0).
  double landmark_weight = 20.0;
  /// Weight of |D - D_previous|^2 per feature (>= 0).
  double temporal_weight = 0.02;
  PoseStepOptions pose;
  bool Check() const;
};

/// What tracking needs of a rig, built once per take.
struct TrackModel {
  /// Keeps a reference to `rig`. `stable` (#V, in [0, 1]): each vertex's pose weight before
  /// TrackFrameOptions::unstable_pose_weight; `centre`: the face's centre (rig frame), where
  /// pose errors are stated.
  TrackModel(const Rig& rig, std::vector<double> stable, const Eigen::Vector3d& centre,
             const FeatureSolveOptions& solve = {}, double anchor_weight = kDefaultAnchorWeight);
  /// Weight of |x_i - rest_i|^2 on stable vertices in the feature solve (FeatureSolver).
  static constexpr double kDefaultAnchorWeight = 1.0;
  const Rig& rig;
  RigEvaluator eval;
  FeatureSolver solver;
  std::vector<double> stable;
  Eigen::Vector3d centre;
};

/// A frame ready for closest-point queries (keeps a reference to `mesh`).
struct FrameSurface {
  /// Borders of holes shorter than this (mm) are not borders: a capture's pinholes (pixels
  /// that did not decode) hide no surface, and rejecting matches around each would leave
  /// little of a raw scan.
  static constexpr double kMinBorderLoopMm = 10.0;
  explicit FrameSurface(const Mesh& mesh);
  const Mesh& mesh;
  SurfaceLocator locator;
  RowMatrixX3d face_normals;
  std::vector<bool> border_face;
};

struct FrameFit {
  HeadPose pose;
  /// #F by 3 feature displacements (rig frame).
  RowMatrixX3d displacements;
  /// Per rig vertex: distance (mm) to the frame at the last round, +inf where it had no
  /// accepted correspondence.
  Eigen::VectorXd residual;
  /// Median and 95th percentile of the accepted residuals (mm), and the share of the rig's
  /// face region (its segmented vertices; every vertex of a rig without segments) with an
  /// accepted correspondence: a scan sees the face, not the back of the head.
  double median_mm = 0, p95_mm = 0, coverage = 0;
};

/// A rig vertex that should land on a point found on the frame (take frame), e.g. a landmark.
struct FrameLandmark {
  int vertex = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
};

/// Tracks one frame from `pose` and `displacements` (the previous frame's, or the rest: zero);
/// `previous` (nullptr = none) is the temporal term's reference; `landmarks` pull their rig
/// vertices in the feature solve. Throws InvalidInput on bad options or shapes.
FrameFit TrackFrame(const TrackModel& model, const FrameSurface& frame, const HeadPose& pose,
                    const RowMatrixX3d& displacements, const RowMatrixX3d* previous,
                    const std::vector<FrameLandmark>& landmarks,
                    const TrackFrameOptions& options = {});

}  // namespace facerig
