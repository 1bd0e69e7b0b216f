#include "landmarks/landmarks_io.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/json_int.h"

namespace facerig {

const Landmark* LandmarkSet::Find(const std::string& name, bool found_only) const {
  for (const auto& lm : landmarks)
    if (lm.name == name && (!found_only || lm.found())) return &lm;
  return nullptr;
}

LandmarkSet MakeLandmarkSet(const Mesh& mesh, std::vector<Landmark> landmarks) {
  LandmarkSet s;
  s.landmarks = std::move(landmarks);
  s.mesh_vertices = mesh.num_vertices();
  s.mesh_sha256 = MeshChecksum(mesh);
  return s;
}

void ValidateLandmarks(const LandmarkSet& set, const Mesh& mesh, const std::string& what) {
  if (set.mesh_vertices > 0 && set.mesh_vertices != mesh.num_vertices()) {
    throw InvalidInput(what + " was made for a mesh of " + std::to_string(set.mesh_vertices) +
                       " vertices, the mesh has " + std::to_string(mesh.num_vertices()) +
                       "; rerun facerig landmarks on this mesh");
  }
  if (!set.mesh_sha256.empty() && set.mesh_sha256 != MeshChecksum(mesh)) {
    throw InvalidInput(what + " was made for another mesh (sha256 differs); rerun facerig "
                       "landmarks on this mesh");
  }
  for (const auto& lm : set.landmarks) {
    if (lm.found() && lm.vertex >= mesh.num_vertices()) {
      throw InvalidInput(what + ": landmark " + lm.name + " vertex " +
                         std::to_string(lm.vertex) + " out of range; rerun facerig landmarks");
    }
  }
}

nlohmann::json LandmarksToJson(const LandmarkSet& set) {
  nlohmann::json j;
  j["format"] = "facerig.landmarks";
  j["version"] = 1;
  j["units"] = "mm";
  j["mesh"] = {{"vertices", set.mesh_vertices}, {"sha256", set.mesh_sha256}};
  nlohmann::json arr = nlohmann::json::array();
  nlohmann::json missing = nlohmann::json::array();
  for (const auto& lm : set.landmarks) {
    if (!lm.found()) {
      missing.push_back(lm.name);
      continue;
    }
    arr.push_back({{"name", lm.name},
                   {"vertex", lm.vertex},
                   {"position", {lm.position.x(), lm.position.y(), lm.position.z()}},
                   {"confidence", lm.confidence},
                   {"cue", lm.cue}});
  }
  j["landmarks"] = arr;
  j["missing"] = missing;
  return j;
}

LandmarkSet LandmarksFromJson(const nlohmann::json& j, const std::string& where) {
  auto bad = [&](const std::string& what) {
    return InvalidInput(what + ", " + where + "; write it with facerig landmarks");
  };
  if (!j.is_object()) throw bad("landmarks file is not a JSON object");
  if (!j.contains("format") || j["format"] != "facerig.landmarks")
    throw bad("not a facerig.landmarks file (format field)");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    throw bad("unsupported facerig.landmarks version (this reader knows version 1)");
  if (j.contains("units") && j["units"] != "mm") throw bad("units must be \"mm\"");
  LandmarkSet s;
  try {
    if (j.contains("mesh")) {
      s.mesh_vertices = JsonIntValue(j["mesh"], "vertices", 0);
      s.mesh_sha256 = j["mesh"].value("sha256", std::string());
    }
    if (!j.contains("landmarks") || !j["landmarks"].is_array())
      throw bad("missing \"landmarks\" array");
    std::set<std::string> names;
    for (size_t i = 0; i < j["landmarks"].size(); ++i) {
      const auto& e = j["landmarks"][i];
      const std::string at = "landmark " + std::to_string(i);
      Landmark lm;
      lm.name = e.at("name").get<std::string>();
      if (lm.name.empty()) throw bad(at + " has an empty name");
      if (!names.insert(lm.name).second) throw bad(at + " repeats the name " + lm.name);
      lm.vertex = JsonInt(e.at("vertex"));
      if (lm.vertex < 0) throw bad(at + " (" + lm.name + ") has a negative vertex");
      const auto& p = e.at("position");
      if (!p.is_array() || p.size() != 3) throw bad(at + " position must be [x, y, z]");
      for (int k = 0; k < 3; ++k) {
        lm.position[k] = p[k].get<double>();
        if (!std::isfinite(lm.position[k])) throw bad(at + " position is not finite");
      }
      lm.confidence = e.value("confidence", 1.0);
      lm.cue = e.value("cue", std::string("unknown"));
      s.landmarks.push_back(lm);
    }
    if (j.contains("missing")) {
      for (const auto& m : j["missing"]) {
        Landmark lm;
        lm.name = m.get<std::string>();
        s.landmarks.push_back(lm);
      }
    }
  } catch (const nlohmann::json::exception& e) {
    throw bad(std::string("malformed landmark entry (") + e.what() + ")");
  }
  return s;
}

void WriteLandmarks(const std::string& path, const LandmarkSet& set) {
  WriteTextFileAtomically(path, LandmarksToJson(set).dump(2) + "\n");
}

LandmarkSet ReadLandmarks(const std::string& path) {
  const std::string text = ReadFileToString(path, 64LL << 20);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput("landmarks file is not valid JSON (" + std::string(e.what()) + "), " +
                       path + "; write it with facerig landmarks");
  }
  return LandmarksFromJson(j, path);
}

}  // namespace facerig
