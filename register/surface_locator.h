// Closest-point queries on a triangle mesh: a uniform grid over the triangles' boxes, exact
// point-triangle distance. Used by the registration (both directions) and by correspond.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/closest_point.h"
#include "core/mesh.h"

namespace facerig {

/// Closest-point queries on a triangle mesh (uniform grid over the triangles' boxes).
class SurfaceLocator {
 public:
  /// Keeps a reference to `mesh`, which must outlive the locator and not change.
  explicit SurfaceLocator(const Mesh& mesh);
  struct Hit {
    int face = -1;  ///< -1 when nothing lies within the search radius
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    double distance = 0.0;
  };
  /// Closest surface point within `max_distance` (+inf = anywhere). `hint_face` (optional,
  /// e.g. the previous answer for a point that moved a little) only speeds the search up.
  Hit Closest(const Eigen::Vector3d& p, double max_distance, int hint_face = -1) const;

 private:
  const Mesh& mesh_;
  Eigen::Vector3d origin_;
  double cell_ = 1.0;
  Eigen::Vector3i dims_;
  std::vector<int> cell_offset_, cell_faces_;
  int CellIndex(int x, int y, int z) const { return (z * dims_.y() + y) * dims_.x() + x; }
};

}  // namespace facerig
