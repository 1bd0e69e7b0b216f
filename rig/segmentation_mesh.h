// The segmentation mesh: a triangulation of the feature points that follows the surface.
//
// Built as the dual of the geodesic Voronoi diagram of the features: every mesh face whose
// three vertices lie in three different Voronoi cells yields the triangle of those three
// features (oriented like the face). Cells only touch across the surface, so a triangle never
// bridges an opening (mouth, eyes) the surface does not cross. Non-manifold leftovers
// (degree-4 Voronoi vertices give both diagonals) are removed greedily, keeping the
// better-shaped triangles first; zero-area triangles are dropped.
#pragma once

#include <vector>

#include "core/mesh.h"

namespace facerig {

struct SegmentationMeshOptions {
  /// Triangles whose smallest angle is below this (degrees) are dropped as degenerate.
  double min_angle_deg = 0.5;
  /// Triangles with an edge whose geodesic length (through the two Voronoi cells) exceeds
  /// this multiple of its chord are dropped: such an edge goes round an opening (a mouth
  /// corner) and its chord would bridge it.
  double max_detour = 1.5;
  bool Check() const { return min_angle_deg >= 0.0 && min_angle_deg < 60.0 && max_detour >= 1.0; }
};

/// Shape statistics of a triangle set (angles in degrees, lengths in mm).
struct TriangleQuality {
  int triangles = 0;
  double min_angle_deg = 0.0, mean_min_angle_deg = 0.0, max_angle_deg = 0.0;
  double min_edge_mm = 0.0, mean_edge_mm = 0.0, max_edge_mm = 0.0;
  /// Edges with one triangle / two triangles.
  int boundary_edges = 0, interior_edges = 0;
  /// Candidate triangles removed to keep the triangulation manifold, or as degenerate.
  int removed_nonmanifold = 0, removed_degenerate = 0;
  /// Candidate triangles removed because an edge detours round an opening.
  int removed_detour = 0;
};

struct SegmentationMesh {
  /// #S by 3 indices into the feature list, counter-clockwise seen from outside.
  RowMatrixX3i triangles;
  /// #S by 3: triangle across side k (corners k, k+1), or -1 on the border.
  RowMatrixX3i neighbors;
  /// #S mesh face where the three Voronoi cells of the triangle meet.
  std::vector<int> junction_face;
  /// #V geodesic Voronoi cell (feature index) of each vertex, -1 if unreachable.
  std::vector<int> vertex_cell;
  /// #V geodesic distance (mm) to that feature.
  std::vector<double> vertex_distance;
  TriangleQuality quality;
};

/// Builds the segmentation mesh of `feature_vertices` (#F vertex indices into mesh) over
/// `region` (#V flags, empty = whole mesh). Throws InvalidInput on fewer than 3 features,
/// indices out of range or repeated, bad options, or when no triangle can be formed.
SegmentationMesh BuildSegmentationMesh(const Mesh& mesh, const std::vector<int>& feature_vertices,
                                       const std::vector<bool>& region,
                                       const SegmentationMeshOptions& options = {});

/// #S by 3 neighbour table of a triangle set (side k = corners k, k+1). Throws InvalidInput if
/// an edge is shared by more than two triangles.
RowMatrixX3i ComputeTriangleNeighbors(const RowMatrixX3i& triangles);

/// Angles and edge lengths of `triangles` over `points` (#P by 3, mm).
TriangleQuality ComputeTriangleQuality(const RowMatrixX3d& points, const RowMatrixX3i& triangles);

}  // namespace facerig
