// segments.json: the segmentation mesh and each vertex's segment.
//   {"format":"facerig.segments","version":1,
//    "mesh":{"vertices":V,"sha256":"..."},
//    "features":[id, ...],                  feature ids, in the order triangles index them
//    "triangles":[[i,j,k], ...],            feature *ids*, counter-clockwise
//    "vertex_segment":[s, ...],             #V segment index into "triangles", -1 non-expressive
//    "report":{...}}                        quality and method statistics (informative)
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "landmarks/features_io.h"
#include "rig/segment.h"

namespace facerig {

nlohmann::json SegmentationToJson(const Segmentation& segmentation, const Features& features);
/// Triangles come back as feature indices into `features` (matched by id). Throws
/// InvalidInput on another format/version, an unknown feature id, a segment index out of
/// range, a vertex count different from the features' mesh, or a non-manifold triangle set.
Segmentation SegmentationFromJson(const nlohmann::json& json, const Features& features,
                                  const std::string& where);

void WriteSegmentation(const std::string& path, const Segmentation& segmentation,
                       const Features& features);
Segmentation ReadSegmentation(const std::string& path, const Features& features);

}  // namespace facerig
