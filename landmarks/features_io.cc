#include "landmarks/features_io.h"

#include <nlohmann/json.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/json_int.h"

namespace facerig {

std::vector<int> Features::vertices() const {
  std::vector<int> out;
  out.reserve(items.size());
  for (const Feature& f : items) out.push_back(f.vertex);
  return out;
}

RowMatrixX3d Features::positions() const {
  RowMatrixX3d out(size(), 3);
  for (int i = 0; i < size(); ++i) out.row(i) = items[i].position.transpose();
  return out;
}

Features MakeFeatures(const Mesh& mesh, const std::vector<int>& vertices,
                      const std::vector<std::string>& landmark_names) {
  Features out;
  out.mesh_vertices = mesh.num_vertices();
  out.mesh_sha256 = MeshChecksum(mesh);
  std::set<int> seen;
  for (size_t i = 0; i < vertices.size(); ++i) {
    const int v = vertices[i];
    if (v < 0 || v >= mesh.num_vertices()) {
      throw InvalidInput("feature vertex " + std::to_string(v) + " out of range [0," +
                         std::to_string(mesh.num_vertices()) + "), entry " + std::to_string(i) +
                         "; use vertex indices of this mesh");
    }
    if (!seen.insert(v).second) {
      throw InvalidInput("feature vertex " + std::to_string(v) + " repeated, entry " +
                         std::to_string(i) + "; each feature needs its own vertex");
    }
    Feature f;
    f.id = static_cast<int>(i);
    f.vertex = v;
    f.position = mesh.V.row(v).transpose();
    if (i < landmark_names.size()) f.landmark = landmark_names[i];
    out.items.push_back(f);
  }
  return out;
}

void ValidateFeatures(const Features& features, const Mesh& mesh, const std::string& what) {
  if (features.mesh_vertices != 0 && features.mesh_vertices != mesh.num_vertices()) {
    throw InvalidInput("features were sampled on a mesh of " +
                       std::to_string(features.mesh_vertices) + " vertices, this one has " +
                       std::to_string(mesh.num_vertices()) + ", " + what +
                       "; use the mesh the features were sampled on");
  }
  if (!features.mesh_sha256.empty() && features.mesh_sha256 != MeshChecksum(mesh)) {
    throw InvalidInput("mesh checksum differs from the one the features were sampled on, " + what +
                       "; resample the features on this mesh");
  }
  std::set<int> ids, verts;
  for (const Feature& f : features.items) {
    if (f.vertex < 0 || f.vertex >= mesh.num_vertices()) {
      throw InvalidInput("feature " + std::to_string(f.id) + " vertex " + std::to_string(f.vertex) +
                         " out of range, " + what + "; use vertex indices of this mesh");
    }
    if (!ids.insert(f.id).second) {
      throw InvalidInput("feature id " + std::to_string(f.id) + " repeated, " + what +
                         "; ids must be unique");
    }
    if (!verts.insert(f.vertex).second) {
      throw InvalidInput("feature vertex " + std::to_string(f.vertex) + " used twice, " + what +
                         "; each feature needs its own vertex");
    }
  }
}

nlohmann::json FeaturesToJson(const Features& features) {
  nlohmann::json j;
  j["format"] = "facerig.features";
  j["version"] = 1;
  j["units"] = "mm";
  j["mesh"] = {{"vertices", features.mesh_vertices}, {"sha256", features.mesh_sha256}};
  nlohmann::json arr = nlohmann::json::array();
  for (const Feature& f : features.items) {
    nlohmann::json e;
    e["id"] = f.id;
    e["vertex"] = f.vertex;
    e["position"] = {f.position.x(), f.position.y(), f.position.z()};
    e["landmark"] = f.landmark.empty() ? nlohmann::json(nullptr) : nlohmann::json(f.landmark);
    arr.push_back(e);
  }
  j["features"] = arr;
  return j;
}

Features FeaturesFromJson(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object() || !j.contains("format") || j["format"] != "facerig.features") {
    throw InvalidInput("not a facerig.features file, " + where +
                       "; expected \"format\":\"facerig.features\"");
  }
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1) {
    throw InvalidInput("unsupported facerig.features version, " + where +
                       "; this build reads version 1");
  }
  Features out;
  try {
    if (j.contains("mesh") && j["mesh"].is_object()) {
      out.mesh_vertices = JsonIntValue(j["mesh"], "vertices", 0);
      if (j["mesh"].contains("sha256") && j["mesh"]["sha256"].is_string())
        out.mesh_sha256 = j["mesh"]["sha256"].get<std::string>();
    }
    const auto& arr = j.at("features");
    if (!arr.is_array()) throw InvalidInput("\"features\" is not an array, " + where);
    for (size_t i = 0; i < arr.size(); ++i) {
      const auto& e = arr[i];
      Feature f;
      f.id = JsonInt(e.at("id"));
      f.vertex = JsonInt(e.at("vertex"));
      const auto& p = e.at("position");
      if (!p.is_array() || p.size() != 3) {
        throw InvalidInput("feature entry " + std::to_string(i) + " position is not [x,y,z], " +
                           where);
      }
      f.position = Eigen::Vector3d(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      if (!f.position.allFinite()) {
        throw InvalidInput("feature entry " + std::to_string(i) + " has a non-finite position, " +
                           where);
      }
      if (e.contains("landmark") && e["landmark"].is_string())
        f.landmark = e["landmark"].get<std::string>();
      if (f.vertex < 0) {
        throw InvalidInput("feature entry " + std::to_string(i) + " has a negative vertex, " +
                           where);
      }
      out.items.push_back(f);
    }
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(std::string("malformed facerig.features (") + e.what() + "), " + where +
                       "; regenerate it with `facerig sample`");
  }
  return out;
}

void WriteFeatures(const std::string& path, const Features& features) {
  WriteTextFileAtomically(path, FeaturesToJson(features).dump(1) + "\n");
}

Features ReadFeatures(const std::string& path) {
  const std::string text = ReadFileToString(path, 1LL << 28);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(std::string("invalid JSON (") + e.what() + "), " + path +
                       "; regenerate it with `facerig sample`");
  }
  return FeaturesFromJson(j, path);
}

}  // namespace facerig
