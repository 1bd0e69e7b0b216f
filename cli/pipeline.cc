// The pipeline runner of `facerig run` and `facerig demo` (cli/pipeline.h): the calls of the
// single-stage commands, in-process, for an actor and a target.
#include "cli/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "capture/clean_mesh.h"
#include "capture/colmap_io.h"
#include "capture/multiview_capture.h"
#include "capture/point_cloud_mesh.h"
#include "capture/stereo_capture.h"
#include "capture/structured_light_capture.h"
#include "capture/surface_distance.h"
#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/viewer_report.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "core/safe_path.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/expressive_region.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "landmarks/preview.h"
#include "landmarks/sample_features.h"
#include "retarget/correspond.h"
#include "retarget/export_gltf.h"
#include "retarget/gltf_onto.h"
#include "retarget/motion_io.h"
#include "retarget/transfer_motion.h"
#include "rig/evaluate.h"
#include "rig/fit_rig.h"
#include "rig/reconstruct.h"
#include "rig/rig.h"
#include "rig/segment.h"
#include "rig/segments_io.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

std::string Path(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// The report's stage list and the progress lines.
struct Stages {
  json& report;
  std::string prefix;
  void Done(const std::string& name, Clock::time_point t0, json details = json::object()) {
    details["stage"] = name;
    details["seconds"] = Seconds(t0);
    LogInfo(prefix + ": " + name + " (" + Fixed(Seconds(t0), 2) + " s)");
    report["stages"].push_back(details);
  }
};

json Stats(const ErrorStats& s) {
  return {{"mean_mm", s.mean_mm}, {"p95_mm", s.p95_mm}, {"max_mm", s.max_mm}, {"rms_mm", s.rms_mm},
          {"count", s.count}};
}

// Landmark errors (mm) against ground-truth landmarks, by name.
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

// A face after `clean`, and the way back to its input's vertices.
struct Cleaned {
  Mesh input;  // as read, in mm
  Mesh mesh;   // cleaned
  CleanReport report;
  std::vector<int> old_from_new;  // #V(clean): an input vertex, or -1 (made by hole filling)
  std::vector<bool> mapped;       // old_from_new >= 0
};

// The retargeted frames written back into a copy of the character's glTF (target.onto).
void WriteOnto(const PipelineTarget& T, const PipelineStages& S, const Rig& rig,
               const RetargetResult& retargeted, const std::vector<MotionHeadPose>& poses,
               const std::string& out, Stages& stages) {
  const auto t0 = Clock::now();
  const RigEvaluator eval(rig);
  std::vector<RowMatrixX3d> frames;
  for (const auto& d : retargeted.feature_displacements) frames.push_back(eval.Apply(d));
  ReadMeshOptions ro;  // as ReadInput read it
  if (T.units != "mm") ro.gltf_mm_per_unit = 1.0, ro.scale = UnitsToMillimetres(T.units);
  GltfOntoOptions o;
  o.fps = S.fps;
  const fs::path mesh(T.mesh);
  const std::string file = Path(out, mesh.stem().string() + "_animated" + mesh.extension().string());
  const GltfOntoStats st =
      WriteAnimationOnto(T.mesh, ro, file, rig.rest.V, frames, retargeted.frame_names, poses, o);
  stages.Done("retarget onto the character", t0,
              {{"out", file}, {"morph_targets", st.new_targets}, {"primitives", st.primitives},
               {"face_node", st.face_node}, {"head_node", st.head_node}});
}

// A character's face as read, for the write-back: its vertices must stay the file's.
Cleaned AsRead(Mesh input) {
  Cleaned c;
  c.input = std::move(input);
  c.mesh = c.input;
  c.report.vertices_before = c.report.vertices_after = c.mesh.num_vertices();
  c.report.faces_before = c.report.faces_after = c.mesh.num_faces();
  c.old_from_new.resize(c.mesh.num_vertices());
  for (int v = 0; v < c.mesh.num_vertices(); ++v) c.old_from_new[v] = v;
  c.mapped.assign(c.mesh.num_vertices(), true);
  return c;
}

Cleaned Clean(Mesh input, const PipelineStages& s) {
  Cleaned c;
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

// Positions of a frame of the input topology carried to the cleaned topology: mapped vertices
// move as their input vertex; the others (hole filling) take the mean displacement of their
// neighbours (Jacobi sweeps from the mapped ones).
RowMatrixX3d ToCleanTopology(const Cleaned& c, const RowMatrixX3d& frame) {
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

// Reads a mesh in `units`; given landmarks are checked against the mesh as read (as
// `facerig landmarks` wrote them). A glTF is read in mm from its metres unless `units` names
// other units for its numbers.
Mesh ReadInput(const std::string& path, const std::string& units, const std::string& landmarks,
               LandmarkSet* given) {
  ReadMeshOptions ro;
  if (units != "mm") ro.gltf_mm_per_unit = 1.0;
  Mesh mesh = ReadMesh(path, ro);
  if (!landmarks.empty()) {
    *given = ReadLandmarks(landmarks);
    ValidateLandmarks(*given, mesh, landmarks);
  }
  mesh.V *= UnitsToMillimetres(units);
  CheckFaceSize(mesh, 1.0, path);
  return mesh;
}

// Given landmarks (input mesh indices) moved to the cleaned mesh.
std::vector<Landmark> RemapLandmarks(const LandmarkSet& set, const Cleaned& c) {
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

// Landmarks of a cleaned face: given (remapped) or detected; writes landmarks.json and its
// preview (when `preview` is not empty); returns the set and the report details.
LandmarkSet FaceLandmarks(const Cleaned& c, const LandmarkSet* given, const PipelineStages& s,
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

// A mesh file `DIR/<name>.<ext>` for a frame name (a safe file stem: never outside DIR), or "".
std::string FrameFile(const std::string& dir, const std::string& name, const std::string& where) {
  for (const char* ext : {".ply", ".obj", ".stl", ".off"}) {
    const fs::path p = PathInFolder(dir, name, ext, "motion frame name", where);
    std::error_code ec;
    if (fs::is_regular_file(p, ec)) return p.string();
  }
  return "";
}

Mesh ReadScaled(const std::string& path, const std::string& units) {
  ReadMeshOptions ro;
  ro.scale = UnitsToMillimetres(units);
  if (units != "mm") ro.gltf_mm_per_unit = 1.0;  // as ReadInput
  ro.load_texture = false;
  return ReadMesh(path, ro);
}

// A frame mesh (motion or truth) whose vertices must match `reference` one to one.
// `what` names the file ("motion frame"), `reference_name` the mesh ("the actor's input
// mesh"), `rule` the fix ("motion meshes must have the actor mesh's topology").
RowMatrixX3d ReadFrameVertices(const std::string& path, const std::string& units,
                               const Mesh& reference, const std::string& what,
                               const std::string& reference_name, const std::string& rule) {
  const Mesh m = ReadScaled(path, units);
  if (m.num_vertices() != reference.num_vertices()) {
    throw InvalidInput(what + " has " + std::to_string(m.num_vertices()) + " vertices but " +
                       reference_name + " has " + std::to_string(reference.num_vertices()) +
                       ", " + path + "; " + rule);
  }
  return m.V;
}

// neutral + sum_s w_s (shape_s - neutral), shapes read once (input topology, mm).
class Blender {
 public:
  Blender(const Mesh& neutral, std::string dir, std::string units, std::string what)
      : neutral_(neutral), dir_(std::move(dir)), units_(std::move(units)), what_(std::move(what)) {}
  RowMatrixX3d Frame(const std::map<std::string, double>& weights) {
    RowMatrixX3d v = neutral_.V;
    for (const auto& [name, w] : weights) {
      if (w == 0.0) continue;
      v += w * (Shape(name) - neutral_.V);
    }
    return v;
  }

 private:
  const RowMatrixX3d& Shape(const std::string& name) {
    auto it = shapes_.find(name);
    if (it != shapes_.end()) return it->second;
    const std::string path = Path(dir_, name + ".ply");
    const Mesh m = ReadScaled(path, units_);
    if (m.num_vertices() != neutral_.num_vertices()) {
      throw InvalidInput("shape has " + std::to_string(m.num_vertices()) + " vertices but the " +
                         what_ + " mesh has " + std::to_string(neutral_.num_vertices()) + ", " +
                         path + "; shapes must have the " + what_ + " mesh's topology");
    }
    return shapes_.emplace(name, m.V).first->second;
  }
  const Mesh& neutral_;
  std::string dir_, units_, what_;
  std::map<std::string, RowMatrixX3d> shapes_;
};

}  // namespace

std::string PipelineReportMarkdown(const json& report) {
  std::ostringstream md;
  auto num = [](const json& v) -> std::string {
    if (v.is_number_integer()) return std::to_string(v.get<long long>());
    if (v.is_number()) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.4g", v.get<double>());
      return buf;
    }
    if (v.is_string()) return v.get<std::string>();
    return v.dump();
  };
  md << "# facerig report\n\n";
  if (report.contains("config")) md << "Pipeline file: `" << num(report["config"]) << "`  \n";
  if (report.contains("out")) md << "Output folder: `" << num(report["out"]) << "`  \n";
  if (report.contains("total_seconds")) md << "Total: " << num(report["total_seconds"]) << " s\n";
  md << "\n## Stages\n\n| stage | seconds | what it did |\n|---|---|---|\n";
  const json stages = report.value("stages", json::array());
  for (const auto& st : stages) {
    std::string what;
    for (const auto& [k, v] : st.items()) {
      if (k == "stage" || k == "seconds" || v.is_object() || v.is_array()) continue;
      what += (what.empty() ? "" : ", ") + k + " " + num(v);
    }
    md << "| " << st.value("stage", std::string("?")) << " | "
       << (st.contains("seconds") ? num(st["seconds"]) : "") << " | " << what << " |\n";
  }
  // Error summaries: objects with at least two of mean/median/p95/max/rms (as report.html).
  md << "\n## Accuracy (mm)\n\n| stage | what | mean | median | p95 | max | rms |\n|---|---|---|---|---|---|---|\n";
  int rows = 0;
  std::function<void(const json&, const std::string&, const std::string&)> walk =
      [&](const json& v, const std::string& stage, const std::string& path) {
        if (!v.is_object()) return;
        int n = 0;
        std::map<std::string, std::string> cells;
        for (const char* key : {"mean", "median", "p95", "max", "rms"}) {
          for (const auto& k : {std::string(key), std::string(key) + "_mm"})
            if (v.contains(k) && v[k].is_number()) {
              cells[key] = num(v[k]);
              ++n;
              break;
            }
        }
        if (n >= 2) {
          md << "| " << stage << " | " << (path.empty() ? "(stage)" : path);
          for (const char* key : {"mean", "median", "p95", "max", "rms"}) md << " | " << cells[key];
          md << " |\n";
          ++rows;
        }
        for (const auto& [k, c] : v.items())
          if (c.is_object()) walk(c, stage, path.empty() ? k : path + " > " + k);
      };
  for (const auto& st : stages) walk(st, st.value("stage", std::string("?")), "");
  if (rows == 0) md << "| (no ground truth) | | | | | | |\n";
  if (report.contains("viewer") && report["viewer"].contains("html"))
    md << "\nViewer: `" << num(report["viewer"]["html"]) << "`\n";
  return md.str();
}

json RunPipeline(const PipelineConfig& config, const PipelineRunOptions& run) {
  const auto start = Clock::now();
  const std::string& out = config.out;
  const PipelineActor& A = config.actor;
  const PipelineTarget& T = config.target;
  const PipelineStages& S = config.stages;
  if (out.empty()) {
    throw InvalidInput("no output folder, " + config.where + "; give \"out\" in the file or --out");
  }

  // ---- checks before the first stage --------------------------------------------------
  CheckOutputPath(out + "/", config.where + " \"out\"");
  if (!S.fit_method.empty()) {
    const auto methods = FitMethods();
    if (std::find(methods.begin(), methods.end(), S.fit_method) == methods.end()) {
      std::string list;
      for (const auto& m : methods) list += (list.empty() ? "" : " | ") + m;
      throw InvalidInput("unknown fit method '" + S.fit_method + "', " + config.where +
                         " \"stages.fit.method\"; use one of " + list);
    }
  }
  // Motion frame names (and files), and the truth of each.
  std::vector<std::string> motion_files, frame_names;
  FeatureMotion json_motion;
  if (A.motion.kind == PipelineMotion::Kind::kMeshes) {
    motion_files = ExpandMeshList(A.motion.meshes);
    for (const auto& f : motion_files) frame_names.push_back(FrameName(f));
  } else if (A.motion.kind == PipelineMotion::Kind::kBlendshapes) {
    for (const auto& f : A.motion.frames) frame_names.push_back(f.name);
  } else if (A.motion.kind == PipelineMotion::Kind::kJson) {
    json_motion = ReadMotion(A.motion.json);
    frame_names = json_motion.frame_names;
  }
  // Frame names choose truth files and per-frame outputs: safe stems, each its own.
  CheckFileStems(frame_names, "motion frame name",
                 A.motion.kind == PipelineMotion::Kind::kJson ? A.motion.json
                                                              : config.where + " \"actor.motion\"");
  std::vector<std::string> truth_files;
  if (T.truth == PipelineTarget::Truth::kMeshes) {
    for (const auto& n : frame_names) {
      truth_files.push_back(FrameFile(T.truth_dir, n, config.where + " \"target.truth\""));
      if (truth_files.back().empty())
        throw IoError("no truth mesh for motion frame '" + n + "' in " + T.truth_dir + ", " +
                      config.where + " \"target.truth\"; name the truth meshes like the motion frames (" + n +
                      ".ply)");
    }
  }
  const bool has_motion = A.motion.kind != PipelineMotion::Kind::kNone;
  const bool mesh_motion = has_motion && A.motion.kind != PipelineMotion::Kind::kJson;
  std::string viewer_note;
  if (S.viewer) {
    if (!has_motion) viewer_note = "no actor motion: nothing to play";
    else if (T.present && S.as != "skin") viewer_note = "the viewer plays glTF skins; \"as\": \"morphs\" was asked";
  }
  const bool viewer = S.viewer && viewer_note.empty();
  if (viewer) CheckViewerAssets();

  json report;
  report["format"] = "facerig.report";
  report["version"] = 1;
  report["config"] = config.where;
  report["out"] = out;
  report["stages"] = json::array();
  for (const auto& st : run.extra_stages) report["stages"].push_back(st);
  Stages stages{report, run.log_prefix};
  const std::string adir = Path(out, "actor"), tdir = Path(out, "target");
  MakeDirectories(adir);
  if (T.present) MakeDirectories(tdir);
  std::vector<std::pair<std::string, std::string>> previews = run.extra_previews;

  // ---- actor ------------------------------------------------------------------------------
  auto t0 = Clock::now();
  LandmarkSet actor_given;
  Mesh actor_input;
  if (!A.capture_kind.empty()) {
    if (A.capture_kind == "structured_light") actor_input = CaptureStructuredLight(A.capture_path);
    else if (A.capture_kind == "stereo") actor_input = CaptureStereo(A.capture_path);
    else if (A.capture_kind == "multiview") actor_input = CaptureMultiview(A.capture_path);
    else if (A.capture_kind == "colmap") actor_input = CaptureColmap(A.capture_path);
    else actor_input = CapturePoints(A.capture_path);
    if (A.capture_kind == "colmap" || A.capture_kind == "points")
      actor_input.V *= UnitsToMillimetres(A.units);
    CheckFaceSize(actor_input, 1.0, "the reconstruction of " + A.capture_path);
    if (!A.landmarks.empty()) {
      actor_given = ReadLandmarks(A.landmarks);
      ValidateLandmarks(actor_given, actor_input, A.landmarks);
    }
    WriteMesh(Path(adir, "scan.ply"), actor_input);
    stages.Done("actor: capture (" + A.capture_kind + ")", t0,
                {{"out", Path(adir, "scan.ply")},
                 {"vertices", actor_input.num_vertices()},
                 {"faces", actor_input.num_faces()}});
    t0 = Clock::now();
  } else {
    actor_input = ReadInput(A.mesh, A.units, A.landmarks, &actor_given);
  }
  const Cleaned actor = Clean(std::move(actor_input), S);
  WriteMesh(Path(adir, "clean.ply"), actor.mesh);
  {
    json j = ToJson(actor.report);
    j["format"] = "facerig.clean_report";
    j["version"] = 1;
    j["input"] = A.capture_kind.empty() ? A.mesh : Path(adir, "scan.ply");
    j["output"] = Path(adir, "clean.ply");
    WriteTextFileAtomically(Path(adir, "clean_report.json"), j.dump(2) + "\n");
  }
  // Not clean.png: that is clean.ply's texture when the mesh has one (core/ply_io.cc).
  WriteImageAtomically(Path(adir, "clean_preview.png"), RenderPreview(actor.mesh));
  previews.push_back({"actor/clean_preview.png", "actor: the cleaned mesh"});
  {
    json d = {{"out", Path(adir, "clean.ply")},
              {"vertices_before", actor.report.vertices_before},
              {"vertices", actor.mesh.num_vertices()},
              {"faces", actor.mesh.num_faces()},
              {"holes_filled", actor.report.holes_filled},
              {"islands_removed", actor.report.islands_removed}};
    if (!A.surface_truth.empty()) {
      const SurfaceDistanceReport dist =
          MeasureSurfaceDistance(actor.mesh, ReadScaled(A.surface_truth, A.units), {});
      d["distance_to_truth_mm"] = {{"median", dist.median_mm}, {"p95", dist.p95_mm}};
    }
    stages.Done("actor: clean", t0, d);
  }

  t0 = Clock::now();
  json lm_details;
  const LandmarkSet actor_lm =
      FaceLandmarks(actor, A.landmarks.empty() ? nullptr : &actor_given, S, A.landmarks_truth,
                    Path(adir, "landmarks.json"), Path(adir, "landmarks.png"), &lm_details);
  previews.push_back({"actor/landmarks.png", "actor: landmarks"});
  stages.Done("actor: landmarks", t0, lm_details);

  t0 = Clock::now();
  std::vector<int> seeds;
  std::vector<std::string> seed_names;
  for (const auto& l : actor_lm.landmarks) {
    if (!l.found() || std::find(seeds.begin(), seeds.end(), l.vertex) != seeds.end()) continue;
    seeds.push_back(l.vertex);
    seed_names.push_back(l.name);
  }
  if (seeds.empty()) {
    throw InvalidInput("no landmark was found on the actor, " + config.where +
                       "; give \"actor.landmarks\" or check the mesh (docs/pipeline.md)");
  }
  std::vector<bool> region;
  if (!S.sample_whole_mesh) {
    ExpressiveRegionOptions ro;
    ro.margin_mm = S.sample_margin_mm;
    region = ExpressiveRegion(actor.mesh, seeds, ro);
  }
  SampleFeaturesOptions so;
  so.count = S.sample_count;
  so.spacing_mm = S.sample_spacing_mm;
  SamplingStats sstats;
  const Features features = SampleFeatures(actor.mesh, seeds, seed_names, region, so, &sstats);
  WriteFeatures(Path(adir, "features.json"), features);
  stages.Done("actor: sample", t0,
              {{"out", Path(adir, "features.json")},
               {"features", sstats.count},
               {"mean_spacing_mm", sstats.mean_spacing_mm},
               {"coverage_radius_mm", sstats.coverage_radius_mm}});

  t0 = Clock::now();
  SegmentOptions sego;
  sego.method = S.segment_method == "geometric"     ? SegmentMethod::kGeometric
                : S.segment_method == "topological" ? SegmentMethod::kTopological
                                                    : SegmentMethod::kCombined;
  const Segmentation seg = SegmentMesh(actor.mesh, features, sego);
  WriteSegmentation(Path(adir, "segments.json"), seg, features);
  stages.Done("actor: segment", t0,
              {{"out", Path(adir, "segments.json")},
               {"method", S.segment_method},
               {"segments", seg.triangles.rows()},
               {"disagreements", seg.disagreements}});

  t0 = Clock::now();
  FitOptions fo;
  if (!S.fit_method.empty()) fo.method = S.fit_method;
  const Rig rig = FitRig(actor.mesh, features, &seg, fo);
  WriteRig(Path(adir, "actor.rig"), rig);
  stages.Done("actor: fit", t0,
              {{"out", Path(adir, "actor.rig")},
               {"method", rig.method},
               {"vertices", rig.num_vertices()},
               {"features", rig.num_features()},
               {"weights", rig.weights.nonZeros()}});

  // Motion: feature motion, and the actor's frames (its truth) when given as meshes.
  FeatureMotion motion;
  std::vector<Mesh> actor_frames;  // cleaned topology
  if (has_motion) {
    t0 = Clock::now();
    if (mesh_motion) {
      Blender blend(actor.input, A.motion.shapes_dir, A.units, "actor's input");
      for (size_t f = 0; f < frame_names.size(); ++f) {
        RowMatrixX3d frame;
        if (A.motion.kind == PipelineMotion::Kind::kMeshes) {
          frame = ReadFrameVertices(motion_files[f], A.units, actor.input, "motion frame",
                                    "the actor's input mesh",
                                    "motion meshes must have the actor mesh's topology");
        } else {
          frame = blend.Frame(A.motion.frames[f].weights);
        }
        Mesh m;
        m.F = actor.mesh.F;
        m.V = ToCleanTopology(actor, frame);
        actor_frames.push_back(std::move(m));
      }
      motion = MotionFromMeshes(features, actor_frames, frame_names);
    } else {
      motion = json_motion;
      (void)ActorDisplacements(motion, features);  // ids and counts match the features
    }
    WriteMotion(Path(out, "motion.json"), motion);
    stages.Done("actor: motion", t0,
                {{"out", Path(out, "motion.json")},
                 {"frames", static_cast<int>(motion.frames.size())},
                 {"features", motion.num_features()},
                 {"from", A.motion.kind == PipelineMotion::Kind::kJson        ? "facerig.motion"
                          : A.motion.kind == PipelineMotion::Kind::kMeshes ? "meshes"
                                                                            : "blendshapes"}});
  }
  std::vector<bool> actor_mask = EvaluationMask(rig);
  for (size_t v = 0; v < actor_mask.size(); ++v) actor_mask[v] = actor_mask[v] && actor.mapped[v];
  if (!actor_frames.empty()) {
    t0 = Clock::now();
    const EvalReport eval = EvaluateRig(rig, actor_frames, frame_names, actor.mapped);
    const json eval_json = EvalReportToJson(eval);
    WriteTextFileAtomically(Path(adir, "eval.json"), eval_json.dump(2) + "\n");
    if (eval.worst_frame >= 0) {
      const Motion m = MotionFromMeshes(rig, {actor_frames[eval.worst_frame]}, {"worst"});
      Mesh shown = Reconstruct(rig, m).front();
      shown.C = HeatmapColors(eval.worst_errors, 2.0, actor_mask);
      shown.texture = cv::Mat();
      WriteImageAtomically(Path(adir, "heatmap.png"),
                           SideBySide({RenderPreview(shown)},
                                      {frame_names[eval.worst_frame] + " error, 0-2 mm"}));
      previews.push_back({"actor/heatmap.png", "actor: rig error of the worst frame (0-2 mm)"});
    }
    stages.Done("actor: eval", t0,
                {{"out", Path(adir, "eval.json")},
                 {"frames", static_cast<int>(actor_frames.size())},
                 {"worst_frame", eval.worst_frame >= 0 ? frame_names[eval.worst_frame] : ""},
                 {"summary", eval_json["summary"]}});
  }

  // ---- target -----------------------------------------------------------------------------
  std::unique_ptr<Rig> target_rig;
  std::vector<Eigen::VectorXd> target_errors;
  std::vector<bool> target_mask;
  RetargetResult retargeted;
  if (T.present) {
    t0 = Clock::now();
    LandmarkSet target_given;
    Mesh target_read = ReadInput(T.mesh, T.units, T.landmarks, &target_given);
    const Cleaned target = T.onto ? AsRead(std::move(target_read)) : Clean(std::move(target_read), S);
    WriteMesh(Path(tdir, "clean.ply"), target.mesh);
    stages.Done("target: clean", t0,
                {{"out", Path(tdir, "clean.ply")},
                 {"vertices_before", target.report.vertices_before},
                 {"vertices", target.mesh.num_vertices()},
                 {"holes_filled", target.report.holes_filled}});

    t0 = Clock::now();
    json tlm_details;
    const LandmarkSet target_lm =
        FaceLandmarks(target, T.landmarks.empty() ? nullptr : &target_given, S, T.landmarks_truth,
                      Path(tdir, "landmarks.json"), "", &tlm_details);
    stages.Done("target: landmarks", t0, tlm_details);

    t0 = Clock::now();
    const Correspondence corr = Correspond(actor.mesh, features, actor_lm, target.mesh, target_lm);
    WriteFeatures(Path(tdir, "features.json"), corr.target_features);
    WriteTextFileAtomically(Path(tdir, "correspond.json"), CorrespondenceReportJson(corr) + "\n");
    stages.Done("correspond", t0,
                {{"out", Path(tdir, "features.json")},
                 {"features_placed", corr.target_features.size()},
                 {"features_unplaced", corr.unplaced_ids.size()},
                 {"landmarks_used", corr.landmark_names.size()},
                 {"similarity_rms_mm", corr.similarity_rms},
                 {"mean_projection_distance_mm", corr.mean_projection_distance},
                 {"residual_mean_mm", corr.residual_mean},
                 {"residual_p95_mm", corr.residual_p95}});

    t0 = Clock::now();
    target_rig = std::make_unique<Rig>(FitRig(target.mesh, corr.target_features, nullptr, fo));
    WriteRig(Path(tdir, "target.rig"), *target_rig);
    stages.Done("target: fit", t0,
                {{"out", Path(tdir, "target.rig")},
                 {"method", target_rig->method},
                 {"vertices", target_rig->num_vertices()},
                 {"features", target_rig->num_features()},
                 {"weights", target_rig->weights.nonZeros()}});

    if (has_motion) {
      t0 = Clock::now();
      TransferOptions to;
      to.mode = ParseTransferMode(S.transfer);
      const FeatureTransfer transfer = BuildFeatureTransfer(corr, actor.mesh, features, *target_rig, to);
      retargeted = RetargetMotion(transfer, motion, features);
      GltfExportOptions gltf;
      gltf.mode = S.as == "morphs" ? GltfAnimation::kMorphs : GltfAnimation::kSkin;
      gltf.fps = S.fps;
      const GltfExportStats glb = ExportAnimationGltf(Path(out, "animation.glb"), *target_rig,
                                                      retargeted.feature_displacements,
                                                      retargeted.frame_names, gltf);
      json d = {{"out", Path(out, "animation.glb")},
                {"transfer", S.transfer},
                {"as", S.as},
                {"frames", glb.frames},
                {"joints", glb.joints},
                {"morph_targets", glb.morph_targets},
                {"truncated_vertices", glb.truncated_vertices},
                {"unmatched_features", transfer.unmatched.size()}};
      // The frame that moves most, for the preview.
      int shown = 0;
      double most = -1;
      for (size_t f = 0; f < retargeted.feature_displacements.size(); ++f) {
        const double m = retargeted.feature_displacements[f].rowwise().norm().mean();
        if (m > most) most = m, shown = static_cast<int>(f);
      }
      Mesh shown_truth;
      if (T.truth != PipelineTarget::Truth::kNone) {
        target_mask = EvaluationMask(*target_rig);
        for (size_t v = 0; v < target_mask.size(); ++v) target_mask[v] = target_mask[v] && target.mapped[v];
        Blender blend(target.input, T.truth_dir, T.units, "target's input");
        const RigEvaluator target_eval(*target_rig);  // the product `reconstruct` uses
        for (size_t f = 0; f < retargeted.feature_displacements.size(); ++f) {
          RowMatrixX3d truth;
          if (T.truth == PipelineTarget::Truth::kMeshes) {
            truth = ReadFrameVertices(truth_files[f], T.units, target.input, "truth mesh",
                                      "the target mesh",
                                      "truth meshes must have the target mesh's topology");
          } else {
            truth = blend.Frame(A.motion.frames[f].weights);
          }
          const RowMatrixX3d want = ToCleanTopology(target, truth);
          target_errors.push_back(VertexErrors(target_eval.Apply(retargeted.feature_displacements[f]), want));
          if (static_cast<int>(f) == shown) {
            shown_truth = target.mesh;
            shown_truth.V = want;
          }
        }
        d["error_vs_truth_mm"] = Stats(PoolErrors(target_errors, target_mask));
      }
      {
        Mesh frame = target.mesh;
        frame.V = RigEvaluator(*target_rig).Apply(retargeted.feature_displacements[shown]);
        std::vector<cv::Mat> images = {RenderPreview(target.mesh), RenderPreview(frame)};
        std::vector<std::string> captions = {"target", "retargeted " + retargeted.frame_names[shown]};
        if (shown_truth.num_vertices() > 0) {
          images.push_back(RenderPreview(shown_truth));
          captions.push_back("truth");
        }
        WriteImageAtomically(Path(out, "retarget.png"), SideBySide(images, captions));
        previews.push_back({"retarget.png", "retarget: target, retargeted " +
                                                retargeted.frame_names[shown] +
                                                (shown_truth.num_vertices() ? ", truth" : "")});
      }
      stages.Done("retarget + export", t0, d);
      if (T.onto) WriteOnto(T, S, *target_rig, retargeted, motion.head_poses, out, stages);
    }
  }

  // The actor's rig playing the same frames (beside animation.glb).
  std::vector<Eigen::VectorXd> actor_errors;
  if (has_motion) {
    t0 = Clock::now();
    const std::vector<RowMatrixX3d> actor_disp = ActorDisplacements(motion, features);
    GltfExportOptions gltf;
    gltf.name = "actor";
    gltf.fps = S.fps;
    const GltfExportStats glb =
        ExportAnimationGltf(Path(out, "actor.glb"), rig, actor_disp, motion.frame_names, gltf);
    const RigEvaluator actor_eval(rig);
    for (size_t f = 0; f < actor_frames.size(); ++f)
      actor_errors.push_back(VertexErrors(actor_eval.Apply(actor_disp[f]), actor_frames[f].V));
    stages.Done("actor: export", t0,
                {{"out", Path(out, "actor.glb")}, {"frames", glb.frames}, {"joints", glb.joints}});
  }

  // With stages run elsewhere (the demo's synth and scan), their time counts too.
  double extra_seconds = 0;
  for (const auto& st : run.extra_stages)
    if (st.contains("seconds") && st["seconds"].is_number()) extra_seconds += st["seconds"].get<double>();
  report["total_seconds"] = Seconds(start) + extra_seconds;
  if (viewer) {
    const auto tv = Clock::now();
    ViewerInputs vi;
    vi.title = run.title.empty()
                   ? "facerig run: " + fs::path(config.where).filename().string()
                   : run.title;
    vi.models.push_back({"actor: its rig's reconstruction", "actor.glb", &rig, actor_errors, actor_mask});
    if (target_rig)
      vi.models.push_back({"target: retargeted", "animation.glb", target_rig.get(), target_errors, target_mask});
    for (const auto& [file, caption] : previews) vi.previews.push_back({file, caption});
    report["viewer"] = WriteViewerReport(out, report, vi);
    report["viewer"]["seconds"] = Seconds(tv);
    LogInfo(run.log_prefix + ": viewer (" + Fixed(Seconds(tv), 2) + " s)");
  } else if (S.viewer) {
    report["viewer"] = {{"skipped", viewer_note}};
  }
  WriteTextFileAtomically(Path(out, "report.md"), PipelineReportMarkdown(report));
  WriteTextFileAtomically(Path(out, "report.json"), report.dump(2) + "\n");
  return report;
}

}  // namespace facerig
