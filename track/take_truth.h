// The truth of a take (`facerig.take`, the take.json that `facerig synth --take` writes; format
// in docs/pipeline.md, "Synthetic takes"): per frame its name, true mesh, head pose and
// expression weights. Frames: the head pose maps the rest (rig) frame to the take's,
// take = R * rest + t (mm); each true mesh is in the take frame, in the neutral's topology and
// vertex order.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "track/head_pose.h"

namespace facerig {

struct TakeTruthFrame {
  std::string name;
  /// The true mesh's path (inside take.json's folder).
  std::string truth_mesh;
  HeadPose pose;
  /// Non-zero expression weights of the frame.
  std::map<std::string, double> weights;
};

struct TakeTruth {
  /// The neutral's vertex count: the topology every true mesh has.
  int neutral_vertices = 0;
  std::vector<TakeTruthFrame> frames;
};

/// Reads `path`. Throws InvalidInput (not JSON, another format or version, units other than
/// mm, a frame without name, truth or head pose, a rotation that is not one, a truth path that
/// leaves the file's folder) or IoError (unreadable), naming the file.
TakeTruth ReadTakeTruth(const std::string& path);

}  // namespace facerig
