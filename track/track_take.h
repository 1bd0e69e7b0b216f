// `facerig track`: a take (one mesh per frame, in the take's frame, any topology) into the
// actor's feature motion in the rig's frame and the head pose per frame (take = R * rig + t).
// Each frame starts from the previous frame's pose and features; the first frame, and a frame
// after a flagged one, start from the pose that maps the rig's landmarks onto landmarks
// detected on the frame. Every frame's energy is tied to the rest shape (rest and membrane
// terms of track/feature_solve.h), so errors do not accumulate from frame to frame.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "landmarks/detect_fiducials.h"
#include "register/nonrigid_icp.h"
#include "track/track_frame.h"

namespace facerig {

struct TrackOptions {
  TrackFrameOptions frame;
  FeatureSolveOptions solve;
  /// Landmarks on the rest mesh and on frames that need a fresh start (no dlib by default:
  /// the fiducials from curvature and colour suffice for a pose).
  DetectLandmarksOptions landmarks = [] {
    DetectLandmarksOptions l;
    l.use_dlib = false;
    l.output_dlib68 = false;
    return l;
  }();
  /// A frame is flagged when its residual p95 (mm) is above this or its coverage (share of
  /// the rig's face region with an accepted correspondence, FrameFit) below `flag_coverage`.
  double flag_p95_mm = 2.0;
  /// Find landmarks on every frame and pull the rig's landmarks onto them (else only on
  /// frames that start afresh, for the pose).
  bool landmarks_every_frame = false;
  /// Extra pose-only closest-point rounds on a frame that starts afresh (the first, or after a
  /// flagged one): its start pose comes from landmarks, a few degrees off (>= 0).
  int fresh_pose_rounds = 30;
  double flag_coverage = 0.5;
  /// Also register the rest mesh densely onto each frame beyond eq. (6) (TrackedFrame::dense),
  /// starting from the tracked surface.
  bool dense = false;
  RegisterOptions dense_options = [] {
    RegisterOptions r;
    r.stiffness_start = 5.0;
    r.stiffness_end = 0.5;
    r.stiffness_steps = 3;
    r.iterations_per_step = 2;
    r.max_distance = 5.0;
    return r;
  }();
  bool Check() const;
};

struct TrackedFrame {
  std::string name;
  HeadPose pose;
  /// #F by 3 feature displacements and positions, rig frame (mm).
  RowMatrixX3d displacements, positions;
  double median_mm = 0, p95_mm = 0, coverage = 0;
  /// How the frame started: "landmarks", "previous" or "centroid".
  std::string start;
  /// "residual" (p95 over flag_p95_mm), "coverage" (under flag_coverage).
  std::vector<std::string> flags;
  /// With TrackOptions::dense: #V by 3 rest-mesh vertices registered onto the frame, rig frame.
  RowMatrixX3d dense;
};

/// Seconds spent per part, summed over the frames.
struct TrackTimes {
  double load = 0, surface = 0, landmarks = 0, fit = 0, dense = 0;
};

struct TrackResult {
  std::vector<TrackedFrame> frames;
  TrackTimes seconds;
  int flagged = 0;
  /// The rest mesh's landmarks (rig frame) used for the stable region and fresh starts.
  std::vector<Landmark> rest_landmarks;
};

/// Per rest vertex, 1 in the region that moves least with expression (forehead above the
/// brows, the nose's bridge and dorsum, from `landmarks` of `rest`), else 0; all 1 when the
/// landmarks it needs are missing.
std::vector<double> StableRegion(const Mesh& rest, const std::vector<Landmark>& landmarks);

/// Loads frame i (0-based) as a mesh in mm (the take's frame).
using FrameLoader = std::function<Mesh(int)>;

/// Tracks `names.size()` frames (at least one). Throws InvalidInput on bad options, a frame
/// that is not a face or lies too far from the rig to start (naming the frame).
TrackResult TrackTake(const Rig& rig, const std::vector<std::string>& names,
                      const FrameLoader& load, const TrackOptions& options = {});

}  // namespace facerig
