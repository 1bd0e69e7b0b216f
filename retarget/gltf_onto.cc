// WriteAnimationOnto (retarget/gltf_onto.h): the frames as morph targets of the face mesh.
#include "retarget/gltf_onto.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/gltf_io.h"
#include "core/safe_path.h"
#include "retarget/gltf_edit.h"

namespace facerig {
namespace fs = std::filesystem;
using nlohmann::json;

bool GltfOntoOptions::Check() const {
  return fps > 0 && std::isfinite(fps) && !name.empty() && epsilon_mm >= 0 &&
         std::isfinite(epsilon_mm) && max_influences >= 1 && max_influences <= 8;
}

namespace {
using namespace gltf_edit;

[[noreturn]] void Fail(const std::string& what, const std::string& where, const std::string& todo) {
  throw InvalidInput(what + ", " + where + "; " + todo);
}

// One frame's morph target of one primitive: sparse POSITION deltas (local frame).
int TargetAccessor(Appender& app, const Eigen::Matrix3d& to_local, const RowMatrixX3d& delta_mm,
                   const GltfFaceMesh& face, const GltfPrimitiveRange& r, double eps, int* moved) {
  std::vector<uint32_t> idx;
  std::vector<float> val;
  for (int i = 0; i < r.num_vertices; ++i) {
    const Eigen::Vector3d d = delta_mm.row(face.VertexRow(r.first_vertex + i)).transpose();
    if (!(d.norm() > eps)) continue;
    const Eigen::Vector3d l = to_local * d;
    idx.push_back(static_cast<uint32_t>(i));
    for (int c = 0; c < 3; ++c) val.push_back(static_cast<float>(l(c)));
  }
  *moved += static_cast<int>(idx.size());
  std::vector<double> lo(3, 0.0), hi(3, 0.0);
  if (static_cast<int>(idx.size()) == r.num_vertices) {
    lo.assign(3, std::numeric_limits<double>::infinity());
    hi.assign(3, -std::numeric_limits<double>::infinity());
  }
  for (size_t k = 0; k < val.size(); ++k) {
    lo[k % 3] = std::min<double>(lo[k % 3], val[k]);
    hi[k % 3] = std::max<double>(hi[k % 3], val[k]);
  }
  json a = {{"componentType", 5126}, {"count", r.num_vertices}, {"type", "VEC3"},
            {"min", lo},             {"max", hi}};
  if (!idx.empty()) {
    a["sparse"] = {{"count", idx.size()},
                   {"indices", {{"bufferView", app.View(idx.data(), idx.size() * 4)},
                                {"componentType", 5125}}},
                   {"values", {{"bufferView", app.View(val.data(), val.size() * 4)}}}};
  }
  return app.Accessor(std::move(a));
}

// Morph targets for every frame on every primitive, extended weights and target names.
int AddTargets(Appender& app, json& mesh, const GltfScene& s, const RowMatrixX3d& rest,
               const std::vector<RowMatrixX3d>& frames, const std::vector<std::string>& names,
               double eps) {
  const Eigen::Matrix3d to_local = s.face.world.topLeftCorner<3, 3>().inverse() / s.face.mm_per_unit;
  json& prims = mesh["primitives"];
  int most_moved = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    const RowMatrixX3d delta = frames[k] - rest;
    std::vector<int> acc(s.face.primitives.size(), -1);
    int moved = 0;
    for (size_t p = 0; p < s.face.primitives.size(); ++p) {
      const GltfPrimitiveRange& r = s.face.primitives[p];
      if (r.shared)  // same POSITION accessor as an earlier primitive: the same target
        for (size_t q = 0; q < p; ++q)
          if (!s.face.primitives[q].shared && s.face.primitives[q].first_vertex == r.first_vertex)
            acc[p] = acc[q];
      if (acc[p] < 0) acc[p] = TargetAccessor(app, to_local, delta, s.face, r, eps, &moved);
      json& prim = prims[r.primitive];
      if (!prim.contains("targets")) prim["targets"] = json::array();
      prim["targets"].push_back({{"POSITION", acc[p]}});
    }
    most_moved = std::max(most_moved, moved);
  }
  std::vector<double> weights(s.face.existing_targets, 0.0);
  if (mesh.contains("weights") && mesh["weights"].is_array())
    for (size_t i = 0; i < weights.size() && i < mesh["weights"].size(); ++i)
      weights[i] = mesh["weights"][i].is_number() ? mesh["weights"][i].get<double>() : 0.0;
  json all = weights;
  for (size_t k = 0; k < frames.size(); ++k) all.push_back(0.0);
  mesh["weights"] = all;
  if (mesh.contains("extras") && mesh["extras"].is_object() && mesh["extras"].contains("targetNames") &&
      mesh["extras"]["targetNames"].is_array()) {
    for (const auto& n : names) mesh["extras"]["targetNames"].push_back(n);
  } else if (s.face.existing_targets == 0 && (!mesh.contains("extras") || mesh["extras"].is_object())) {
    mesh["extras"]["targetNames"] = names;
  }
  return most_moved;
}

// Existing animations of the face mesh's morph weights: each sampler's output gets a new
// accessor with zeros for the added targets (the old accessor stays, unused).
void ExtendWeightAnimations(Appender& app, json& j, const GltfScene& s, const std::string& path,
                            const ReadMeshOptions& read, int total) {
  if (!j.contains("animations")) return;
  const int old_t = s.face.existing_targets;
  for (auto& a : j["animations"]) {
    std::vector<int> done;
    for (const auto& ch : a.value("channels", json::array())) {
      const json t = ch.value("target", json::object());
      const int node = t.value("node", -1), sampler = ch.value("sampler", -1);
      if (t.value("path", "") != "weights" || node < 0 || node >= static_cast<int>(j["nodes"].size()) ||
          j["nodes"][node].value("mesh", -1) != s.face.mesh || sampler < 0 ||
          sampler >= static_cast<int>(a["samplers"].size()) ||
          std::find(done.begin(), done.end(), sampler) != done.end())
        continue;
      done.push_back(sampler);
      json& smp = a["samplers"][sampler];
      const std::vector<double> old = ReadGltfScalars(path, read, smp.value("output", -1));
      if (old_t == 0 || old.size() % old_t)
        Fail("animation '" + PrintableName(a.value("name", "")) +
                 "' has a weights output that does not match the face mesh's targets", path,
             "fix or remove that animation");
      std::vector<float> grown;
      for (size_t g = 0; g < old.size() / old_t; ++g)
        for (int i = 0; i < total; ++i)
          grown.push_back(i < old_t ? static_cast<float>(old[g * old_t + i]) : 0.0f);
      smp["output"] = app.Floats(grown, "SCALAR", 1);
    }
  }
}

}  // namespace

GltfOntoStats WriteAnimationOnto(const std::string& character, const ReadMeshOptions& read,
                                 const std::string& out, const RowMatrixX3d& rest,
                                 const std::vector<RowMatrixX3d>& frames,
                                 const std::vector<std::string>& frame_names,
                                 const std::vector<MotionHeadPose>& head_poses,
                                 const GltfOntoOptions& options) {
  if (!options.Check())
    throw InvalidInput("invalid glTF write-back options (fps > 0, a name, epsilon >= 0, 1..8 influences)");
  const GltfScene s = ReadGltfScene(character, read);
  CheckOntoInputs(s, rest, frames, static_cast<int>(rest.rows()), frame_names, head_poses, character);
  Container c = ParseContainer(character, read.max_bytes);
  CheckOutputPlace(c, character, out);
  json& j = c.j;
  Appender app(&c);
  GltfOntoStats stats;
  stats.frames = stats.new_targets = static_cast<int>(frames.size());
  stats.primitives = static_cast<int>(s.face.primitives.size());
  stats.face_node = s.face.node_name;
  stats.moved_vertices = AddTargets(app, j["meshes"][s.face.mesh], s, rest, frames, frame_names,
                                    options.epsilon_mm);

  const int total = s.face.existing_targets + static_cast<int>(frames.size());
  ExtendWeightAnimations(app, j, s, character, read, total);
  const std::vector<double> defaults = j["meshes"][s.face.mesh]["weights"].get<std::vector<double>>();
  std::vector<float> t, w;
  for (size_t k = 0; k < frames.size(); ++k) {
    t.push_back(static_cast<float>(k / options.fps));
    for (int i = 0; i < total; ++i)
      w.push_back(i < s.face.existing_targets ? static_cast<float>(defaults[i])
                                              : (i - s.face.existing_targets == static_cast<int>(k)));
  }
  const int times = app.Floats(t, "SCALAR", 1);
  json samplers = json::array(), channels = json::array();
  samplers.push_back({{"input", times}, {"output", app.Floats(w, "SCALAR", 1)}, {"interpolation", "LINEAR"}});
  channels.push_back({{"sampler", 0}, {"target", {{"node", s.face.node}, {"path", "weights"}}}});
  if (options.head_pose && !head_poses.empty()) {
    const int h = HeadNode(s, options.head_joint, character);
    AddHeadPose(app, j["nodes"][h], s, h, HeadPivot(s, h), head_poses, times, &samplers, &channels);
    stats.head_node = s.node_names[h];
  }
  if (!j.contains("animations")) j["animations"] = json::array();
  j["animations"].push_back({{"name", options.name}, {"samplers", samplers}, {"channels", channels}});
  app.Finish();
  WriteContainer(out, c);
  std::error_code ec;
  stats.bytes = static_cast<long long>(fs::file_size(out, ec));
  return stats;
}

}  // namespace facerig
