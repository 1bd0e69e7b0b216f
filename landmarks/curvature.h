// Per-vertex principal curvatures by a quadric fit over a neighbourhood of a chosen radius
// (mm), plus Koenderink's shape index and curvedness.
//
// Why a quadric over a metric ball and not the one-ring (Rusinkiewicz 2004 / discrete
// Laplace-Beltrami): scans are noisy at the 0.1 mm level and meshed at wildly different
// resolutions; a fit over a ball of fixed radius in mm gives the same curvature scale on a
// 5k- and a 500k-vertex mesh and averages the noise away. For radii well below the surface's
// radius of curvature the Euclidean ball is a good stand-in for the geodesic disc; vertices
// whose normal disagrees with the centre's by more than 75 degrees (the other side of a thin
// lip or eyelid) are excluded.
//
// Sign convention: curvatures are positive where the surface bends away from its normal
// (a convex cap such as the nose tip has k1, k2 > 0, shape index +1; a pit such as the inner
// eye corner has shape index -1). Normals are the mesh's vertex normals (outward when the
// faces are counter-clockwise seen from outside).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/mesh.h"
#include "core/point_grid.h"

namespace facerig {

struct CurvatureOptions {
  /// Radius of the fitting ball (mm): the scale of the features looked for (the nose tip
  /// and eye corners are a few mm across). Range (0, 100].
  double radius_mm = 4.0;
  /// Length of one mesh unit in mm (1 for a mesh in mm, 10 for cm, ...). > 0.
  double mm_per_unit = 1.0;
  /// Minimum number of neighbours for a fit; vertices with fewer get NaN.
  int min_neighbors = 8;
  bool Check() const;
};

struct Curvature {
  /// #V principal curvatures (1/mm), k1 >= k2; NaN where not computed.
  Eigen::VectorXd k1, k2;
  /// #V shape index in [-1, 1]: +1 cap, +0.5 ridge, 0 saddle, -0.5 rut (valley), -1 cup.
  Eigen::VectorXd shape_index;
  /// #V curvedness sqrt((k1^2 + k2^2) / 2) (1/mm).
  Eigen::VectorXd curvedness;
  /// #V mean curvature (k1 + k2) / 2 (1/mm).
  Eigen::VectorXd mean;
};

/// Computes curvature at every vertex, or only at `subset` (vertex indices; the others are
/// NaN) when given. Uses mesh.N when present, else area-weighted normals. Throws InvalidInput
/// on bad options or a mesh without faces.
Curvature ComputeCurvature(const Mesh& mesh, const CurvatureOptions& options,
                           const std::vector<int>* subset = nullptr);

}  // namespace facerig
