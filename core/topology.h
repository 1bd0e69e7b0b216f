// Topology statistics of an indexed triangle mesh (works on non-manifold input).
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <vector>

#include "core/mesh.h"

namespace facerig {

struct TopologyStats {
  int vertices = 0;
  int faces = 0;
  int edges = 0;
  /// Connected components over faces sharing a vertex (isolated vertices not counted).
  int components = 0;
  int isolated_vertices = 0;
  /// Closed loops of boundary edges (edges with exactly one face).
  int boundary_loops = 0;
  int boundary_edges = 0;
  /// Edges with more than two faces.
  int nonmanifold_edges = 0;
  /// Vertices whose one-ring of faces is not a single fan (includes bow-ties).
  int nonmanifold_vertices = 0;
  /// Faces with a repeated vertex index or (near) zero area (< 1e-12 mm^2).
  int degenerate_faces = 0;
  /// Faces with the same vertex set as an earlier face.
  int duplicate_faces = 0;
  Eigen::Vector3d bbox_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d bbox_max = Eigen::Vector3d::Zero();
};

TopologyStats ComputeTopologyStats(const Mesh& mesh);

/// Per-face component label in [0, #components) over faces sharing a vertex;
/// sizes[k] = number of faces of component k.
std::vector<int> FaceComponents(const Mesh& mesh, std::vector<int>* sizes = nullptr);

/// Boundary loops as ordered vertex-index lists (manifold boundary edges only).
std::vector<std::vector<int>> BoundaryLoops(const Mesh& mesh);

nlohmann::json ToJson(const TopologyStats& stats);

}  // namespace facerig
