// landmarks.json (docs/pipeline.md):
//   {"format":"facerig.landmarks","version":1,"units":"mm",
//    "mesh":{"vertices":V,"sha256":"..."},
//    "landmarks":[{"name":"pronasale","vertex":i,"position":[x,y,z],"confidence":c,
//                  "cue":"curvature"}, ...],
//    "missing":["stomion", ...]}
// Positions are in the input mesh's own frame, in millimetres. Missing landmarks (vertex -1)
// are listed by name under "missing" instead of being written with a made-up position.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "landmarks/detect_fiducials.h"

namespace facerig {

struct LandmarkSet {
  /// Found and missing landmarks (missing: vertex -1).
  std::vector<Landmark> landmarks;
  /// Vertex count and MeshChecksum() of the mesh they index (0 / empty when unknown).
  int mesh_vertices = 0;
  std::string mesh_sha256;

  /// The landmark called `name`, or nullptr (also for a missing one when `found_only`).
  const Landmark* Find(const std::string& name, bool found_only = true) const;
};

/// A set for `mesh` (fills the vertex count and checksum).
LandmarkSet MakeLandmarkSet(const Mesh& mesh, std::vector<Landmark> landmarks);

/// Throws InvalidInput if a vertex is out of range for `mesh` or the checksum (when present)
/// differs from the mesh's. `what` names the set in messages.
void ValidateLandmarks(const LandmarkSet& set, const Mesh& mesh, const std::string& what);

nlohmann::json LandmarksToJson(const LandmarkSet& set);
/// Throws InvalidInput on another format/version or malformed entries; `where` names the source.
LandmarkSet LandmarksFromJson(const nlohmann::json& json, const std::string& where);

/// Atomic write of landmarks.json.
void WriteLandmarks(const std::string& path, const LandmarkSet& set);
/// Reads landmarks.json; IoError if missing, InvalidInput if malformed.
LandmarkSet ReadLandmarks(const std::string& path);

}  // namespace facerig
