// The expressive face region that features are sampled over: every vertex within a
// geodesic distance of the fiducial landmarks.
#pragma once

#include <vector>

#include "core/mesh.h"

namespace facerig {

struct ExpressiveRegionOptions {
  /// Geodesic margin (mm) around the landmarks, > 0. The default reaches the whole face of an
  /// adult (forehead, cheeks, jaw angle, under the chin) from the 15 fiducials, and leaves out
  /// the back of the head, the ears and the neck of a full-head scan. Smaller margins leave
  /// parts of the moving face without features (on the synthetic faces 35 mm gave 3 mm mean
  /// error on jaw_open against 0.3 mm at 80 mm).
  double margin_mm = 80.0;
  bool Check() const { return margin_mm > 0 && margin_mm < 1e6; }
};

/// #V flags: vertices whose geodesic distance (along mesh edges, landmarks/sample_features.h)
/// from the nearest of `landmark_vertices` is at most options.margin_mm. Throws InvalidInput on
/// an empty landmark list, an index out of range or bad options.
std::vector<bool> ExpressiveRegion(const Mesh& mesh, const std::vector<int>& landmark_vertices,
                                   const ExpressiveRegionOptions& options = {});

}  // namespace facerig
