#include "landmarks/expressive_region.h"

#include <string>

#include "core/errors.h"
#include "landmarks/sample_features.h"

namespace facerig {

std::vector<bool> ExpressiveRegion(const Mesh& mesh, const std::vector<int>& landmark_vertices,
                                   const ExpressiveRegionOptions& options) {
  if (!options.Check()) {
    throw InvalidInput("invalid expressive-region margin " + std::to_string(options.margin_mm) +
                       " mm; use a positive margin");
  }
  if (landmark_vertices.empty()) {
    throw InvalidInput("no landmarks to grow the expressive region from; run facerig landmarks");
  }
  for (int v : landmark_vertices) {
    if (v < 0 || v >= mesh.num_vertices()) {
      throw InvalidInput("landmark vertex " + std::to_string(v) + " is outside the mesh of " +
                         std::to_string(mesh.num_vertices()) +
                         " vertices; the landmarks belong to another mesh");
    }
  }
  const std::vector<double> dist = GeodesicDistances(mesh, landmark_vertices);
  std::vector<bool> region(mesh.num_vertices(), false);
  for (int v = 0; v < mesh.num_vertices(); ++v) region[v] = dist[v] <= options.margin_mm;
  return region;
}

}  // namespace facerig
