// A uniform grid over a point set for radius and nearest-point queries (the neighbourhoods of
// curvature fits, symmetry searches, snapping points to a mesh).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/mesh.h"

namespace facerig {

/// Uniform grid over a point set for radius queries (cell = query radius works best).
class PointGrid {
 public:
  /// `points` (#P by 3) must outlive the grid. `cell` > 0 in the points' units.
  PointGrid(const RowMatrixX3d& points, double cell);
  /// Indices of the points within `radius` of `q` (appended to `out`, which is cleared).
  void Radius(const Eigen::Vector3d& q, double radius, std::vector<int>* out) const;
  /// Nearest point within `max_radius` (-1 if none); `dist` receives its distance.
  int Nearest(const Eigen::Vector3d& q, double max_radius, double* dist = nullptr) const;

 private:
  long long Key(long long ix, long long iy, long long iz) const;
  const RowMatrixX3d& points_;
  double cell_;
  Eigen::Vector3d origin_;
  long long nx_, ny_, nz_;
  std::vector<int> cell_start_, order_;
};

}  // namespace facerig
