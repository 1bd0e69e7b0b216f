// A face (actor or target) as the pipeline runner prepares it: read in mm, cleaned with the way
// back to its input's vertices, its landmarks given or detected, and the frame meshes (motion,
// truth, blendshapes) of its input topology carried to the cleaned topology.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "capture/clean_mesh.h"
#include "cli/pipeline.h"
#include "core/mesh.h"
#include "landmarks/landmarks_io.h"
#include "rig/evaluate.h"

namespace facerig {

/// A face after `clean`, and the way back to its input's vertices.
struct CleanedFace {
  Mesh input;  // as read, in mm
  Mesh mesh;   // cleaned
  CleanReport report;
  std::vector<int> old_from_new;  // #V(clean): an input vertex, or -1 (made by hole filling)
  std::vector<bool> mapped;       // old_from_new >= 0
};

/// Cleans `input` with the pipeline file's clean options.
CleanedFace CleanFace(Mesh input, const PipelineStages& stages);

/// Positions of a frame of the input topology carried to the cleaned topology: mapped vertices
/// move as their input vertex; the others (hole filling) take the mean displacement of their
/// neighbours (Jacobi sweeps from the mapped ones).
RowMatrixX3d ToCleanTopology(const CleanedFace& face, const RowMatrixX3d& frame);

/// Reads a mesh in `units`; given landmarks are checked against the mesh as read (as
/// `facerig landmarks` wrote them). A glTF is read in mm from its metres unless `units` names
/// other units for its numbers.
Mesh ReadFaceInput(const std::string& path, const std::string& units, const std::string& landmarks,
                   LandmarkSet* given);

/// Landmarks of a cleaned face: given (`given`, input-mesh indices, remapped) or detected;
/// writes `json_path` and its preview (when `preview` is not empty) and fills the report's
/// details (found, missing, error against `truth_path` when given).
LandmarkSet FaceLandmarks(const CleanedFace& face, const LandmarkSet* given,
                          const PipelineStages& stages, const std::string& truth_path,
                          const std::string& json_path, const std::string& preview,
                          nlohmann::json* details);

/// Errors (mm) of `found` against ground-truth landmarks, by name: per landmark, mean, max,
/// missing.
nlohmann::json LandmarkErrors(const std::vector<Landmark>& found, const std::vector<Landmark>& truth);

/// A report's error summary: mean, p95, max, rms (mm) and count.
nlohmann::json ErrorStatsJson(const ErrorStats& stats);

/// The mesh file `DIR/<name>.<ext>` of a frame (a safe file stem: never outside DIR), or "".
std::string FrameFile(const std::string& dir, const std::string& name, const std::string& where);

/// A frame mesh (motion or truth) in `units` whose vertices must match `reference` one to one.
/// `what` names the file ("motion frame"), `reference_name` the mesh ("the actor's input
/// mesh"), `rule` the fix ("motion meshes must have the actor mesh's topology").
RowMatrixX3d ReadFrameVertices(const std::string& path, const std::string& units,
                               const Mesh& reference, const std::string& what,
                               const std::string& reference_name, const std::string& rule);

/// A mesh in `units`, scaled to mm, without its texture.
Mesh ReadScaledMesh(const std::string& path, const std::string& units);

/// neutral + sum_s w_s (shape_s - neutral), the shapes `DIR/<shape>.ply` read once (the
/// neutral's topology, in `units`). `what` names the neutral in errors ("actor's input").
class BlendshapeFrames {
 public:
  BlendshapeFrames(const Mesh& neutral, std::string dir, std::string units, std::string what);
  RowMatrixX3d Frame(const std::map<std::string, double>& weights);

 private:
  const RowMatrixX3d& Shape(const std::string& name);
  const Mesh& neutral_;
  std::string dir_, units_, what_;
  std::map<std::string, RowMatrixX3d> shapes_;
};

}  // namespace facerig
