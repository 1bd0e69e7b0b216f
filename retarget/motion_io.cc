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
    frames.push_back({{"name", motion.frame_names[i]}, {"positions", std::move(pos)}});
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
