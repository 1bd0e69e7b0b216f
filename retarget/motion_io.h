// Actor feature motion and its file.
//
// FeatureMotion file, facerig.motion (JSON, version 1):
//   {"format":"facerig.motion","version":1,"units":"mm","features":F,
//    "ids":[k0,k1,...]                        optional: the F feature ids, in column order
//    "frames":[{"name":"frame_0000","positions":[[x,y,z], ... F rows],
//               "head_pose":{"rotation":[[r00,r01,r02],[..],[..]],"translation":[x,y,z]},
//                                              optional (facerig track): take = R * rig + t
//               "fit":{"residual_median_mm":m,"residual_p95_mm":p,"coverage":c,
//                      "start":"landmarks|previous|centroid","flags":["residual",...]}
//                                              optional (facerig track)
//              }, ...]}
// Positions are absolute feature positions (mm) in the actor's (rig's) frame, head motion
// removed where the file has head poses, in the order of the
// actor's features.json (or of "ids" when given). Displacements are taken against the actor's
// neutral feature positions. "units" must be "mm". The reader rejects another format or
// version, a row count that differs from "features", non-finite values, and an empty or
// missing "frames"/"name".
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/mesh.h"

namespace facerig {

/// The rigid head pose of a frame: take = rotation * rig + translation (mm).
struct MotionHeadPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

/// How well a tracked frame fits its scan.
struct MotionFrameFit {
  double residual_median_mm = 0, residual_p95_mm = 0, coverage = 0;
  std::string start;
  std::vector<std::string> flags;
};

/// A sequence of actor feature positions.
struct FeatureMotion {
  /// Feature ids of the columns (empty = the actor feature order, unnamed).
  std::vector<int> ids;
  std::vector<std::string> frame_names;
  /// Per frame, #F by 3 absolute positions (mm).
  std::vector<RowMatrixX3d> frames;
  /// Empty, or one per frame (all frames or none).
  std::vector<MotionHeadPose> head_poses;
  std::vector<MotionFrameFit> fits;
  int num_features() const {
    return frames.empty() ? static_cast<int>(ids.size()) : static_cast<int>(frames[0].rows());
  }
  int num_frames() const { return static_cast<int>(frames.size()); }
};

/// Throws InvalidInput naming the first inconsistency (`where` names the source).
void ValidateMotion(const FeatureMotion& motion, const std::string& where);
std::string MotionToJsonText(const FeatureMotion& motion);
FeatureMotion MotionFromJsonText(const std::string& text, const std::string& where);
/// Atomic write; IoError on failure.
void WriteMotion(const std::string& path, const FeatureMotion& motion);
/// IoError if missing, InvalidInput if malformed.
FeatureMotion ReadMotion(const std::string& path);

}  // namespace facerig
