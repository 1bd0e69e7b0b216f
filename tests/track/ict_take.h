// A real-motion take for the tracker: ICT-FaceKit expressions (../shared/data) played over
// time, moved rigidly (yaw to +-15 deg, pitch +-10, translation +-20 mm, smooth) and re-meshed
// per frame (decimated to another topology, vertex order shuffled, a hole cut, noise), with
// the truth: feature positions in the rig's frame and the head pose of every frame.
#pragma once

#include <string>
#include <vector>

#include "rig/rig.h"
#include "track/head_pose.h"

namespace facerig::testing {

struct IctTake {
  bool ok = false;
  Rig rig;
  std::vector<std::string> names;
  /// Per frame: the re-meshed scan (take frame), the true pose, the true feature positions
  /// (rig frame) and the true surface (rig topology, rig frame).
  std::vector<Mesh> scans;
  std::vector<HeadPose> poses;
  std::vector<RowMatrixX3d> features, surfaces;
};

struct IctTakeOptions {
  int frames = 12;
  int features = 150;
  /// Share of the vertices each scan keeps, noise (mm, uniform), hole radius (mm).
  double keep = 0.7;
  double noise_mm = 0.05;
  double hole_mm = 6.0;
  unsigned seed = 7;
};

/// Builds (once per options) the rig of the ICT neutral and the take; `ok` false when the data
/// is absent.
const IctTake& LoadIctTake(const IctTakeOptions& options = {});

}  // namespace facerig::testing
