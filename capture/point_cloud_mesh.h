// Surface from a point cloud: normals (PCA of the k nearest neighbours, or the cloud's own),
// oriented toward the viewpoint of each point, screened Poisson reconstruction (PCL), trimmed to
// where the input points are dense, coloured from the nearest input point. PCL stays inside
// point_cloud_mesh.cc; this interface uses only facerig::Mesh.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/mesh.h"

namespace facerig {

struct PointCloudMeshOptions {
  /// Octree depth of the Poisson solver (5..12); cells are ~ bbox / 2^depth.
  int poisson_depth = 9;
  /// Minimum number of points per octree node (>= 1); higher smooths noisy clouds.
  double samples_per_node = 2.0;
  /// Neighbours for normal estimation and the spacing estimate (>= 5).
  int neighbours = 16;
  /// Recompute normals even when the cloud has them.
  bool recompute_normals = false;
  /// Poisson vertices farther than this many times the median point spacing from every input
  /// point are trimmed (> 0).
  double trim_factor = 2.5;
  /// Pieces with fewer faces than this are dropped after trimming (>= 0).
  int min_component_faces = 200;
  /// Worker threads for normals (0 = all cores).
  int num_threads = 0;
  bool Check() const;
};

/// Meshes `cloud` (V; N and C used when present; faces ignored).
/// @param viewpoints  #V world positions of a camera that saw each point (normals are flipped
///                    toward it), or one position for all, or empty: a viewpoint is guessed on
///                    the convex side of the cloud (a face scan bulges toward its cameras).
/// Throws InvalidInput for fewer than 20 points or bad options, SolverError if Poisson fails.
Mesh MeshPointCloud(const Mesh& cloud, const std::vector<Eigen::Vector3d>& viewpoints,
                    const PointCloudMeshOptions& options = {});

/// `facerig capture --points FILE`: reads a PLY/OBJ/... point cloud (faces, if any, ignored)
/// and meshes it with a guessed viewpoint unless the file has normals.
Mesh CapturePoints(const std::string& path, const PointCloudMeshOptions& options = {});

}  // namespace facerig
