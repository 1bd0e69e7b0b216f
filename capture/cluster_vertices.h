// Vertex clustering (Rossignac and Borrel 1993): one vertex per occupied cell of a cubic grid,
// at the mean position and colour of the vertices in it; faces whose corners fall in fewer
// than three cells are dropped, as are repeats. Linear time, for meshes that are only looked
// at (the viewer's copies of a take's scans), where quadric decimation (capture/decimate.h)
// would cost more than the look is worth.
#pragma once

#include "core/mesh.h"

namespace facerig {

struct ClusterVerticesOptions {
  /// Edge of a grid cell (mm, > 0).
  double cell_mm = 2.0;
  bool Check() const;
};

struct ClusterVerticesResult {
  Mesh mesh;  // positions and colours (when the input has them); no normals or UVs
  int cells = 0;
};

/// Clusters `mesh` (mm). Throws InvalidInput on bad options or a mesh with non-finite positions.
ClusterVerticesResult ClusterVertices(const Mesh& mesh, const ClusterVerticesOptions& options = {});

}  // namespace facerig
