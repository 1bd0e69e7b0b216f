// facerig.motion reading and writing (see retarget/motion_io.h).
#include "retarget/motion_io.h"

#include <cmath>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/json_int.h"

namespace facerig {

// A motion file is parsed into a JSON tree several times its size: 256 MiB of text at most
// (FACERIG_MAX_INPUT_MB raises it).
constexpr long long kMaxMotionFileBytes = 256LL << 20;

void ValidateMotion(const FeatureMotion& motion, const std::string& where) {
  if (motion.frames.empty())
    throw InvalidInput("motion has no frames, " + where + "; give at least one frame");
  if (motion.frame_names.size() != motion.frames.size())
    throw InvalidInput("motion has " + std::to_string(motion.frames.size()) + " frames but " +
                       std::to_string(motion.frame_names.size()) + " names, " + where);
  const Eigen::Index nf = motion.frames[0].rows();
  if (nf == 0) throw InvalidInput("motion has no features, " + where);
  if (!motion.ids.empty() && static_cast<Eigen::Index>(motion.ids.size()) != nf)
    throw InvalidInput("motion lists " + std::to_string(motion.ids.size()) + " ids for " +
                       std::to_string(nf) + " features, " + where);
  if (!motion.head_poses.empty() && motion.head_poses.size() != motion.frames.size())
    throw InvalidInput("motion has head poses for " + std::to_string(motion.head_poses.size()) +
                       " of " + std::to_string(motion.frames.size()) + " frames, " + where +
                       "; give every frame a head pose or none");
  if (!motion.fits.empty() && motion.fits.size() != motion.frames.size())
    throw InvalidInput("motion has fit summaries for " + std::to_string(motion.fits.size()) +
                       " of " + std::to_string(motion.frames.size()) + " frames, " + where);
  for (size_t i = 0; i < motion.head_poses.size(); ++i) {
    const MotionHeadPose& p = motion.head_poses[i];
    const double orth = (p.rotation.transpose() * p.rotation - Eigen::Matrix3d::Identity()).norm();
    if (!p.rotation.allFinite() || !p.translation.allFinite() || orth > 1e-6 ||
        p.rotation.determinant() < 0)
      throw InvalidInput("motion frame " + std::to_string(i) +
                         " has a head pose whose rotation is not a rotation, " + where);
  }
  for (size_t i = 0; i < motion.frames.size(); ++i) {
    if (motion.frames[i].rows() != nf)
      throw InvalidInput("motion frame " + std::to_string(i) + " has " +
                         std::to_string(motion.frames[i].rows()) + " positions, expected " +
                         std::to_string(nf) + ", " + where);
    if (!motion.frames[i].allFinite())
      throw InvalidInput("motion frame " + std::to_string(i) + " has a non-finite position, " +
                         where);
    if (motion.frame_names[i].empty())
      throw InvalidInput("motion frame " + std::to_string(i) + " has an empty name, " + where);
  }
}

namespace {

double Number(const nlohmann::json& v, const std::string& what, const std::string& where) {
  if (!v.is_number() || !std::isfinite(v.get<double>()))
    throw InvalidInput("facerig.motion " + what + " is not a finite number, " + where);
  return v.get<double>();
}

MotionHeadPose ReadHeadPose(const nlohmann::json& j, const std::string& where) {
  MotionHeadPose p;
  if (!j.is_object() || !j.contains("rotation") || !j.contains("translation"))
    throw InvalidInput("facerig.motion head_pose needs \"rotation\" and \"translation\", " + where);
  const auto& r = j["rotation"];
  const auto& t = j["translation"];
  if (!r.is_array() || r.size() != 3 || !t.is_array() || t.size() != 3)
    throw InvalidInput("facerig.motion head_pose rotation must be 3 rows of 3 and translation "
                       "[x, y, z], " + where);
  for (int a = 0; a < 3; ++a) {
    if (!r[a].is_array() || r[a].size() != 3)
      throw InvalidInput("facerig.motion head_pose rotation must be 3 rows of 3, " + where);
    for (int b = 0; b < 3; ++b) p.rotation(a, b) = Number(r[a][b], "head_pose rotation", where);
    p.translation(a) = Number(t[a], "head_pose translation", where);
  }
  return p;
}

MotionFrameFit ReadFrameFit(const nlohmann::json& j, const std::string& where) {
  if (!j.is_object()) throw InvalidInput("facerig.motion fit must be an object, " + where);
  MotionFrameFit f;
  if (j.contains("residual_median_mm")) f.residual_median_mm = Number(j["residual_median_mm"], "fit", where);
  if (j.contains("residual_p95_mm")) f.residual_p95_mm = Number(j["residual_p95_mm"], "fit", where);
  if (j.contains("coverage")) f.coverage = Number(j["coverage"], "fit", where);
  if (j.contains("start") && j["start"].is_string()) f.start = j["start"].get<std::string>();
  if (j.contains("flags")) {
    if (!j["flags"].is_array()) throw InvalidInput("facerig.motion fit flags must be a list, " + where);
    for (const auto& s : j["flags"]) {
      if (!s.is_string()) throw InvalidInput("facerig.motion fit flags must be strings, " + where);
      f.flags.push_back(s.get<std::string>());
    }
  }
  return f;
}

}  // namespace

std::string MotionToJsonText(const FeatureMotion& motion) {
  ValidateMotion(motion, "MotionToJsonText");
  nlohmann::json j;
  j["format"] = "facerig.motion";
  j["version"] = 1;
  j["units"] = "mm";
  j["features"] = motion.num_features();
  if (!motion.ids.empty()) j["ids"] = motion.ids;
  nlohmann::json frames = nlohmann::json::array();
  for (size_t i = 0; i < motion.frames.size(); ++i) {
    nlohmann::json pos = nlohmann::json::array();
    for (Eigen::Index r = 0; r < motion.frames[i].rows(); ++r)
      pos.push_back({motion.frames[i](r, 0), motion.frames[i](r, 1), motion.frames[i](r, 2)});
    nlohmann::json fr = {{"name", motion.frame_names[i]}, {"positions", std::move(pos)}};
    if (!motion.head_poses.empty()) {
      const MotionHeadPose& p = motion.head_poses[i];
      nlohmann::json rot = nlohmann::json::array();
      for (int r = 0; r < 3; ++r) rot.push_back({p.rotation(r, 0), p.rotation(r, 1), p.rotation(r, 2)});
      fr["head_pose"] = {{"rotation", rot},
                         {"translation", {p.translation.x(), p.translation.y(), p.translation.z()}}};
    }
    if (!motion.fits.empty()) {
      const MotionFrameFit& f = motion.fits[i];
      fr["fit"] = {{"residual_median_mm", f.residual_median_mm},
                   {"residual_p95_mm", f.residual_p95_mm},
                   {"coverage", f.coverage},
                   {"start", f.start},
                   {"flags", f.flags}};
    }
    frames.push_back(std::move(fr));
  }
  j["frames"] = std::move(frames);
  return j.dump();
}

FeatureMotion MotionFromJsonText(const std::string& text, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput("motion is not valid JSON (" + std::string(e.what()) + "), " + where);
  }
  try {
    if (!j.is_object() || j.value("format", "") != "facerig.motion")
      throw InvalidInput("not a facerig.motion file (format), " + where +
                         "; give a file written by facerig");
    if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
      throw InvalidInput("unsupported facerig.motion version, " + where +
                         "; this build reads version 1");
    if (j.value("units", "") != "mm")
      throw InvalidInput("facerig.motion units must be \"mm\", " + where);
    if (!j.contains("features") || !j["features"].is_number_integer() || j["features"] < 1)
      throw InvalidInput("facerig.motion needs \"features\" >= 1, " + where);
    const int nf = JsonInt(j["features"]);
    FeatureMotion m;
    if (j.contains("ids")) m.ids = JsonIntVector(j["ids"]);
    if (!j.contains("frames") || !j["frames"].is_array() || j["frames"].empty())
      throw InvalidInput("facerig.motion has no \"frames\", " + where);
    for (const auto& fr : j["frames"]) {
      if (!fr.contains("name") || !fr["name"].is_string())
        throw InvalidInput("facerig.motion frame without \"name\", " + where);
      const auto& pos = fr.at("positions");
      if (!pos.is_array() || static_cast<int>(pos.size()) != nf)
        throw InvalidInput("facerig.motion frame \"" + fr["name"].get<std::string>() + "\" has " +
                           std::to_string(pos.is_array() ? pos.size() : 0) +
                           " positions, expected " + std::to_string(nf) + ", " + where);
      RowMatrixX3d P(nf, 3);
      for (int r = 0; r < nf; ++r) {
        if (!pos[r].is_array() || pos[r].size() != 3)
          throw InvalidInput("facerig.motion position is not [x,y,z], " + where);
        for (int c = 0; c < 3; ++c) {
          if (!pos[r][c].is_number())
            throw InvalidInput("facerig.motion position is not a number, " + where);
          P(r, c) = pos[r][c].get<double>();
        }
      }
      m.frame_names.push_back(fr["name"].get<std::string>());
      m.frames.push_back(std::move(P));
      if (fr.contains("head_pose")) m.head_poses.push_back(ReadHeadPose(fr["head_pose"], where));
      if (fr.contains("fit")) m.fits.push_back(ReadFrameFit(fr["fit"], where));
    }
    ValidateMotion(m, where);
    return m;
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput("malformed facerig.motion (" + std::string(e.what()) + "), " + where);
  }
}

void WriteMotion(const std::string& path, const FeatureMotion& motion) {
  WriteTextFileAtomically(path, MotionToJsonText(motion));
}

FeatureMotion ReadMotion(const std::string& path) {
  return MotionFromJsonText(ReadFileToString(path, kMaxMotionFileBytes), path);
}

}  // namespace facerig
