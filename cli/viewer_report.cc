#include "cli/viewer_report.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>

#include "core/atomic_file.h"
#include "core/errors.h"

#ifndef FACERIG_VIEWER_DIR_DEFAULT
#error "FACERIG_VIEWER_DIR_DEFAULT must be defined by the build (cli/CMakeLists.txt)"
#endif
#ifndef FACERIG_THREE_DIR_DEFAULT
#error "FACERIG_THREE_DIR_DEFAULT must be defined by the build (cli/CMakeLists.txt)"
#endif

namespace facerig {
namespace {

namespace fs = std::filesystem;

constexpr const char* kWhere = "report viewer";

// The viewer's own files, copied from the template folder into OUT/viewer (report.html into OUT).
const char* const kTemplateFiles[] = {"boot.js", "report.js", "report.css"};

// three.js files the viewer imports (report.js: three, GLTFLoader, OrbitControls) and their
// imports, relative to the package folder; copied to OUT/viewer/three/ with the same layout so
// that their relative imports resolve.
const char* const kThreeModules[] = {
    "build/three.module.js",
    "build/three.core.js",
    "examples/jsm/loaders/GLTFLoader.js",
    "examples/jsm/utils/BufferGeometryUtils.js",
    "examples/jsm/utils/SkeletonUtils.js",
    "examples/jsm/controls/OrbitControls.js",
};

constexpr std::uint16_t kNotEvaluated = 65535;
constexpr std::uint16_t kMaxMicrons = 65534;

std::string EnvOr(const char* name, const char* fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : std::string(fallback);
}

std::string Base64(const std::string& in) {
  static const char* const kAlphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const std::uint32_t n = (static_cast<unsigned char>(in[i]) << 16) |
                            (static_cast<unsigned char>(in[i + 1]) << 8) |
                            static_cast<unsigned char>(in[i + 2]);
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += kAlphabet[(n >> 6) & 63];
    out += kAlphabet[n & 63];
  }
  if (i < in.size()) {
    std::uint32_t n = static_cast<unsigned char>(in[i]) << 16;
    if (i + 1 < in.size()) n |= static_cast<unsigned char>(in[i + 1]) << 8;
    out += kAlphabet[(n >> 18) & 63];
    out += kAlphabet[(n >> 12) & 63];
    out += i + 1 < in.size() ? kAlphabet[(n >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// A JavaScript string literal (JSON, ASCII only) of `text`.
std::string JsString(const std::string& text, const std::string& what) {
  try {
    return nlohmann::json(text).dump(-1, ' ', true);
  } catch (const nlohmann::json::exception&) {
    throw InvalidInput(what + " is not valid UTF-8, " + std::string(kWhere) +
                       "; reinstall the viewer's files (npm ci --prefix viewer)");
  }
}

// `file` (relative to out, or absolute inside it) as a path relative to out, with '/'.
std::string InsideOut(const fs::path& out, const std::string& file, const std::string& what) {
  if (file.empty()) throw InvalidInput(what + " has no file name, " + std::string(kWhere) + "; name the file");
  const fs::path p(file);
  const fs::path abs = fs::weakly_canonical(p.is_absolute() ? p : out / p);
  const fs::path rel = abs.lexically_relative(fs::weakly_canonical(out));
  if (rel.empty() || *rel.begin() == "..")
    throw InvalidInput(what + " " + file + " is outside the output folder " + out.string() + ", " +
                       kWhere + "; write it inside the output folder");
  if (!fs::is_regular_file(abs))
    throw InvalidInput(what + " not found, " + abs.string() + "; write it before the report");
  return rel.generic_string();
}

std::uint32_t U32(const std::string& b, size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + i]);
  return v;
}

struct GlbInfo {
  int vertices = 0;
  int frames = 0;
  int joints = 0;
};

// Counts of a facerig glb, from its JSON chunk: POSITION count of mesh 0, key count of
// animation 0, joints of skin 0.
GlbInfo ReadGlbInfo(const std::string& path, const std::string& bytes, const ViewerModel& m) {
  const auto bad = [&](const std::string& why) {
    return InvalidInput("not a glTF 2.0 binary (" + why + "), " + path +
                        "; write it with ExportAnimationGltf (.glb)");
  };
  if (bytes.size() < 20 || bytes.compare(0, 4, "glTF") != 0) throw bad("no glTF header");
  if (U32(bytes, 4) != 2) throw bad("version " + std::to_string(U32(bytes, 4)));
  const std::uint32_t json_len = U32(bytes, 12);
  if (U32(bytes, 16) != 0x4E4F534Au || 20ull + json_len > bytes.size()) throw bad("no JSON chunk");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(bytes.substr(20, json_len));
  } catch (const nlohmann::json::exception& e) {
    throw bad(std::string("JSON: ") + e.what());
  }
  GlbInfo info;
  try {
    const auto& accessors = j.at("accessors");
    int mesh = 0, skin = 0;
    if (!m.focus.empty()) {  // a character's file: its face node
      int node = -1;
      for (size_t n = 0; n < j.at("nodes").size(); ++n)
        if (j["nodes"][n].value("name", "") == m.focus && j["nodes"][n].contains("mesh")) node = static_cast<int>(n);
      if (node < 0)
        throw InvalidInput("the model has no mesh node named '" + m.focus + "', " + path +
                           "; name the face mesh's node");
      mesh = j["nodes"][node].at("mesh");
      skin = j["nodes"][node].value("skin", -1);
    }
    const int pos = j.at("meshes").at(mesh).at("primitives").at(0).at("attributes").at("POSITION");
    info.vertices = accessors.at(pos).at("count");
    const nlohmann::json* anim = nullptr;
    if (j.contains("animations") && j["animations"].is_array())
      for (const auto& a : j["animations"])
        if (!anim && (m.animation.empty() || a.value("name", "") == m.animation)) anim = &a;
    if (!anim)
      throw InvalidInput("the model has no animation" + (m.animation.empty() ? "" : " named '" + m.animation + "'") +
                         ", " + path + "; export the animation (ExportAnimationGltf) for the viewer");
    const int input = anim->at("samplers").at(0).at("input");
    info.frames = accessors.at(input).at("count");
    if (skin >= 0 && j.contains("skins") && skin < static_cast<int>(j["skins"].size()))
      info.joints = static_cast<int>(j["skins"][skin].at("joints").size());
  } catch (const nlohmann::json::exception& e) {
    throw bad(std::string("structure: ") + e.what());
  }
  return info;
}

// Per-frame errors as little-endian uint16 micrometres, frame-major.
std::string ErrorBytes(const ViewerModel& m, int vertices) {
  std::string out;
  out.reserve(2 * m.frame_errors_mm.size() * vertices);
  for (const Eigen::VectorXd& e : m.frame_errors_mm) {
    for (int v = 0; v < vertices; ++v) {
      std::uint16_t q = kNotEvaluated;
      if (m.error_mask.empty() || m.error_mask[v]) {
        const double um = std::isfinite(e[v]) ? std::max(0.0, e[v]) * 1000.0 : kMaxMicrons;
        q = static_cast<std::uint16_t>(std::min<double>(kMaxMicrons, std::round(um)));
      }
      out += static_cast<char>(q & 0xff);
      out += static_cast<char>(q >> 8);
    }
  }
  return out;
}

// Relative imports ('./x', '../x') of an ES module's source.
std::vector<std::string> RelativeImports(const std::string& src) {
  std::vector<std::string> out;
  for (const char* head : {"from", "import"}) {
    const size_t n = std::strlen(head);
    for (size_t at = src.find(head); at != std::string::npos; at = src.find(head, at + n)) {
      size_t i = at + n;
      while (i < src.size() && (src[i] == ' ' || src[i] == '\t')) ++i;
      if (i >= src.size() || (src[i] != '\'' && src[i] != '"')) continue;
      const char quote = src[i];
      const size_t end = src.find(quote, i + 1);
      if (end == std::string::npos) continue;
      const std::string spec = src.substr(i + 1, end - i - 1);
      if (spec.rfind("./", 0) == 0 || spec.rfind("../", 0) == 0) out.push_back(spec);
    }
  }
  return out;
}

class Writer {
 public:
  explicit Writer(fs::path out) : out_(std::move(out)) {}

  void Text(const std::string& rel, const std::string& text) {
    const fs::path p = out_ / rel;
    MakeDirectories(p.parent_path().string());
    WriteTextFileAtomically(p.string(), text);
    Count(rel, static_cast<long long>(text.size()));
  }
  void Binary(const std::string& rel, const std::string& bytes) {
    const fs::path p = out_ / rel;
    MakeDirectories(p.parent_path().string());
    WriteFileAtomically(p.string(), [&](std::ostream& os) { os.write(bytes.data(), bytes.size()); });
    Count(rel, static_cast<long long>(bytes.size()));
  }
  void Count(const std::string& rel, long long bytes) {
    files_.push_back(rel);
    bytes_ += bytes;
  }
  const std::vector<std::string>& files() const { return files_; }
  long long bytes() const { return bytes_; }

 private:
  fs::path out_;
  std::vector<std::string> files_;
  long long bytes_ = 0;
};

constexpr const char* kThreeFix =
    "run scripts/install-deps (npm ci --prefix viewer), or point FACERIG_THREE_DIR at an "
    "installed npm package `three`";
constexpr const char* kTemplateFix =
    "point FACERIG_VIEWER_DIR at the viewer/src folder of the facerig sources";

void CheckSource(const fs::path& dir, const std::string& rel, const std::string& what,
                 const std::string& fix) {
  const fs::path p = dir / rel;
  if (!fs::is_regular_file(p)) throw IoError(what + " not found, " + p.string() + "; " + fix);
}

std::string ReadSource(const fs::path& dir, const std::string& rel, const std::string& what,
                       const std::string& fix) {
  CheckSource(dir, rel, what, fix);
  return ReadFileToString((dir / rel).string());
}

}  // namespace

std::string ViewerTemplateDir() { return EnvOr("FACERIG_VIEWER_DIR", FACERIG_VIEWER_DIR_DEFAULT); }
std::string ViewerThreeDir() { return EnvOr("FACERIG_THREE_DIR", FACERIG_THREE_DIR_DEFAULT); }

void CheckViewerAssets() {
  const fs::path three_dir(ViewerThreeDir());
  for (const char* rel : kThreeModules) CheckSource(three_dir, rel, "three.js", kThreeFix);
  CheckSource(three_dir, "LICENSE", "three.js", kThreeFix);
  CheckSource(three_dir, "package.json", "three.js", kThreeFix);
  const fs::path tmpl_dir(ViewerTemplateDir());
  for (const char* rel : kTemplateFiles) CheckSource(tmpl_dir, rel, "viewer template", kTemplateFix);
  CheckSource(tmpl_dir, "report.html", "viewer template", kTemplateFix);
}

nlohmann::json WriteViewerReport(const std::string& out_dir, const nlohmann::json& report,
                                 const ViewerInputs& in) {
  const fs::path out(out_dir);
  if (!fs::is_directory(out))
    throw IoError("output folder not found, " + out_dir + "; create it before writing the report");
  if (!(in.error_scale_mm > 0) || !std::isfinite(in.error_scale_mm))
    throw InvalidInput("error_scale_mm must be > 0, " + std::string(kWhere) + "; pass a positive scale");

  // Sources first: a missing install fails before anything is written.
  const fs::path three_dir(ViewerThreeDir());
  const std::string three_fix = kThreeFix;
  std::map<std::string, std::string> three;  // path in the package -> source
  for (const char* rel : kThreeModules) three[rel] = ReadSource(three_dir, rel, "three.js", three_fix);
  const std::string three_license = ReadSource(three_dir, "LICENSE", "three.js", three_fix);
  std::string three_version = "unknown";
  try {
    three_version = nlohmann::json::parse(ReadSource(three_dir, "package.json", "three.js", three_fix))
                        .value("version", std::string("unknown"));
  } catch (const nlohmann::json::exception&) {
    throw IoError("three.js package.json is not JSON, " + (three_dir / "package.json").string() +
                  "; " + three_fix);
  }
  // The copied set must be closed under relative imports (a newer three may import more).
  for (const auto& [rel, src] : three) {
    const fs::path dir = fs::path(rel).parent_path();
    for (const std::string& spec : RelativeImports(src)) {
      const std::string target = (dir / spec).lexically_normal().generic_string();
      if (!three.count(target))
        throw IoError("three.js " + three_version + " " + rel + " imports " + target +
                      ", which the viewer does not copy, " + three_dir.string() +
                      "; install the version of viewer/package-lock.json (npm ci --prefix viewer)");
    }
  }
  const fs::path tmpl_dir(ViewerTemplateDir());
  const std::string tmpl_fix = kTemplateFix;
  std::map<std::string, std::string> tmpl;
  for (const char* rel : kTemplateFiles) tmpl[rel] = ReadSource(tmpl_dir, rel, "viewer template", tmpl_fix);
  const std::string html = ReadSource(tmpl_dir, "report.html", "viewer template", tmpl_fix);

  // Models and previews.
  nlohmann::json data;
  data["format"] = "facerig.viewer";
  data["version"] = 1;
  data["title"] = in.title;
  data["generator"] = std::string("facerig ") + FACERIG_VERSION;
  data["three"] = three_version;
  data["report"] = report;
  data["error_scale_mm"] = in.error_scale_mm;
  data["offline"] = "viewer/offline.js";
  // The output folder as given and absolute: the page shows report paths inside it as links.
  data["folder"] = out_dir;
  data["folder_abs"] = fs::weakly_canonical(out).string();
  data["models"] = nlohmann::json::array();
  data["previews"] = nlohmann::json::array();
  std::map<std::string, std::string> files;  // offline bundle: path -> bytes
  std::vector<std::pair<std::string, std::string>> error_files;
  for (size_t i = 0; i < in.models.size(); ++i) {
    const ViewerModel& m = in.models[i];
    const std::string what = "model " + std::to_string(i) + " (" + m.label + ")";
    const std::string rel = InsideOut(out, m.glb, what);
    std::string bytes = ReadFileToString((out / rel).string());
    const GlbInfo info = ReadGlbInfo((out / rel).string(), bytes, m);
    nlohmann::json jm = {{"label", m.label}, {"glb", rel}, {"vertices", info.vertices},
                         {"frames", info.frames}, {"joints", info.joints},
                         {"features", nullptr}, {"error", nullptr}};
    if (!m.animation.empty()) jm["animation"] = m.animation;
    if (!m.focus.empty()) jm["focus"] = m.focus;
    if (m.rig) {
      if (m.rig->num_vertices() != info.vertices)
        throw InvalidInput(what + ": the rig has " + std::to_string(m.rig->num_vertices()) +
                           " vertices, the glb " + std::to_string(info.vertices) + ", " + rel +
                           "; pass the rig the glb was exported from");
      if (info.joints != 0 && info.joints != m.rig->num_features() + 1)
        throw InvalidInput(what + ": the rig has " + std::to_string(m.rig->num_features()) +
                           " features, the glb " + std::to_string(info.joints) + " joints, " + rel +
                           "; pass the rig the glb was exported from");
      if (info.joints != 0) {
        nlohmann::json segs = nlohmann::json::array();
        for (int s = 0; s < m.rig->segments.rows(); ++s)
          segs.push_back({m.rig->segments(s, 0), m.rig->segments(s, 1), m.rig->segments(s, 2)});
        jm["features"] = {{"ids", m.rig->feature_ids},
                          {"vertices", m.rig->feature_vertices},
                          {"segments", segs}};
      }
    }
    if (!m.frame_errors_mm.empty()) {
      if (static_cast<int>(m.frame_errors_mm.size()) != info.frames)
        throw InvalidInput(what + ": " + std::to_string(m.frame_errors_mm.size()) +
                           " frames of errors for an animation of " + std::to_string(info.frames) +
                           ", " + rel + "; pass one error vector per frame");
      for (const auto& e : m.frame_errors_mm)
        if (e.size() != info.vertices)
          throw InvalidInput(what + ": an error vector has " + std::to_string(e.size()) +
                             " entries for " + std::to_string(info.vertices) + " vertices, " + rel +
                             "; pass one error per vertex");
      if (!m.error_mask.empty() && static_cast<int>(m.error_mask.size()) != info.vertices)
        throw InvalidInput(what + ": the error mask has " + std::to_string(m.error_mask.size()) +
                           " entries for " + std::to_string(info.vertices) + " vertices, " + rel +
                           "; pass one flag per vertex or none");
      const std::string efile = "viewer/error_" + std::to_string(i) + ".u16";
      error_files.emplace_back(efile, ErrorBytes(m, info.vertices));
      files[efile] = error_files.back().second;
      jm["error"] = {{"file", efile}, {"frames", info.frames}, {"vertices", info.vertices},
                     {"unit_mm", 0.001}, {"not_evaluated", kNotEvaluated}};
    }
    files[rel] = std::move(bytes);
    data["models"].push_back(jm);
  }
  for (size_t i = 0; i < in.previews.size(); ++i) {
    const ViewerPreview& p = in.previews[i];
    data["previews"].push_back(
        {{"file", InsideOut(out, p.file, "preview " + std::to_string(i))}, {"caption", p.caption}});
  }

  Writer w(out);
  for (const auto& [rel, src] : three) w.Text("viewer/three/" + rel, src);
  w.Text("viewer/three/LICENSE", three_license);
  for (const auto& [rel, src] : tmpl) w.Text("viewer/" + rel, src);
  for (const auto& [rel, bytes] : error_files) w.Binary(rel, bytes);
  w.Text("viewer/data.js",
         "// facerig report viewer data (facerig.viewer version 1), written with report.html.\n"
         "window.FACERIG_VIEWER = " +
             data.dump(-1, ' ', true, nlohmann::json::error_handler_t::replace) + ";\n");

  // The offline bundle: modules by document-relative path, files in base64.
  long long offline_bytes = 0;
  WriteFileAtomically((out / "viewer/offline.js").string(), [&](std::ostream& os) {
    const auto put = [&](const std::string& s) {
      os.write(s.data(), s.size());
      offline_bytes += static_cast<long long>(s.size());
    };
    put("// facerig report viewer: the modules and files of report.html for a page opened from disk\n"
        "// (file://), where browsers refuse module scripts and fetch(). Written with report.html.\n"
        "window.FACERIG_OFFLINE = {\"modules\": {\n");
    bool first = true;
    const auto module = [&](const std::string& key, const std::string& src) {
      put(std::string(first ? "" : ",\n") + JsString(key, key) + ": " + JsString(src, key));
      first = false;
    };
    module("viewer/report.js", tmpl.at("report.js"));
    for (const auto& [rel, src] : three) module("viewer/three/" + rel, src);
    put("\n}, \"files\": {\n");
    first = true;
    for (const auto& [rel, bytes] : files) {
      put(std::string(first ? "" : ",\n") + JsString(rel, rel) + ": \"" + Base64(bytes) + "\"");
      first = false;
    }
    put("\n}};\n");
  });
  w.Count("viewer/offline.js", offline_bytes);
  w.Text("report.html", html);

  return {{"html", (out / "report.html").string()},
          {"files", w.files().size()},
          {"bytes", w.bytes()},
          {"offline_bytes", offline_bytes},
          {"three", three_version}};
}

}  // namespace facerig
