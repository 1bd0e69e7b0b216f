// A tracked take against its truth: features, head pose, drift and the dense surface.
//
// Frames: every input is in the rig's frame (head motion removed) except the poses, which map
// the rig's frame to the take's (take = R * rig + t, mm). The true vertices of a frame are its
// true mesh in the rig's topology, mapped back to the rig's frame by its true pose.
#pragma once

#include <vector>

#include "rig/evaluate.h"
#include "rig/rig.h"
#include "track/head_pose.h"

namespace facerig {

struct TrackScoreOptions {
  /// A feature counts as moving in a frame when its true position is more than this far from
  /// its rest position (mm), > 0.
  double moving_mm = 1.0;
  bool Check() const { return moving_mm > 0; }
};

struct TrackScore {
  int frames = 0;
  /// Moving (frame, feature) pairs: tracked against true (mean, p95, max), and the features
  /// left at rest against true (the no-tracking reference); every feature's mean.
  int moving = 0;
  double moving_mean_mm = 0, moving_p95_mm = 0, moving_max_mm = 0;
  double rest_mean_mm = 0, rest_p95_mm = 0;
  double all_mean_mm = 0;
  /// Head pose against the truth: angle (deg) and distance at the rest mesh's centroid (mm).
  double pose_max_deg = 0, pose_mean_deg = 0, pose_max_mm = 0, pose_mean_mm = 0;
  /// Mean moving-feature error of the first and the last quarter of the frames (drift).
  double first_quarter_mm = 0, last_quarter_mm = 0;
  /// Eq. (6) of the tracked features and of the true features against the true vertices,
  /// pooled over the frames on `mask`.
  ErrorStats surface_tracked, surface_exact;
};

/// Scores `tracked` (per frame #F by 3 feature positions) and `tracked_poses` against
/// `truth` (per frame #V by 3, rig topology) and `truth_poses`. `mask` (#V, empty = all)
/// selects the surface's scored vertices. Throws InvalidInput on mismatched counts or shapes.
TrackScore ScoreTrackedTake(const Rig& rig, const std::vector<RowMatrixX3d>& tracked,
                            const std::vector<HeadPose>& tracked_poses,
                            const std::vector<RowMatrixX3d>& truth,
                            const std::vector<HeadPose>& truth_poses,
                            const std::vector<bool>& mask, const TrackScoreOptions& options = {});

}  // namespace facerig
