// Joins the motions of consecutive chunks of one take (each `facerig track --frames`) into one
// facerig.motion, in chunk order, and measures the head pose's continuity across the borders.
// Each chunk starts its pose afresh (landmarks), so a border step is the one place a
// discontinuity could appear: it is compared with the steps inside the chunks.
#pragma once

#include <string>
#include <vector>

#include "retarget/motion_io.h"

namespace facerig {

struct MotionJoinOptions {
  /// A border step (rotation in degrees, or motion in mm of the features' centroid) is flagged
  /// when it is over `step_factor` times the largest step inside the chunks, plus the floors.
  double step_factor = 2.0;
  double floor_deg = 0.5;
  double floor_mm = 1.0;
  bool Check() const;
};

/// The head pose's step between two consecutive frames.
struct PoseStep {
  double deg = 0, mm = 0;
};

struct MotionJoinBorder {
  /// The first frame of the later chunk.
  std::string frame;
  PoseStep step;
  bool flagged = false;
};

struct MotionJoinResult {
  FeatureMotion motion;
  /// One per border (chunks - 1); empty when the motions have no head poses.
  std::vector<MotionJoinBorder> borders;
  /// Largest step between consecutive frames inside one chunk.
  PoseStep max_inner;
  int flagged = 0;
};

/// The step of the pose from frame a to frame b, measured at `centre` (rig frame, mm).
PoseStep HeadPoseStep(const MotionHeadPose& a, const MotionHeadPose& b,
                      const Eigen::Vector3d& centre);

/// Throws InvalidInput (naming `where[i]`, the chunk's file) when there are no parts, parts
/// differ in feature ids or count, some have head poses and others not, or two frames share a
/// name.
MotionJoinResult JoinMotions(const std::vector<FeatureMotion>& parts,
                             const std::vector<std::string>& where,
                             const MotionJoinOptions& options = {});

}  // namespace facerig
