// The names that choose a stage's variant (capture kind, segmentation method, retarget
// transfer, glTF animation mode), as command lines and pipeline files spell them, parsed to the
// library's enums in one place. Header-only: the pipeline-file parser (and its fuzz target)
// uses it without linking the stages.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "retarget/export_gltf.h"
#include "retarget/transfer_motion.h"
#include "rig/segment.h"

namespace facerig {

/// How an actor is captured (`facerig capture --<kind>`, pipeline file "actor.capture").
enum class CaptureKind { kStructuredLight, kStereo, kMultiview, kColmap, kPoints };

template <class E>
using NameTable = std::vector<std::pair<std::string, E>>;

inline const NameTable<CaptureKind>& CaptureKindNames() {
  static const NameTable<CaptureKind> t = {{"structured_light", CaptureKind::kStructuredLight},
                                           {"stereo", CaptureKind::kStereo},
                                           {"multiview", CaptureKind::kMultiview},
                                           {"colmap", CaptureKind::kColmap},
                                           {"points", CaptureKind::kPoints}};
  return t;
}

inline const NameTable<SegmentMethod>& SegmentMethodNames() {
  static const NameTable<SegmentMethod> t = {{"combined", SegmentMethod::kCombined},
                                             {"geometric", SegmentMethod::kGeometric},
                                             {"topological", SegmentMethod::kTopological}};
  return t;
}

inline const NameTable<TransferMode>& TransferModeNames() {
  static const NameTable<TransferMode> t = {{"local", TransferMode::kLocal},
                                            {"direct", TransferMode::kDirect}};
  return t;
}

inline const NameTable<GltfAnimation>& GltfAnimationNames() {
  static const NameTable<GltfAnimation> t = {{"skin", GltfAnimation::kSkin},
                                             {"morphs", GltfAnimation::kMorphs}};
  return t;
}

/// The names of a table, in its order (for CLI11's IsMember and error messages).
template <class E>
std::vector<std::string> Names(const NameTable<E>& table) {
  std::vector<std::string> names;
  for (const auto& [name, value] : table) names.push_back(name);
  return names;
}

template <class E>
std::string NameOf(const NameTable<E>& table, E value) {
  for (const auto& [name, v] : table)
    if (v == value) return name;
  return "?";
}

/// The value named `name`; InvalidInput naming `where` and the choices otherwise.
template <class E>
E FromName(const NameTable<E>& table, const std::string& name, const std::string& where) {
  std::string list;
  for (const auto& [n, v] : table) {
    if (n == name) return v;
    list += (list.empty() ? "" : ", ") + n;
  }
  throw InvalidInput("unknown value '" + name + "', " + where + "; use one of " + list);
}

}  // namespace facerig
