// Canonical fiducial landmark names (anthropometry, Farkas), shared by every module so
// that files and code use the same spelling. Left/right are the subject's own: `_l` is on
// the subject's left, which is +x in the head frame (see core/mesh.h).
#pragma once

#include <array>
#include <string_view>

namespace facerig {

inline constexpr std::string_view kPronasale = "pronasale";
inline constexpr std::string_view kNasion = "nasion";
inline constexpr std::string_view kSubnasale = "subnasale";
inline constexpr std::string_view kAlareL = "alare_l";
inline constexpr std::string_view kAlareR = "alare_r";
inline constexpr std::string_view kEndocanthionL = "endocanthion_l";
inline constexpr std::string_view kEndocanthionR = "endocanthion_r";
inline constexpr std::string_view kExocanthionL = "exocanthion_l";
inline constexpr std::string_view kExocanthionR = "exocanthion_r";
inline constexpr std::string_view kCheilionL = "cheilion_l";
inline constexpr std::string_view kCheilionR = "cheilion_r";
inline constexpr std::string_view kLabraleSuperius = "labrale_superius";
inline constexpr std::string_view kLabraleInferius = "labrale_inferius";
inline constexpr std::string_view kStomion = "stomion";
inline constexpr std::string_view kPogonion = "pogonion";

/// The fiducials of docs/pipeline.md, in the order files list them.
inline constexpr std::array<std::string_view, 15> kLandmarkNames = {
    kPronasale,     kNasion,          kSubnasale,       kAlareL,       kAlareR,
    kEndocanthionL, kEndocanthionR,   kExocanthionL,    kExocanthionR, kCheilionL,
    kCheilionR,     kLabraleSuperius, kLabraleInferius, kStomion,      kPogonion};

inline constexpr int kNumLandmarks = static_cast<int>(kLandmarkNames.size());

/// Index of `name` in kLandmarkNames, or -1 if it is not a canonical fiducial.
constexpr int LandmarkIndex(std::string_view name) {
  for (int i = 0; i < kNumLandmarks; ++i) {
    if (kLandmarkNames[i] == name) return i;
  }
  return -1;
}

/// The mirror partner of a landmark (alare_l <-> alare_r, ...); midline landmarks map to
/// themselves; -1 for an unknown name.
constexpr int MirrorLandmarkIndex(std::string_view name) {
  const int i = LandmarkIndex(name);
  if (i < 0) return -1;
  const std::string_view n = kLandmarkNames[i];
  if (n.size() > 2 && n.substr(n.size() - 2) == "_l") {
    for (int j = 0; j < kNumLandmarks; ++j) {
      const std::string_view m = kLandmarkNames[j];
      if (m.size() == n.size() && m.substr(0, m.size() - 2) == n.substr(0, n.size() - 2) &&
          m.substr(m.size() - 2) == "_r")
        return j;
    }
  }
  if (n.size() > 2 && n.substr(n.size() - 2) == "_r") {
    for (int j = 0; j < kNumLandmarks; ++j) {
      const std::string_view m = kLandmarkNames[j];
      if (m.size() == n.size() && m.substr(0, m.size() - 2) == n.substr(0, n.size() - 2) &&
          m.substr(m.size() - 2) == "_l")
        return j;
    }
  }
  return i;
}

}  // namespace facerig
