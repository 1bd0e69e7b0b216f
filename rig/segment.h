// Segmentation of a mesh over its feature points: the segmentation mesh, then each vertex's
// segment by the geometric method with the topological one resolving ambiguities (the paper's
// section "Segmentation").
#pragma once

#include <vector>

#include "core/mesh.h"
#include "landmarks/features_io.h"
#include "rig/segmentation_mesh.h"

namespace facerig {

enum class SegmentMethod {
  kTopological,  ///< A* paths + BFS only.
  kGeometric,    ///< Pyramids of splitting planes only (deepest pyramid wins).
  kCombined,     ///< Geometric; topological where several pyramids (or none) contain a vertex.
};

struct SegmentOptions {
  SegmentMethod method = SegmentMethod::kCombined;
  /// #V flags of the surface to segment (empty = whole mesh).
  std::vector<bool> region;
  /// Vertices outside every segment (kCombined: outside every path-enclosed segment, i.e. the
  /// strips beyond the border paths, whatever the pyramids say; otherwise: no segment found)
  /// take the segment of the geodesically nearest assigned vertex (growth over the surface,
  /// so never across an opening), so that the whole region is expressive. false: they stay
  /// -1 (non-expressive).
  bool assign_outside = true;
  SegmentationMeshOptions mesh;
  bool Check() const { return mesh.Check(); }
};

/// Result of SegmentMesh(); also what segments.json holds.
struct Segmentation {
  /// #S by 3 feature indices (into Features::items), counter-clockwise seen from outside.
  RowMatrixX3i triangles;
  /// #S by 3 triangle across side k (corners k, k+1), -1 on the border.
  RowMatrixX3i neighbors;
  /// #V segment of each vertex, -1 for the non-expressive area.
  std::vector<int> vertex_segment;
  /// #V geodesic Voronoi cell (feature index) of each vertex, -1 if unreachable.
  std::vector<int> vertex_cell;

  // Report.
  TriangleQuality quality;
  /// Vertices whose geometric and topological segments differ (both defined).
  int disagreements = 0;
  /// Vertices inside several candidate pyramids (resolved topologically).
  int ambiguous = 0;
  /// Vertices outside every pyramid / outside every path-enclosed region.
  int geometric_outside = 0, topological_outside = 0;
  /// Vertices given to the nearest segment by assign_outside.
  int assigned_outside = 0;
  /// kCombined: vertices whose segment did not have their Voronoi feature as a corner (they
  /// are grown from their neighbours with assign_outside instead).
  int foreign = 0;
  int leaked_segments = 0, missing_paths = 0;
  /// Segments with no vertex.
  int empty_segments = 0;
};

/// Segments `mesh` over `features`. Throws InvalidInput on bad options, features that do not
/// index the mesh, or fewer than three features.
Segmentation SegmentMesh(const Mesh& mesh, const Features& features,
                         const SegmentOptions& options = {});

}  // namespace facerig
