// Dense feature points by geodesic farthest-point sampling (FPS), seeded with fiducials.
//
// Distances are geodesic along the surface: Dijkstra over mesh edges, corrected inside each
// triangle by the planar-unfolding update of fast marching (a virtual source seen through the
// opposite edge), which removes most of the metrication error of pure edge paths (about 8% on
// regular grids, under 1% with the correction). Distances never jump across openings: only
// edges and faces whose vertices all lie in the region are used.
//
// Deterministic: ties are broken by the lowest vertex index.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"
#include "landmarks/features_io.h"

namespace facerig {

/// Edge and face adjacency of a triangle mesh (indices only; positions are read from the mesh
/// each time, so the mesh must outlive the graph and keep its size).
struct SurfaceGraph {
  const Mesh* mesh = nullptr;
  /// CSR vertex -> neighbour vertices, with edge lengths (mm).
  std::vector<int> adj_offset, adj;
  std::vector<double> adj_length;
  /// CSR vertex -> incident faces.
  std::vector<int> vf_offset, vf;
};

/// Builds the adjacency; throws InvalidInput on face indices out of range.
SurfaceGraph BuildSurfaceGraph(const Mesh& mesh);

/// Multi-source geodesic distances (mm). `dist` (#V) holds current distances and is only
/// lowered (pass +inf for a fresh run: incremental runs are how FPS stays fast); `label`
/// (#V, optional) receives first_label + the index into `sources` of the source
/// each vertex is closest to (the geodesic Voronoi cell). `region` (#V, or empty = all)
/// restricts the surface. Unreached vertices keep +inf and their label.
void UpdateGeodesicDistances(const SurfaceGraph& graph, const std::vector<int>& sources,
                             const std::vector<bool>& region, std::vector<double>& dist,
                             std::vector<int>* label = nullptr, int first_label = 0);

/// Convenience: fresh distances from `sources`, and their Voronoi labels (index into sources).
std::vector<double> GeodesicDistances(const Mesh& mesh, const std::vector<int>& sources,
                                      const std::vector<bool>& region = {},
                                      std::vector<int>* label = nullptr);

struct SampleFeaturesOptions {
  /// Total number of features including the seeds (0 = no count limit, use spacing).
  int count = 300;
  /// Stop when every region vertex is within this geodesic distance (mm) of a feature
  /// (0 = no spacing limit, use count). With both set, whichever is reached first stops.
  double spacing_mm = 0.0;
  bool Check() const;
};

struct SamplingStats {
  int count = 0;
  /// Largest geodesic distance (mm) from a region vertex to its nearest feature.
  double coverage_radius_mm = 0.0;
  /// Geodesic distance from each feature to its nearest other feature (through the shared
  /// Voronoi boundary): minimum, mean and maximum over features (mm).
  double min_spacing_mm = 0.0, mean_spacing_mm = 0.0, max_spacing_mm = 0.0;
};

/// Farthest-point sampling over `region` (#V flags, empty = all vertices) seeded with
/// `seeds` (kept first, in order). Returns vertex indices: the seeds, then the samples in the
/// order picked. Throws InvalidInput on bad options, a seed out of range / outside the region
/// / repeated, a count below the number of seeds, or an empty region.
std::vector<int> FarthestPointSampling(const Mesh& mesh, const std::vector<int>& seeds,
                                       const std::vector<bool>& region,
                                       const SampleFeaturesOptions& options,
                                       SamplingStats* stats = nullptr);

/// Spacing statistics of a given feature set over the region.
SamplingStats ComputeSamplingStats(const Mesh& mesh, const std::vector<int>& features,
                                   const std::vector<bool>& region = {});

/// FPS packaged as a feature set: ids 0..n-1, the seeds named by `seed_names`.
Features SampleFeatures(const Mesh& mesh, const std::vector<int>& seeds,
                        const std::vector<std::string>& seed_names, const std::vector<bool>& region,
                        const SampleFeaturesOptions& options, SamplingStats* stats = nullptr);

}  // namespace facerig
