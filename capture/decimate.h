// Decimation to a target vertex count: OpenMesh's Decimater with quadric error metrics
// (Garland and Heckbert 1997) by halfedge collapses, so surviving vertices keep their
// positions and colours.
#pragma once

#include <vector>

#include "core/mesh.h"

namespace facerig {

struct DecimateOptions {
  /// Target number of vertices; 0 = no decimation (>= 0). A mesh already at or below
  /// the target is left as it is.
  int target_vertices = 0;
  /// Keep boundary vertices (the scan's border and open holes keep their shape).
  bool keep_boundary = true;
  /// Refuse collapses that turn a face normal by more than this (degrees, (0, 180]).
  double max_normal_deviation_deg = 60.0;
  bool Check() const;
};

struct DecimateResult {
  int vertices_removed = 0;
  int faces_removed = 0;
};

/// Decimates a manifold mesh (ToTriMesh must accept it). Surviving vertices keep their relative
/// order; `new_from_old` (optional) receives #V (before) entries: the new index, or -1 for a
/// collapsed vertex. Vertex colours survive; UVs become one UV per face corner; normals are
/// recomputed if the mesh had them.
DecimateResult Decimate(Mesh& mesh, const DecimateOptions& options,
                        std::vector<int>* new_from_old = nullptr);

}  // namespace facerig
