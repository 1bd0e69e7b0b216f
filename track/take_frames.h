// The frames of a take folder, in name order: each a mesh file (PLY / OBJ / STL / OFF, any
// topology) or a capture folder that `facerig capture` reads (stereo: left.png, right.png,
// calibration.yml; structured light: cam0/, cam1/, calibration.yml; multi-view: images/).
// One take holds one kind of frame. Frame names are the file or folder stems.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"

namespace facerig {

enum class TakeFrameKind { kMesh, kStereo, kStructuredLight, kMultiview };

/// "mesh", "stereo", "structured_light", "multiview".
const char* TakeFrameKindName(TakeFrameKind kind);

struct TakeFrame {
  std::string path, name;
  TakeFrameKind kind = TakeFrameKind::kMesh;
};

/// The take's frames (files and folders that are neither are skipped; hidden ones too).
/// Throws IoError when `dir` is not a folder, InvalidInput when it holds no frame, frames of
/// two kinds, or names that cannot name a file (core/safe_path.h).
std::vector<TakeFrame> ListTakeFrames(const std::string& dir);

/// The frame as a mesh in mm: a mesh file scaled by `mm_per_unit`, or the capture folder
/// reconstructed (calibrations are in mm). Throws what the reader or the capture throws.
Mesh LoadTakeFrame(const TakeFrame& frame, double mm_per_unit);

}  // namespace facerig
