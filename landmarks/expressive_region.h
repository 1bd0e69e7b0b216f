// The expressive face region that features are sampled over: every vertex within a
// geodesic distance of the fiducial landmarks.
#pragma once

#include <vector>

#include "core/mesh.h"

namespace facerig {

struct ExpressiveRegionOptions {
  /// Geodesic margin (mm) around the landmarks, > 0. The default reaches the forehead above the
  /// brows, the cheeks and the chin from the 15 fiducials of an adult face.
  double margin_mm = 35.0;
  bool Check() const { return margin_mm > 0 && margin_mm < 1e6; }
};

/// #V flags: vertices whose geodesic distance (along mesh edges, landmarks/sample_features.h)
/// from the nearest of `landmark_vertices` is at most options.margin_mm. Throws InvalidInput on
/// an empty landmark list, an index out of range or bad options.
std::vector<bool> ExpressiveRegion(const Mesh& mesh, const std::vector<int>& landmark_vertices,
                                   const ExpressiveRegionOptions& options = {});

}  // namespace facerig
