#include "track/take_truth.h"

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/safe_path.h"

namespace facerig {
namespace {

using nlohmann::json;

double Number(const json& v, const std::string& what, const std::string& where) {
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw InvalidInput("facerig.take " + what + " is not a finite number, " + where);
  return v.get<double>();
}

HeadPose ReadPose(const json& j, const std::string& frame, const std::string& where) {
  const std::string what = "frame '" + PrintableName(frame) + "' head_pose";
  if (!j.is_object() || !j.contains("rotation") || !j.contains("translation") ||
      !j["rotation"].is_array() || j["rotation"].size() != 3 || !j["translation"].is_array() ||
      j["translation"].size() != 3)
    throw InvalidInput("facerig.take " + what + " needs \"rotation\" (3 rows of 3) and "
                       "\"translation\" [x, y, z], " + where);
  HeadPose p;
  for (int a = 0; a < 3; ++a) {
    const json& row = j["rotation"][a];
    if (!row.is_array() || row.size() != 3)
      throw InvalidInput("facerig.take " + what + " rotation must be 3 rows of 3, " + where);
    for (int b = 0; b < 3; ++b) p.rotation(a, b) = Number(row[b], what, where);
    p.translation(a) = Number(j["translation"][a], what, where);
  }
  const double off = (p.rotation.transpose() * p.rotation - Eigen::Matrix3d::Identity()).norm();
  if (off > 1e-6 || p.rotation.determinant() < 0)
    throw InvalidInput("facerig.take " + what + " rotation is not a rotation, " + where);
  return p;
}

}  // namespace

TakeTruth ReadTakeTruth(const std::string& path) {
  const std::string text = ReadFileToString(path, 256LL << 20);
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    throw InvalidInput("take truth is not valid JSON (" + std::string(e.what()) + "), " + path);
  }
  if (!j.is_object() || j.value("format", "") != "facerig.take")
    throw InvalidInput("not a facerig.take file (format), " + path +
                       "; give the take.json that facerig synth --take writes");
  if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
    throw InvalidInput("unsupported facerig.take version, " + path + "; this build reads version 1");
  if (j.value("units", "") != "mm") throw InvalidInput("facerig.take units must be \"mm\", " + path);
  TakeTruth t;
  if (j.contains("neutral") && j["neutral"].is_object() && j["neutral"].contains("vertices") &&
      j["neutral"]["vertices"].is_number_integer())
    t.neutral_vertices = j["neutral"]["vertices"].get<int>();
  if (!j.contains("frames") || !j["frames"].is_array() || j["frames"].empty())
    throw InvalidInput("facerig.take has no \"frames\", " + path);
  const std::string dir = std::filesystem::path(path).parent_path().string();
  for (const json& f : j["frames"]) {
    if (!f.is_object() || !f.contains("name") || !f["name"].is_string())
      throw InvalidInput("facerig.take frame without \"name\", " + path);
    TakeTruthFrame fr;
    fr.name = f["name"].get<std::string>();
    if (!f.contains("truth") || !f["truth"].is_string())
      throw InvalidInput("facerig.take frame '" + PrintableName(fr.name) + "' has no \"truth\" mesh, " + path);
    fr.truth_mesh = PathInside(dir.empty() ? "." : dir, f["truth"].get<std::string>());
    if (fr.truth_mesh.empty())
      throw InvalidInput("facerig.take frame '" + PrintableName(fr.name) +
                         "' names a truth mesh outside the file's folder, " + path);
    if (!f.contains("head_pose"))
      throw InvalidInput("facerig.take frame '" + PrintableName(fr.name) + "' has no \"head_pose\", " + path);
    fr.pose = ReadPose(f["head_pose"], fr.name, path);
    if (f.contains("weights")) {
      if (!f["weights"].is_object())
        throw InvalidInput("facerig.take frame '" + PrintableName(fr.name) + "' weights must be an object, " + path);
      for (const auto& w : f["weights"].items())
        fr.weights[w.key()] = Number(w.value(), "weight " + PrintableName(w.key()), path);
    }
    t.frames.push_back(std::move(fr));
  }
  return t;
}

}  // namespace facerig
