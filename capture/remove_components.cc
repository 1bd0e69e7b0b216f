#include "capture/remove_components.h"

#include <cmath>
#include <limits>

#include "capture/mesh_edit.h"
#include "core/errors.h"
#include "core/topology.h"

namespace facerig {

bool RemoveComponentsOptions::Check() const {
  return std::isfinite(min_component_fraction) && min_component_fraction >= 0 &&
         min_component_fraction < 1;
}

RemoveComponentsResult RemoveComponents(Mesh& mesh, const RemoveComponentsOptions& options) {
  if (!options.Check()) {
    throw InvalidInput("min_component_fraction " + std::to_string(options.min_component_fraction) +
                       " out of range, component removal; use a value in [0, 1)");
  }
  RemoveComponentsResult result;
  std::vector<int> sizes;
  const std::vector<int> label = FaceComponents(mesh, &sizes);
  const int nc = static_cast<int>(sizes.size());
  result.components = nc;
  if (nc <= 1) return result;

  std::vector<double> area(nc, 0.0);
  std::vector<double> nearest(nc, std::numeric_limits<double>::infinity());
  const auto [lo, hi] = BoundingBox(mesh);
  const Eigen::Vector3d centre = 0.5 * (lo + hi);
  double total = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const double fa = 0.5 * (b - a).cross(c - a).norm();
    area[label[f]] += fa;
    total += fa;
    const double d = ((a + b + c) / 3.0 - centre).norm();
    nearest[label[f]] = std::min(nearest[label[f]], d);
  }
  int keep = 0;
  for (int k = 1; k < nc; ++k)
    if (area[k] > area[keep]) keep = k;
  if (options.keep == KeepComponent::kNearestCentre) {
    for (int k = 0; k < nc; ++k) {
      if (area[k] < options.min_component_fraction * total) continue;
      if (nearest[k] < nearest[keep]) keep = k;
    }
  }
  std::vector<bool> remove(mesh.num_faces(), false);
  for (int f = 0; f < mesh.num_faces(); ++f) remove[f] = label[f] != keep;
  for (int k = 0; k < nc; ++k) {
    if (k == keep) continue;
    if (area[k] < options.min_component_fraction * total) {
      ++result.islands_removed;
      result.island_faces_removed += sizes[k];
    } else {
      ++result.large_components_removed;
      result.large_component_faces_removed += sizes[k];
    }
  }
  RemoveFaces(mesh, remove);
  return result;
}

}  // namespace facerig
