// The pipeline file parser (cli/pipeline.h). Light on purpose: the standard library,
// nlohmann::json and core/errors only, so that fuzz/fuzz_pipeline.cc can link it alone.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "cli/pipeline.h"
#include "core/errors.h"
#include "core/gltf_io.h"
#include "core/safe_path.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Shared state of one parse: where the file is, for the messages.
struct Ctx {
  std::string where, base_dir;

  // "<what>, <where> "<key>"; <what to do>"
  [[noreturn]] void Bad(const std::string& key, const std::string& what,
                        const std::string& todo) const {
    throw InvalidInput((key.empty() ? "" : "\"" + key + "\" ") + what + ", " + where + "; " + todo);
  }
  [[noreturn]] void Missing(const std::string& key, const std::string& path,
                            const std::string& kind) const {
    throw IoError(kind + " " + path + " (\"" + key + "\") does not exist, " + where +
                  "; check the path (relative paths are relative to the pipeline file's folder)");
  }

  std::string Resolve(const std::string& p) const {
    const fs::path path(p);
    if (path.is_absolute() || base_dir.empty()) return path.lexically_normal().string();
    return (fs::path(base_dir) / path).lexically_normal().string();
  }

  void Keys(const json& obj, const std::string& key, const std::vector<std::string>& allowed) const {
    if (!obj.is_object()) Bad(key, "must be a JSON object", "see docs/pipeline.md, \"Pipeline file\"");
    for (const auto& item : obj.items()) {
      if (std::find(allowed.begin(), allowed.end(), item.key()) != allowed.end()) continue;
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      const std::string full = key.empty() ? item.key() : key + "." + item.key();
      Bad(full, "is an unknown key", "allowed " + (key.empty() ? std::string("at the top") : "in \"" + key + "\"") +
                                   ": " + list);
    }
  }

  std::string String(const json& v, const std::string& key) const {
    if (!v.is_string() || v.get_ref<const std::string&>().empty())
      Bad(key, "must be a non-empty string", "give a string");
    return v.get<std::string>();
  }
  std::string OneOf(const json& v, const std::string& key,
                    const std::vector<std::string>& choices) const {
    const std::string s = v.is_string() ? v.get<std::string>() : std::string();
    if (std::find(choices.begin(), choices.end(), s) == choices.end()) {
      std::string list;
      for (const auto& c : choices) list += (list.empty() ? "" : " | ") + c;
      Bad(key, "must be one of " + list, "use one of them");
    }
    return s;
  }
  bool Bool(const json& v, const std::string& key) const {
    if (!v.is_boolean()) Bad(key, "must be true or false", "give a boolean");
    return v.get<bool>();
  }
  double Number(const json& v, const std::string& key, double lo, double hi) const {
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < lo ||
        v.get<double>() > hi) {
      std::ostringstream range;
      range << "a number in [" << lo << ", " << hi << "]";
      Bad(key, "must be " + range.str(), "give " + range.str());
    }
    return v.get<double>();
  }
  int Int(const json& v, const std::string& key, long long lo, long long hi) const {
    if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi) {
      Bad(key, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]",
          "give an integer");
    }
    return static_cast<int>(v.get<long long>());
  }

  // Existing inputs, resolved.
  std::string File(const json& v, const std::string& key) const {
    const std::string p = Resolve(String(v, key));
    std::error_code ec;
    if (!fs::is_regular_file(p, ec)) Missing(key, p, "file");
    return p;
  }
  std::string Folder(const json& v, const std::string& key) const {
    const std::string p = Resolve(String(v, key));
    std::error_code ec;
    if (!fs::is_directory(p, ec)) Missing(key, p, "folder");
    return p;
  }
  std::string FileOrFolder(const json& v, const std::string& key) const {
    const std::string p = Resolve(String(v, key));
    std::error_code ec;
    if (!fs::exists(p, ec)) Missing(key, p, "path");
    return p;
  }
};

const std::vector<std::string> kUnits = {"mm", "cm", "dm", "m"};

bool IsJsonPath(const std::string& p) { return fs::path(p).extension() == ".json"; }

// The `<shape>.ply` files of a folder, sorted by name.
std::vector<std::string> ShapeNames(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    if (it->path().extension() == ".ply" && it->is_regular_file(ec))
      names.push_back(it->path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

void ParseMotion(const Ctx& c, const json& v, PipelineMotion& m) {
  const std::string key = "actor.motion";
  if (v.is_string()) {
    const std::string p = c.FileOrFolder(v, key);
    std::error_code ec;
    if (!fs::is_directory(p, ec) && IsJsonPath(p)) {
      m.kind = PipelineMotion::Kind::kJson;
      m.json = p;
    } else {
      m.kind = PipelineMotion::Kind::kMeshes;
      m.meshes = {p};
    }
    return;
  }
  if (v.is_array()) {
    if (v.empty()) c.Bad(key, "is an empty list", "list the motion meshes, or give their folder");
    m.kind = PipelineMotion::Kind::kMeshes;
    for (size_t i = 0; i < v.size(); ++i)
      m.meshes.push_back(c.FileOrFolder(v[i], key + "[" + std::to_string(i) + "]"));
    return;
  }
  if (!v.is_object()) {
    c.Bad(key, "must be a folder or list of meshes, a facerig.motion file, {\"take\"} or {\"shapes\", \"frames\"}",
          "see docs/pipeline.md, \"Pipeline file\"");
  }
  if (v.contains("take")) {
    c.Keys(v, key, {"take", "units", "truth", "max_bad_frames"});
    m.kind = PipelineMotion::Kind::kTake;
    m.take = c.Folder(v["take"], key + ".take");
    if (v.contains("units")) m.take_units = c.OneOf(v["units"], key + ".units", kUnits);
    if (v.contains("truth")) m.take_truth = c.File(v["truth"], key + ".truth");
    if (v.contains("max_bad_frames"))
      m.max_bad_frames = c.Int(v["max_bad_frames"], key + ".max_bad_frames", -1, 100000000);
    return;
  }
  c.Keys(v, key, {"shapes", "frames"});
  if (!v.contains("shapes")) c.Bad(key, "has no \"shapes\" folder", "give \"shapes\": DIR of <shape>.ply");
  m.kind = PipelineMotion::Kind::kBlendshapes;
  m.shapes_dir = c.Folder(v["shapes"], key + ".shapes");
  const std::vector<std::string> available = ShapeNames(m.shapes_dir);
  if (!v.contains("frames")) {
    if (available.empty())
      c.Bad(key + ".shapes", "(" + m.shapes_dir + ") has no <shape>.ply", "put the shape meshes in it");
    for (const auto& s : available) m.frames.push_back({s, {{s, 1.0}}});
    return;
  }
  const json& frames = v["frames"];
  if (!frames.is_array() || frames.empty())
    c.Bad(key + ".frames", "must be a non-empty list", "list {\"name\", \"weights\"} objects");
  std::set<std::string> names;
  for (size_t i = 0; i < frames.size(); ++i) {
    const std::string fk = key + ".frames[" + std::to_string(i) + "]";
    c.Keys(frames[i], fk, {"name", "weights"});
    if (!frames[i].contains("name")) c.Bad(fk, "has no \"name\"", "name every frame");
    PipelineBlendFrame f;
    f.name = c.String(frames[i]["name"], fk + ".name");
    const std::string problem = FileStemProblem(f.name);
    if (!problem.empty())
      c.Bad(fk + ".name",
            "(\"" + PrintableName(f.name) + "\") " + problem + " and cannot name a file",
            "use a plain file name: no folders, no control characters");
    if (!names.insert(f.name).second)
      c.Bad(fk + ".name", "repeats the frame name '" + f.name + "'", "give every frame its own name");
    if (frames[i].contains("weights")) {
      const json& w = frames[i]["weights"];
      if (!w.is_object()) c.Bad(fk + ".weights", "must be an object", "give {\"shape\": weight, ...}");
      for (const auto& item : w.items()) {
        const std::string wk = fk + ".weights." + item.key();
        if (!std::binary_search(available.begin(), available.end(), item.key())) {
          c.Missing(wk, (fs::path(m.shapes_dir) / (item.key() + ".ply")).string(), "shape");
        }
        f.weights[item.key()] = c.Number(item.value(), wk, -1e3, 1e3);
      }
    }
    m.frames.push_back(std::move(f));
  }
}

void ParseActor(const Ctx& c, const json& v, PipelineActor& a) {
  c.Keys(v, "actor", {"mesh", "capture", "units", "landmarks", "landmarks_truth", "surface_truth", "motion"});
  if (v.contains("mesh") == v.contains("capture"))
    c.Bad("actor", "needs exactly one of \"mesh\" and \"capture\"", "give the actor's mesh or its capture");
  if (v.contains("units")) a.units = c.OneOf(v["units"], "actor.units", kUnits);
  if (v.contains("mesh")) {
    a.mesh = c.File(v["mesh"], "actor.mesh");
  } else {
    const json& cap = v["capture"];
    c.Keys(cap, "actor.capture", Names(CaptureKindNames()));
    if (cap.size() != 1)
      c.Bad("actor.capture", "needs exactly one capture", "give one of structured_light, stereo, multiview, colmap, points");
    a.captured = true;
    a.capture_kind = FromName(CaptureKindNames(), cap.begin().key(), "actor.capture");
    const std::string key = "actor.capture." + cap.begin().key();
    a.capture_path = a.capture_kind == CaptureKind::kPoints ? c.File(cap.begin().value(), key)
                                                            : c.Folder(cap.begin().value(), key);
  }
  if (v.contains("landmarks")) a.landmarks = c.File(v["landmarks"], "actor.landmarks");
  if (v.contains("landmarks_truth")) a.landmarks_truth = c.File(v["landmarks_truth"], "actor.landmarks_truth");
  if (v.contains("surface_truth")) {
    if (!a.captured)
      c.Bad("actor.surface_truth", "is for a captured actor", "drop it (a mesh actor is its own surface)");
    a.surface_truth = c.File(v["surface_truth"], "actor.surface_truth");
  }
  if (v.contains("motion")) {
    ParseMotion(c, v["motion"], a.motion);
    if (a.captured && a.motion.kind == PipelineMotion::Kind::kTake && !a.motion.take_truth.empty())
      c.Bad("actor.motion.truth",
            "scores the tracking on the truth's topology, but a captured actor has another",
            "give the actor as \"mesh\" (the take's neutral) or drop the truth");
    if (a.captured && a.motion.kind != PipelineMotion::Kind::kJson &&
        a.motion.kind != PipelineMotion::Kind::kTake) {
      c.Bad("actor.motion",
            "is mesh or blendshape motion, but a captured actor has no fixed topology to read it on",
            "give the actor as \"mesh\" (the topology of its motion meshes) or its motion as a "
            "facerig.motion file");
    }
  }
}

void ParseTarget(const Ctx& c, const json& v, const PipelineActor& actor, PipelineTarget& t) {
  c.Keys(v, "target", {"mesh", "units", "landmarks", "landmarks_truth", "truth", "onto"});
  t.present = true;
  if (!v.contains("mesh")) c.Bad("target", "has no \"mesh\"", "give the target's mesh");
  t.mesh = c.File(v["mesh"], "target.mesh");
  if (v.contains("units")) t.units = c.OneOf(v["units"], "target.units", kUnits);
  if (v.contains("onto")) {
    if (v["onto"].is_string()) {
      t.onto_skin = c.OneOf(v["onto"], "target.onto", {"morphs", "skin"}) == "skin";
      t.onto = true;
    } else {
      t.onto = c.Bool(v["onto"], "target.onto");
    }
  }
  if (t.onto && !IsGltfPath(t.mesh))
    c.Bad("target.onto", "needs a .glb or .gltf \"target.mesh\"", "give the character's glTF or drop \"onto\"");
  if (v.contains("landmarks")) t.landmarks = c.File(v["landmarks"], "target.landmarks");
  if (v.contains("landmarks_truth")) t.landmarks_truth = c.File(v["landmarks_truth"], "target.landmarks_truth");
  if (!v.contains("truth")) return;
  if (actor.motion.kind == PipelineMotion::Kind::kNone)
    c.Bad("target.truth", "is given but the actor has no motion", "give \"actor.motion\" or drop the truth");
  const json& tr = v["truth"];
  if (tr.is_string()) {
    t.truth = PipelineTarget::Truth::kMeshes;
    t.truth_dir = c.Folder(tr, "target.truth");
    return;
  }
  c.Keys(tr, "target.truth", {"shapes"});
  if (!tr.contains("shapes")) c.Bad("target.truth", "has no \"shapes\"", "give \"shapes\": DIR or a folder of frames");
  const bool take_weights =
      actor.motion.kind == PipelineMotion::Kind::kTake && !actor.motion.take_truth.empty();
  if (actor.motion.kind != PipelineMotion::Kind::kBlendshapes && !take_weights)
    c.Bad("target.truth.shapes", "needs the actor's motion as a blendshape sequence or a take with its truth",
          "give \"actor.motion\": {\"shapes\", \"frames\"} or {\"take\", \"truth\"}, or the truth as a folder of frames");
  t.truth = PipelineTarget::Truth::kShapes;
  t.truth_dir = c.Folder(tr["shapes"], "target.truth.shapes");
  // A take's weights are in its truth file, checked against these shapes by the runner.
  const std::vector<std::string> available = ShapeNames(t.truth_dir);
  for (const auto& f : actor.motion.frames)
    for (const auto& [shape, w] : f.weights)
      if (!std::binary_search(available.begin(), available.end(), shape))
        c.Missing("target.truth.shapes", (fs::path(t.truth_dir) / (shape + ".ply")).string(), "shape");
}

void ParseStages(const Ctx& c, const json& v, PipelineStages& s) {
  c.Keys(v, "stages", {"clean", "landmarks", "sample", "segment", "fit", "retarget", "viewer"});
  if (v.contains("clean")) {
    const json& o = v["clean"];
    c.Keys(o, "stages.clean", {"target_vertices", "max_hole_diameter_mm", "fill_holes"});
    if (o.contains("target_vertices"))
      s.clean_target_vertices = c.Int(o["target_vertices"], "stages.clean.target_vertices", 0, 100000000);
    if (o.contains("max_hole_diameter_mm"))
      s.clean_max_hole_diameter_mm = c.Number(o["max_hole_diameter_mm"], "stages.clean.max_hole_diameter_mm", 0, 1e4);
    if (o.contains("fill_holes")) s.clean_fill_holes = c.Bool(o["fill_holes"], "stages.clean.fill_holes");
  }
  if (v.contains("landmarks")) {
    const json& o = v["landmarks"];
    c.Keys(o, "stages.landmarks", {"dlib", "colour"});
    if (o.contains("dlib")) s.landmarks_dlib = c.Bool(o["dlib"], "stages.landmarks.dlib");
    if (o.contains("colour")) s.landmarks_colour = c.Bool(o["colour"], "stages.landmarks.colour");
  }
  if (v.contains("sample")) {
    const json& o = v["sample"];
    c.Keys(o, "stages.sample", {"count", "spacing_mm", "whole_mesh", "margin_mm"});
    if (o.contains("spacing_mm")) {
      s.sample_spacing_mm = c.Number(o["spacing_mm"], "stages.sample.spacing_mm", 0.01, 1e4);
      if (!o.contains("count")) s.sample_count = 0;
    }
    if (o.contains("count")) s.sample_count = c.Int(o["count"], "stages.sample.count", 0, 10000000);
    if (s.sample_count == 0 && s.sample_spacing_mm <= 0)
      c.Bad("stages.sample", "needs a count above 0 or a spacing_mm", "give \"count\" or \"spacing_mm\"");
    if (o.contains("whole_mesh")) s.sample_whole_mesh = c.Bool(o["whole_mesh"], "stages.sample.whole_mesh");
    if (o.contains("margin_mm")) s.sample_margin_mm = c.Number(o["margin_mm"], "stages.sample.margin_mm", 0.01, 1e5);
  }
  if (v.contains("segment")) {
    const json& o = v["segment"];
    c.Keys(o, "stages.segment", {"method"});
    if (o.contains("method"))
      s.segment_method = FromName(SegmentMethodNames(),
                                  c.OneOf(o["method"], "stages.segment.method", Names(SegmentMethodNames())),
                                  "stages.segment.method");
  }
  if (v.contains("fit")) {
    const json& o = v["fit"];
    c.Keys(o, "stages.fit", {"method", "train"});
    // The method's name is checked against FitMethods() by the runner before the first stage.
    if (o.contains("method")) s.fit_method = c.String(o["method"], "stages.fit.method");
    if (o.contains("train")) s.fit_train = c.Folder(o["train"], "stages.fit.train");
  }
  if (v.contains("retarget")) {
    const json& o = v["retarget"];
    c.Keys(o, "stages.retarget", {"transfer", "as", "fps", "head_pose"});
    if (o.contains("head_pose")) s.head_pose = c.Bool(o["head_pose"], "stages.retarget.head_pose");
    if (o.contains("transfer"))
      s.transfer = FromName(TransferModeNames(),
                            c.OneOf(o["transfer"], "stages.retarget.transfer", Names(TransferModeNames())),
                            "stages.retarget.transfer");
    if (o.contains("as"))
      s.as = FromName(GltfAnimationNames(), c.OneOf(o["as"], "stages.retarget.as", Names(GltfAnimationNames())),
                      "stages.retarget.as");
    if (o.contains("fps")) s.fps = c.Number(o["fps"], "stages.retarget.fps", 0.001, 1e4);
  }
  if (v.contains("viewer")) s.viewer = c.Bool(v["viewer"], "stages.viewer");
}

}  // namespace

PipelineConfig ParsePipelineConfig(const std::string& json_text, const std::string& where,
                                   const std::string& base_dir) {
  const Ctx c{where, base_dir};
  json j;
  try {
    j = json::parse(json_text);
  } catch (const json::exception& e) {
    std::string msg = e.what();
    if (const auto* pe = dynamic_cast<const json::parse_error*>(&e))
      msg = "byte " + std::to_string(pe->byte);
    throw InvalidInput("not valid JSON (" + msg + "), " + where + "; fix the file's syntax");
  }
  if (!j.is_object()) c.Bad("", "the file is not a JSON object", "write {\"format\":\"facerig.pipeline\",\"version\":1,...}");
  auto shown = [&](const char* key) {
    std::string v = j.contains(key) ? j[key].dump() : std::string("missing");
    return v.size() > 40 ? v.substr(0, 40) + "..." : v;
  };
  if (!j.contains("format") || !j["format"].is_string() || j["format"] != "facerig.pipeline")
    c.Bad("format", "is " + shown("format") + ", not \"facerig.pipeline\"", "is this a pipeline file? see docs/pipeline.md");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    c.Bad("version", "is " + shown("version") + ", not 1", "this facerig reads version 1 pipeline files");
  c.Keys(j, "", {"format", "version", "out", "actor", "target", "stages"});
  PipelineConfig config;
  config.where = where;
  config.base_dir = base_dir;
  if (j.contains("out")) config.out = c.Resolve(c.String(j["out"], "out"));
  if (!j.contains("actor")) c.Bad("actor", "is missing", "give the actor's \"mesh\" or \"capture\"");
  ParseActor(c, j["actor"], config.actor);
  if (j.contains("target")) ParseTarget(c, j["target"], config.actor, config.target);
  if (j.contains("stages")) ParseStages(c, j["stages"], config.stages);
  return config;
}

PipelineConfig ReadPipelineConfig(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw IoError("pipeline file " + path + " does not exist, --config; give the path of a pipeline.json");
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError("cannot read " + path + ", --config; check its permissions");
  in.seekg(0, std::ios::end);
  const auto size = static_cast<long long>(in.tellg());
  if (size > (16LL << 20)) throw InvalidInput("pipeline file is over 16 MB, " + path + "; is it the right file?");
  in.seekg(0);
  std::string text(static_cast<size_t>(std::max(0LL, size)), '\0');
  in.read(text.data(), static_cast<std::streamsize>(text.size()));
  std::string base = fs::path(path).parent_path().string();
  if (base.empty()) base = ".";
  return ParsePipelineConfig(text, path, base);
}

}  // namespace facerig
