#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/gltf_io.h"
#include "core/mesh_io.h"
#include "core/topology.h"
#include "rig/rig.h"

namespace facerig {
namespace {

nlohmann::json MeshInfo(const std::string& path) {
  const Mesh mesh = ReadMesh(path, FaceReadOptions());
  nlohmann::json j;
  j["file"] = path;
  j["kind"] = "mesh";
  j["topology"] = ToJson(ComputeTopologyStats(mesh));
  j["has_colors"] = mesh.has_colors();
  j["has_normals"] = mesh.has_normals();
  j["has_uvs"] = mesh.has_uvs();
  j["has_texture"] = mesh.has_texture();
  j["sha256"] = MeshChecksum(mesh);
  if (IsGltfPath(path)) {  // which mesh was read, and the others --mesh can name
    const GltfScene scene = ReadGltfScene(path, FaceReadOptions());
    j["gltf"] = {{"node", scene.face.node_name},
                 {"mesh", scene.face.mesh_name},
                 {"primitives", scene.face.primitives.size()},
                 {"morph_targets", scene.face.existing_targets},
                 {"meshes", scene.candidates}};
  }
  return j;
}

nlohmann::json JsonFileInfo(const std::string& path) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(ReadFileToString(path));
  } catch (const nlohmann::json::parse_error& e) {
    throw InvalidInput(std::string("malformed JSON (") + e.what() + "), " + path +
                       "; check the file");
  }
  if (!doc.is_object() || !doc.contains("format") || !doc["format"].is_string()) {
    throw InvalidInput("JSON without a \"format\" field, " + path +
                       "; facerig files carry \"format\": \"facerig.<kind>\"");
  }
  nlohmann::json j;
  j["file"] = path;
  j["format"] = doc["format"];
  j["version"] = doc.contains("version") ? doc["version"] : nlohmann::json(0);
  for (const auto& [key, value] : doc.items()) {
    if (value.is_array()) j["counts"][key] = value.size();
    else if (value.is_object() && key == "mesh") j["mesh"] = value;
    else if (value.is_primitive() && key != "format" && key != "version") j[key] = value;
  }
  return j;
}

// A .rig: what it was fitted on, with which method, and its weights' shape.
nlohmann::json RigInfo(const std::string& path) {
  const Rig rig = ReadRig(path);
  nlohmann::json j;
  j["file"] = path;
  j["format"] = "facerig.rig";
  j["method"] = rig.method;
  j["mesh"] = {{"vertices", rig.num_vertices()},
               {"faces", rig.rest.num_faces()},
               {"sha256", rig.rest_sha256},
               {"has_uvs", rig.rest.has_uvs()},
               {"has_colors", rig.rest.has_colors()}};
  j["features"] = rig.num_features();
  j["segments"] = rig.segments.rows();
  int unassigned = 0;
  for (int s : rig.vertex_segment) unassigned += s < 0;
  j["non_expressive_vertices"] = unassigned;
  j["weights"] = rig.weights.nonZeros();
  const InfluenceStats is = ComputeInfluenceStats(rig.weights);
  j["influences"] = {{"mean", is.mean}, {"max", is.max}};
  j["report"] = nlohmann::json::parse(rig.report_json, nullptr, false);
  // Training on a range of motion (fit --train): shapes, held-out error, strength.
  if (j["report"].is_object() && j["report"].contains("train")) j["train"] = j["report"]["train"];
  return j;
}

}  // namespace

std::string InfoJson(const std::string& path) {
  std::ifstream probe(path, std::ios::binary);
  if (!probe) throw IoError("cannot open '" + path + "'; check the path");
  const auto dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot);
  if (ext == ".json") return JsonFileInfo(path).dump(2);
  if (ext == ".rig") return RigInfo(path).dump(2);
  return MeshInfo(path).dump(2);
}

int RunInfo(int argc, char** argv) {
  CLI::App app{"Print a JSON summary of a mesh or a facerig file (counts, bounding box, "
               "components, boundary loops, non-manifold elements, colour/UV present)",
               "facerig info"};
  std::string file;
  app.add_option("file", file, "Mesh (PLY/OBJ/STL/OFF/glTF), facerig JSON file or .rig")->required();
  AddVerbosityFlags(app);
  return RunCommand("info", app, argc, argv, [&] { std::cout << InfoJson(file) << "\n"; });
}

}  // namespace facerig
