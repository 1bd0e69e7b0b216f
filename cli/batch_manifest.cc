#include "cli/batch_manifest.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>

#include "core/errors.h"
#include "core/atomic_file.h"
#include "core/safe_path.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Flags the workflow sets itself per stage: a manifest may not give them.
const std::map<std::string, std::set<std::string>>& ReservedFlags() {
  static const std::map<std::string, std::set<std::string>> r = {
      {"capture", {"structured-light", "stereo", "multiview", "colmap", "points", "out"}},
      {"clean", {"in", "out", "report"}},
      {"landmarks", {"in", "out"}},
      {"sample", {"in", "landmarks", "out"}},
      {"segment", {"in", "features", "out"}},
      {"fit", {"in", "features", "segments", "out"}},
      {"track", {"rig", "take", "out", "frames", "report", "meshes", "dense", "preview"}},
      {"motion_join", {"in", "out", "report"}},
      {"correspond",
       {"source", "source-features", "source-landmarks", "target", "target-landmarks", "out",
        "report"}},
      {"retarget",
       {"source-rig", "target-rig", "motion", "source-landmarks", "target-landmarks", "out"}},
  };
  return r;
}

struct Ctx {
  std::string where, base_dir;

  [[noreturn]] void Bad(const std::string& key, const std::string& what,
                        const std::string& todo) const {
    throw InvalidInput((key.empty() ? "" : "\"" + key + "\" ") + what + ", " + where + "; " +
                       todo);
  }
  void Keys(const json& obj, const std::string& key, const std::set<std::string>& allowed,
            bool object_required = true) const {
    if (!obj.is_object()) {
      if (object_required) Bad(key, "must be a JSON object", "see docs/pipeline.md, \"Batch manifest\"");
      return;
    }
    for (const auto& item : obj.items()) {
      if (allowed.count(item.key())) continue;
      std::string list;
      for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
      Bad((key.empty() ? "" : key + ".") + item.key(), "is an unknown key", "allowed: " + list);
    }
  }
  std::string String(const json& obj, const std::string& name, const std::string& key) const {
    if (!obj.contains(name)) Bad(key, "is missing", "give it (see docs/pipeline.md, \"Batch manifest\")");
    const json& v = obj[name];
    if (!v.is_string() || v.get_ref<const std::string&>().empty())
      Bad(key, "must be a non-empty string", "give a string");
    return v.get<std::string>();
  }
  std::string Name(const json& obj, const std::string& key, const std::string& what) const {
    return CheckFileStem(String(obj, "name", key + ".name"), what, where + " \"" + key + ".name\"");
  }
  std::string Path(const json& obj, const std::string& name, const std::string& key,
                   bool folder) const {
    fs::path p(String(obj, name, key));
    if (!p.is_absolute() && !base_dir.empty()) p = fs::path(base_dir) / p;
    const std::string s = fs::absolute(p).lexically_normal().string();
    std::error_code ec;
    if (folder ? !fs::is_directory(s, ec) : !fs::exists(s, ec))
      throw IoError(std::string(folder ? "folder " : "file ") + s + " (\"" + key +
                    "\") does not exist, " + where +
                    "; check the path (relative paths are relative to the manifest's folder)");
    return s;
  }
  int Int(const json& v, const std::string& key, int lo, int hi) const {
    if (!v.is_number_integer() || v.get<long long>() < lo || v.get<long long>() > hi)
      Bad(key, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]",
          "give an integer");
    return static_cast<int>(v.get<long long>());
  }
  void Array(const json& v, const std::string& key, bool non_empty) const {
    if (!v.is_array() || (non_empty && v.empty()))
      Bad(key, non_empty ? "must be a non-empty array" : "must be an array", "give a JSON array");
  }
};

template <typename T>
void CheckUnique(const Ctx& c, const std::vector<T>& items, const std::string& key) {
  std::set<std::string> seen;
  for (const T& i : items)
    if (!seen.insert(i.name).second)
      c.Bad(key, "has the name \"" + PrintableName(i.name) + "\" twice",
            "give each a name of its own (it becomes a folder)");
}

BatchActor ParseActor(const Ctx& c, const json& a, const std::string& key) {
  c.Keys(a, key, {"name", "neutral", "capture", "rom", "takes"});
  BatchActor actor;
  actor.name = c.Name(a, key, "actor name");
  if (a.contains("neutral") == a.contains("capture"))
    c.Bad(key, "needs one of \"neutral\" (a mesh) and \"capture\" (a capture folder)",
          "give exactly one");
  if (a.contains("neutral")) actor.neutral = c.Path(a, "neutral", key + ".neutral", false);
  if (a.contains("capture")) {
    const json& cap = a["capture"];
    const std::string ck = key + ".capture";
    c.Keys(cap, ck, {"structured_light", "stereo", "multiview", "colmap"});
    if (cap.size() != 1)
      c.Bad(ck, "must name one capture folder", "e.g. {\"structured_light\": \"ana/neutral\"}");
    const std::string kind = cap.begin().key();
    actor.capture = c.Path(cap, kind, ck + "." + kind, true);
    actor.capture_kind = kind == "structured_light" ? "structured-light" : kind;
  }
  if (a.contains("rom")) actor.rom = c.Path(a, "rom", key + ".rom", true);
  if (!a.contains("takes")) c.Bad(key + ".takes", "is missing", "give the actor's takes");
  c.Array(a["takes"], key + ".takes", true);
  for (size_t t = 0; t < a["takes"].size(); ++t) {
    const std::string tk = key + ".takes[" + std::to_string(t) + "]";
    const json& take = a["takes"][t];
    c.Keys(take, tk, {"name", "frames"});
    BatchTake bt{c.Name(take, tk, "take name"), c.Path(take, "frames", tk + ".frames", true)};
    if (!actor.rom.empty() && bt.name == "rom")
      c.Bad(tk + ".name", "is \"rom\", the actor's ROM take", "rename the take");
    actor.takes.push_back(bt);
  }
  CheckUnique(c, actor.takes, key + ".takes");
  return actor;
}

// One stage's options: flag name -> string, number, or true (a flag without value); false
// leaves the flag out.
std::vector<std::string> ParseStageArgs(const Ctx& c, const json& o, const std::string& stage,
                                        const std::string& key) {
  if (!o.is_object()) c.Bad(key, "must be a JSON object of flag: value", "e.g. {\"count\": 300}");
  static const std::regex flag("[a-z][a-z0-9-]{0,63}");
  std::vector<std::string> args;
  for (const auto& item : o.items()) {
    const std::string k = key + "." + item.key(), name = item.key();
    if (stage == "track" && name == "chunk_frames") continue;
    if (!std::regex_match(name, flag))
      c.Bad(k, "is not a flag name", "give the flag without its dashes, e.g. \"count\"");
    if (ReservedFlags().at(stage).count(name) || name == "quiet" || name == "verbose" ||
        name == "help")
      c.Bad(k, "is set by the workflow itself", "leave it out");
    const json& v = item.value();
    if (v.is_boolean()) {
      if (v.get<bool>()) args.push_back("--" + name);
    } else if (v.is_string()) {
      if (v.get_ref<const std::string&>().find('\0') != std::string::npos)
        c.Bad(k, "holds a NUL character", "give a plain string");
      args.insert(args.end(), {"--" + name, v.get<std::string>()});
    } else if (v.is_number() && std::isfinite(v.get<double>())) {
      args.insert(args.end(), {"--" + name, v.dump()});
    } else {
      c.Bad(k, "must be a string, a finite number or a boolean", "give a flag's value");
    }
  }
  return args;
}

void ParseOptions(const Ctx& c, const json& o, BatchManifest& m) {
  const std::set<std::string> stages(BatchStages().begin(), BatchStages().end());
  c.Keys(o, "options", stages);
  for (const auto& item : o.items()) {
    const std::string key = "options." + item.key();
    m.args[item.key()] = ParseStageArgs(c, item.value(), item.key(), key);
    if (item.key() == "track" && item.value().contains("chunk_frames"))
      m.chunk_frames = c.Int(item.value()["chunk_frames"], key + ".chunk_frames", 1, 1000000);
  }
}

void ParseResources(const Ctx& c, const json& o, BatchManifest& m) {
  const std::set<std::string> stages(BatchStages().begin(), BatchStages().end());
  c.Keys(o, "resources", stages);
  for (const auto& item : o.items()) {
    const std::string key = "resources." + item.key();
    c.Keys(item.value(), key, {"threads", "mem_mb", "runtime"});
    BatchResources r;
    const json& v = item.value();
    if (v.contains("threads")) r.threads = c.Int(v["threads"], key + ".threads", 1, 1024);
    if (v.contains("mem_mb")) r.mem_mb = c.Int(v["mem_mb"], key + ".mem_mb", 1, 1 << 30);
    if (v.contains("runtime")) r.runtime_min = c.Int(v["runtime"], key + ".runtime", 1, 100000);
    m.resources[item.key()] = r;
  }
}

}  // namespace

const std::vector<std::string>& BatchStages() {
  static const std::vector<std::string> s = {"capture", "clean",  "landmarks",   "sample",
                                             "segment", "fit",    "track",       "motion_join",
                                             "correspond", "retarget"};
  return s;
}

std::string BatchStageCommand(const std::string& stage) {
  return stage == "motion_join" ? "motion-join" : stage;
}

BatchManifest ParseBatchManifest(const std::string& text, const std::string& where,
                                 const std::string& base_dir) {
  const Ctx c{where, base_dir};
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw InvalidInput("not valid JSON (" + std::string(e.what()) + "), " + where +
                       "; fix the syntax");
  }
  c.Keys(j, "", {"format", "version", "actors", "targets", "options", "resources"});
  if (!j.contains("format") || j["format"] != "facerig.batch")
    c.Bad("format", "must be \"facerig.batch\"", "this is not a batch manifest");
  if (!j.contains("version") || j["version"] != 1)
    c.Bad("version", "must be 1", "write a version 1 manifest (docs/pipeline.md)");
  BatchManifest m;
  if (!j.contains("actors")) c.Bad("actors", "is missing", "give the day's actors");
  c.Array(j["actors"], "actors", true);
  for (size_t a = 0; a < j["actors"].size(); ++a)
    m.actors.push_back(ParseActor(c, j["actors"][a], "actors[" + std::to_string(a) + "]"));
  CheckUnique(c, m.actors, "actors");
  if (j.contains("targets")) {
    c.Array(j["targets"], "targets", false);
    for (size_t t = 0; t < j["targets"].size(); ++t) {
      const std::string key = "targets[" + std::to_string(t) + "]";
      const json& g = j["targets"][t];
      c.Keys(g, key, {"name", "mesh"});
      m.targets.push_back({c.Name(g, key, "target name"), c.Path(g, "mesh", key + ".mesh", false)});
    }
    CheckUnique(c, m.targets, "targets");
  }
  if (j.contains("options")) ParseOptions(c, j["options"], m);
  if (j.contains("resources")) ParseResources(c, j["resources"], m);
  return m;
}

BatchManifest ReadBatchManifest(const std::string& path) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw IoError("batch manifest " + path + " does not exist, --manifest; give a day.json");
  const std::string text = ReadFileToString(path, 16LL << 20);
  return ParseBatchManifest(text, path, fs::path(path).parent_path().string());
}

}  // namespace facerig
