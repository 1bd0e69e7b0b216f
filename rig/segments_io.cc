#include "rig/segments_io.h"

#include <map>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/json_int.h"

namespace facerig {

nlohmann::json SegmentationToJson(const Segmentation& s, const Features& features) {
  nlohmann::json j;
  j["format"] = "facerig.segments";
  j["version"] = 1;
  j["mesh"] = {{"vertices", static_cast<int>(s.vertex_segment.size())},
               {"sha256", features.mesh_sha256}};
  nlohmann::json ids = nlohmann::json::array();
  for (const Feature& f : features.items) ids.push_back(f.id);
  j["features"] = ids;
  nlohmann::json tris = nlohmann::json::array();
  for (int t = 0; t < s.triangles.rows(); ++t) {
    tris.push_back({features.items[s.triangles(t, 0)].id, features.items[s.triangles(t, 1)].id,
                    features.items[s.triangles(t, 2)].id});
  }
  j["triangles"] = tris;
  j["vertex_segment"] = s.vertex_segment;
  const TriangleQuality& q = s.quality;
  j["report"] = {{"segments", q.triangles},
                 {"min_angle_deg", q.min_angle_deg},
                 {"mean_min_angle_deg", q.mean_min_angle_deg},
                 {"max_angle_deg", q.max_angle_deg},
                 {"min_edge_mm", q.min_edge_mm},
                 {"mean_edge_mm", q.mean_edge_mm},
                 {"max_edge_mm", q.max_edge_mm},
                 {"boundary_edges", q.boundary_edges},
                 {"removed_nonmanifold", q.removed_nonmanifold},
                 {"removed_degenerate", q.removed_degenerate},
                 {"disagreements", s.disagreements},
                 {"ambiguous", s.ambiguous},
                 {"geometric_outside", s.geometric_outside},
                 {"topological_outside", s.topological_outside},
                 {"assigned_outside", s.assigned_outside},
                 {"foreign", s.foreign},
                 {"across_opening", s.across_opening},
                 {"grown_unrestricted", s.grown_unrestricted},
                 {"leaked_segments", s.leaked_segments},
                 {"empty_segments", s.empty_segments}};
  return j;
}

Segmentation SegmentationFromJson(const nlohmann::json& j, const Features& features,
                                  const std::string& where) {
  if (!j.is_object() || !j.contains("format") || j["format"] != "facerig.segments") {
    throw InvalidInput("not a facerig.segments file, " + where +
                       "; expected \"format\":\"facerig.segments\"");
  }
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1) {
    throw InvalidInput("unsupported facerig.segments version, " + where +
                       "; this build reads version 1");
  }
  std::map<int, int> index_of_id;
  for (int i = 0; i < features.size(); ++i) index_of_id[features.items[i].id] = i;
  Segmentation s;
  try {
    const auto& tris = j.at("triangles");
    s.triangles.resize(tris.size(), 3);
    for (size_t t = 0; t < tris.size(); ++t) {
      if (!tris[t].is_array() || tris[t].size() != 3) {
        throw InvalidInput("triangle " + std::to_string(t) + " is not [i,j,k], " + where);
      }
      for (int k = 0; k < 3; ++k) {
        const int id = JsonInt(tris[t][k]);
        auto it = index_of_id.find(id);
        if (it == index_of_id.end()) {
          throw InvalidInput("triangle " + std::to_string(t) + " names feature id " +
                             std::to_string(id) + " not in the features, " + where +
                             "; segment again with these features");
        }
        s.triangles(t, k) = it->second;
      }
      if (s.triangles(t, 0) == s.triangles(t, 1) || s.triangles(t, 1) == s.triangles(t, 2) ||
          s.triangles(t, 0) == s.triangles(t, 2)) {
        throw InvalidInput("triangle " + std::to_string(t) + " repeats a feature, " + where);
      }
    }
    s.vertex_segment = JsonIntVector(j.at("vertex_segment"));
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(std::string("malformed facerig.segments (") + e.what() + "), " + where +
                       "; regenerate it with `facerig segment`");
  }
  if (features.mesh_vertices != 0 &&
      static_cast<int>(s.vertex_segment.size()) != features.mesh_vertices) {
    throw InvalidInput("vertex_segment has " + std::to_string(s.vertex_segment.size()) +
                       " entries for a mesh of " + std::to_string(features.mesh_vertices) +
                       " vertices, " + where + "; segment this mesh again");
  }
  for (size_t v = 0; v < s.vertex_segment.size(); ++v) {
    const int seg = s.vertex_segment[v];
    if (seg < -1 || seg >= s.triangles.rows()) {
      throw InvalidInput("vertex " + std::to_string(v) + " has segment " + std::to_string(seg) +
                         " out of range, " + where + "; regenerate it with `facerig segment`");
    }
  }
  s.neighbors = ComputeTriangleNeighbors(s.triangles);
  s.quality = ComputeTriangleQuality(features.positions(), s.triangles);
  return s;
}

void WriteSegmentation(const std::string& path, const Segmentation& segmentation,
                       const Features& features) {
  WriteTextFileAtomically(path, SegmentationToJson(segmentation, features).dump() + "\n");
}

Segmentation ReadSegmentation(const std::string& path, const Features& features) {
  const std::string text = ReadFileToString(path, 1LL << 29);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput(std::string("invalid JSON (") + e.what() + "), " + path +
                       "; regenerate it with `facerig segment`");
  }
  return SegmentationFromJson(j, features, path);
}

}  // namespace facerig
