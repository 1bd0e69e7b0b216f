#include "cli/pipeline_faces.h"

#include <algorithm>
#include <filesystem>

#include "cli/cli_common.h"
#include "cli/stage_common.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/safe_path.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/preview.h"

namespace facerig {

namespace fs = std::filesystem;
using nlohmann::json;

json ErrorStatsJson(const ErrorStats& s) {
  return {{"mean_mm", s.mean_mm}, {"p95_mm", s.p95_mm}, {"max_mm", s.max_mm}, {"rms_mm", s.rms_mm},
          {"count", s.count}};
}

json LandmarkErrors(const std::vector<Landmark>& found, const std::vector<Landmark>& truth) {
  json j = json::object();
  double sum = 0, worst = 0;
  int n = 0, missing = 0;
  for (const auto& gt : truth) {
    if (!gt.found()) continue;
    const Landmark* hit = nullptr;
    for (const auto& l : found)
      if (l.name == gt.name && l.found()) hit = &l;
    if (!hit) {
      j["per_landmark_mm"][gt.name] = nullptr;
      ++missing;
      continue;
    }
    const double e = (hit->position - gt.position).norm();
    j["per_landmark_mm"][gt.name] = e;
    sum += e;
    worst = std::max(worst, e);
    ++n;
  }
  j["mean_mm"] = n ? sum / n : 0.0;
  j["max_mm"] = worst;
  j["missing"] = missing;
  return j;
}

CleanedFace CleanFace(Mesh input, const PipelineStages& s) {
  CleanedFace c;
  c.input = std::move(input);
  c.mesh = c.input;
  CleanOptions options;
  options.target_vertices = s.clean_target_vertices;
  options.max_hole_diameter_mm = s.clean_max_hole_diameter_mm;
  options.fill_holes = s.clean_fill_holes;
  c.report = CleanMesh(c.mesh, options);
  // Of the input vertices mapped to one cleaned vertex (merges), the nearest.
  const int n = c.mesh.num_vertices();
  c.old_from_new.assign(n, -1);
  std::vector<double> best(n, 0.0);
  for (size_t o = 0; o < c.report.new_from_old.size(); ++o) {
    const int v = c.report.new_from_old[o];
    if (v < 0 || v >= n) continue;
    const double d = (c.input.V.row(o) - c.mesh.V.row(v)).squaredNorm();
    if (c.old_from_new[v] < 0 || d < best[v]) {
      c.old_from_new[v] = static_cast<int>(o);
      best[v] = d;
    }
  }
  c.mapped.resize(n);
  for (int v = 0; v < n; ++v) c.mapped[v] = c.old_from_new[v] >= 0;
  return c;
}

RowMatrixX3d ToCleanTopology(const CleanedFace& c, const RowMatrixX3d& frame) {
  const int n = c.mesh.num_vertices();
  RowMatrixX3d d = RowMatrixX3d::Zero(n, 3);
  bool any_unmapped = false;
  for (int v = 0; v < n; ++v) {
    if (c.mapped[v])
      d.row(v) = frame.row(c.old_from_new[v]) - c.input.V.row(c.old_from_new[v]);
    else
      any_unmapped = true;
  }
  if (any_unmapped) {
    for (int sweep = 0; sweep < 100; ++sweep) {
      RowMatrixX3d sum = RowMatrixX3d::Zero(n, 3);
      Eigen::VectorXi count = Eigen::VectorXi::Zero(n);
      for (int f = 0; f < c.mesh.F.rows(); ++f)
        for (int k = 0; k < 3; ++k) {
          const int a = c.mesh.F(f, k), b = c.mesh.F(f, (k + 1) % 3);
          sum.row(a) += d.row(b);
          sum.row(b) += d.row(a);
          ++count[a];
          ++count[b];
        }
      for (int v = 0; v < n; ++v)
        if (!c.mapped[v] && count[v] > 0) d.row(v) = sum.row(v) / count[v];
    }
  }
  return c.mesh.V + d;
}

Mesh ReadFaceInput(const std::string& path, const std::string& units, const std::string& landmarks,
                   LandmarkSet* given) {
  ReadMeshOptions ro = FaceReadOptions();
  if (units != "mm") ro.gltf_mm_per_unit = 1.0;  // a glTF's numbers in `units`, not metres
  Mesh mesh = ReadMesh(path, ro);
  if (!landmarks.empty()) {
    *given = ReadLandmarks(landmarks);
    ValidateLandmarks(*given, mesh, landmarks);
  }
  mesh.V *= UnitsToMillimetres(units);
  CheckFaceSize(mesh, 1.0, path);
  return mesh;
}

namespace {

// Given landmarks (input mesh indices) moved to the cleaned mesh.
std::vector<Landmark> RemapLandmarks(const LandmarkSet& set, const CleanedFace& c) {
  std::vector<Landmark> out = set.landmarks;
  for (auto& l : out) {
    if (!l.found()) continue;
    const int v = l.vertex < static_cast<int>(c.report.new_from_old.size()) ? c.report.new_from_old[l.vertex] : -1;
    if (v < 0) {
      l.vertex = -1;
      l.cue = "missing";
      continue;
    }
    l.vertex = v;
    l.position = c.mesh.V.row(v).transpose();
  }
  return out;
}

}  // namespace

LandmarkSet FaceLandmarks(const CleanedFace& c, const LandmarkSet* given, const PipelineStages& s,
                          const std::string& truth_path, const std::string& json_path,
                          const std::string& preview, json* details) {
  std::vector<Landmark> lm;
  if (given) {
    lm = RemapLandmarks(*given, c);
    (*details)["given"] = true;
    if (!preview.empty()) {
      std::vector<int> vs;
      for (const auto& l : lm)
        if (l.found()) vs.push_back(l.vertex);
      WriteImageAtomically(preview, RenderPointsPreview(c.mesh, vs));
    }
  } else {
    DetectLandmarksOptions options;
    options.mm_per_unit = 1.0;
    options.use_dlib = s.landmarks_dlib;
    options.output_dlib68 = s.landmarks_dlib;
    options.use_colour = s.landmarks_colour;
    DetectLandmarksReport report;
    lm = DetectLandmarks(c.mesh, options, &report);
    if (!preview.empty()) WriteLandmarkPreview(preview, c.mesh, report.frame, lm);
  }
  int found = 0;
  for (const auto& l : lm) found += l.found();
  (*details)["found"] = found;
  (*details)["missing"] = static_cast<int>(lm.size()) - found;
  const LandmarkSet set = MakeLandmarkSet(c.mesh, lm);
  WriteLandmarks(json_path, set);
  (*details)["out"] = json_path;
  if (!truth_path.empty()) {
    // Only the fiducials: a truth file may also carry per-expression sections.
    (*details)["error_vs_truth"] = LandmarkErrors(lm, ReadLandmarks(truth_path).landmarks);
  }
  return set;
}

std::string FrameFile(const std::string& dir, const std::string& name, const std::string& where) {
  for (const char* ext : {".ply", ".obj", ".stl", ".off"}) {
    const fs::path p = PathInFolder(dir, name, ext, "motion frame name", where);
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

Mesh ReadScaledMesh(const std::string& path, const std::string& units) {
  ReadMeshOptions ro = FaceReadOptions();
  ro.scale = UnitsToMillimetres(units);
  if (units != "mm") ro.gltf_mm_per_unit = 1.0;  // as ReadFaceInput
  ro.load_texture = false;
  return ReadMesh(path, ro);
}

RowMatrixX3d ReadFrameVertices(const std::string& path, const std::string& units,
                               const Mesh& reference, const std::string& what,
                               const std::string& reference_name, const std::string& rule) {
  const Mesh m = ReadScaledMesh(path, units);
  if (m.num_vertices() != reference.num_vertices()) {
    throw InvalidInput(what + " has " + std::to_string(m.num_vertices()) + " vertices but " +
                       reference_name + " has " + std::to_string(reference.num_vertices()) +
                       ", " + path + "; " + rule);
  }
  return m.V;
}

BlendshapeFrames::BlendshapeFrames(const Mesh& neutral, std::string dir, std::string units,
                                   std::string what)
    : neutral_(neutral), dir_(std::move(dir)), units_(std::move(units)), what_(std::move(what)) {}

RowMatrixX3d BlendshapeFrames::Frame(const std::map<std::string, double>& weights) {
  RowMatrixX3d v = neutral_.V;
  for (const auto& [name, w] : weights) {
    if (w == 0.0) continue;
    v += w * (Shape(name) - neutral_.V);
  }
  return v;
}

const RowMatrixX3d& BlendshapeFrames::Shape(const std::string& name) {
  auto it = shapes_.find(name);
  if (it != shapes_.end()) return it->second;
  const std::string path = JoinPath(dir_, name + ".ply");
  const Mesh m = ReadScaledMesh(path, units_);
  if (m.num_vertices() != neutral_.num_vertices()) {
    throw InvalidInput("shape has " + std::to_string(m.num_vertices()) + " vertices but the " +
                       what_ + " mesh has " + std::to_string(neutral_.num_vertices()) + ", " +
                       path + "; shapes must have the " + what_ + " mesh's topology");
  }
  return shapes_.emplace(name, m.V).first->second;
}

}  // namespace facerig
