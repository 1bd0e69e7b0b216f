// Hole filling after Liepa, "Filling holes in meshes" (SGP 2003): a minimum-weight
// triangulation of each hole's boundary loop (weight = largest dihedral angle, then area),
// refinement that matches the density of the surrounding mesh (centroid splits plus Delaunay
// edge swaps), then fairing: the inner vertices solve a uniform bi-Laplacian (or Laplacian)
// system with the surrounding rings fixed, so the patch joins the surface smoothly.
// Filled vertices get colours (and UVs) interpolated harmonically from the hole's rim.
#pragma once

#include <vector>

#include "core/mesh.h"

namespace facerig {

enum class Fairing { kNone, kLaplacian, kBiLaplacian };

struct FillHolesOptions {
  /// Holes with more boundary edges than this are left open; in [3, 1000].
  int max_hole_edges = 300;
  /// Holes whose diameter (largest distance between two rim vertices, mm) exceeds this are
  /// left open; 0 = no diameter limit. The default leaves eye and mouth openings alone.
  double max_hole_diameter_mm = 12.0;
  /// Liepa's refinement (density matching); without it the patch is the bare triangulation.
  bool refine = true;
  Fairing fairing = Fairing::kBiLaplacian;
  bool Check() const;
};

struct FillHolesResult {
  /// Boundary loops that are holes. The longest loop of each component is its outer border,
  /// unless its extent is under a quarter of the component's (a closed surface with holes).
  int holes_found = 0;
  int holes_filled = 0;
  /// Holes left open because they exceed max_hole_edges or max_hole_diameter_mm.
  int holes_too_large = 0;
  /// Holes that could not be triangulated without creating a non-manifold edge.
  int holes_failed = 0;
  int vertices_added = 0;
  int faces_added = 0;
  /// Indices of the appended (filled) vertices.
  std::vector<int> new_vertices;
};

/// Fills holes of a manifold, consistently oriented mesh (run FixNonManifold first).
/// Existing vertices keep their indices; new vertices and faces are appended.
FillHolesResult FillHoles(Mesh& mesh, const FillHolesOptions& options);

}  // namespace facerig
