// Dense feature points (the basis of the rig) and their JSON file, features.json:
//   {"format":"facerig.features","version":1,"units":"mm",
//    "mesh":{"vertices":V,"sha256":"..."},
//    "features":[{"id":k,"vertex":i,"position":[x,y,z],"landmark":"name"|null}, ...]}
// Positions are in the mesh's own frame, millimetres.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/mesh.h"

namespace facerig {

struct Feature {
  /// Stable identifier (kept across meshes by correspondence); unique within a set.
  int id = -1;
  /// Vertex index into the mesh the features were sampled on.
  int vertex = -1;
  /// Position (mm) of that vertex when sampled.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// Name of the fiducial this feature was seeded from, or empty (JSON null).
  std::string landmark;
};

struct Features {
  std::vector<Feature> items;
  /// Vertex count and MeshChecksum() of the mesh they index (0 / empty when unknown).
  int mesh_vertices = 0;
  std::string mesh_sha256;

  int size() const { return static_cast<int>(items.size()); }
  /// #F vertex indices, in feature order.
  std::vector<int> vertices() const;
  /// #F by 3 positions (mm), in feature order.
  RowMatrixX3d positions() const;
};

/// Builds a feature set from vertex indices of `mesh` (ids 0..n-1, positions from the mesh,
/// mesh checksum filled). `landmark_names` (optional) names the first entries.
/// Throws InvalidInput on an index out of range or a duplicate vertex.
Features MakeFeatures(const Mesh& mesh, const std::vector<int>& vertices,
                      const std::vector<std::string>& landmark_names = {});

/// Throws InvalidInput if a vertex is out of range for `mesh`, ids or vertices repeat, or the
/// checksum (when present) differs from the mesh's. `what` names the set in messages.
void ValidateFeatures(const Features& features, const Mesh& mesh, const std::string& what);

nlohmann::json FeaturesToJson(const Features& features);
/// Throws InvalidInput on another format/version or malformed entries; `where` names the source.
Features FeaturesFromJson(const nlohmann::json& json, const std::string& where);

/// Atomic write of features.json.
void WriteFeatures(const std::string& path, const Features& features);
/// Reads features.json; IoError if missing, InvalidInput if malformed.
Features ReadFeatures(const std::string& path);

}  // namespace facerig
