// Topological repairs that make an indexed triangle set a manifold, consistently oriented
// surface that ToTriMesh() (core/openmesh_adapter.h) accepts: degenerate and duplicate faces,
// non-manifold edges (fins), inconsistent orientation, non-manifold (bow-tie) vertices.
#pragma once

#include <vector>

#include "core/mesh.h"

namespace facerig {

struct DegenerateFacesResult {
  /// Faces with a repeated vertex index or (near) zero area that were removed.
  int degenerate_faces_removed = 0;
  /// Faces with the vertex set of an earlier face (either orientation) that were removed.
  int duplicate_faces_removed = 0;
  /// Vertices merged into a neighbour to collapse the shortest edge of a zero-area face.
  int vertices_merged = 0;
};

/// Removes degenerate and duplicate faces. A zero-area face with three distinct vertices
/// (area < min_area_mm2, or a needle whose area is < 1e-10 of its longest edge squared) is
/// collapsed along its shortest edge, so no gap is left. `merged_into` (optional) is resized
/// to #V and receives, for each merged vertex, the vertex it was merged into (else -1).
DegenerateFacesResult RemoveDegenerateFaces(Mesh& mesh, double min_area_mm2 = 1e-12,
                                            std::vector<int>* merged_into = nullptr);

struct NonManifoldResult {
  /// Edges shared by more than two faces (found before the fix).
  int nonmanifold_edges = 0;
  /// Faces removed to fix them (fin faces, and faces whose orientation cannot be made consistent).
  int faces_removed = 0;
  /// Faces whose vertex order was reversed to agree with their neighbours.
  int faces_flipped = 0;
  /// Vertices whose faces formed more than one fan (bow-ties), found after the edge fix.
  int nonmanifold_vertices = 0;
  /// Vertices appended to split those (one per extra fan).
  int vertices_added = 0;
};

/// At each non-manifold edge keeps the two faces that belong to the largest manifold patches
/// (preferring opposite orientation) and removes the others; orients each component
/// consistently (the majority orientation wins); splits each non-manifold vertex into one
/// vertex per fan (the largest fan keeps the index, the others get appended copies).
/// Vertex indices of existing vertices never change. `split_from` (optional) gets, for each
/// appended vertex in order, the index of the vertex it was copied from. Requires no degenerate
/// faces with repeated indices (run RemoveDegenerateFaces first).
NonManifoldResult FixNonManifold(Mesh& mesh, std::vector<int>* split_from = nullptr);

/// Only the vertex part of FixNonManifold (after face removals that may create bow-ties).
/// Returns the number of non-manifold vertices split; appends to split_from.
int SplitNonManifoldVertices(Mesh& mesh, std::vector<int>* split_from = nullptr,
                             int* vertices_added = nullptr);

}  // namespace facerig
