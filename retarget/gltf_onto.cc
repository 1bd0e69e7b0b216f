// WriteAnimationOnto (retarget/gltf_onto.h): the character's glTF JSON is edited as JSON and its
// binary chunk extended, so nothing the file holds is re-encoded.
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

namespace tinygltf {  // defined with the tinygltf implementation (core/gltf_io.cc)
std::string base64_encode(unsigned char const* bytes, unsigned int len);
}

namespace facerig {
namespace fs = std::filesystem;
using nlohmann::json;

bool GltfOntoOptions::Check() const {
  return fps > 0 && std::isfinite(fps) && !name.empty() && epsilon_mm >= 0 &&
         std::isfinite(epsilon_mm);
}

namespace {

constexpr uint32_t kGlbMagic = 0x46546C67, kChunkJson = 0x4E4F534A, kChunkBin = 0x004E4942;

[[noreturn]] void Fail(const std::string& what, const std::string& where, const std::string& todo) {
  throw InvalidInput(what + ", " + where + "; " + todo);
}

// The file as JSON plus its GLB chunks (bin: the BIN chunk's bytes; rest: any later chunks).
struct Container {
  json j;
  bool glb = false, has_bin = false;
  std::string bin, rest;
};

uint32_t U32(const std::string& s, size_t at) {
  uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

Container ParseContainer(const std::string& path, long long max_bytes) {
  const std::string data = ReadFileToString(path, max_bytes);
  Container c;
  std::string text = data;
  if (data.size() >= 12 && U32(data, 0) == kGlbMagic) {
    c.glb = true;
    const size_t length = std::min<size_t>(U32(data, 8), data.size());
    size_t at = 12;
    bool first = true;
    while (at + 8 <= length) {
      const size_t n = U32(data, at), type = U32(data, at + 4);
      if (n > length - at - 8) Fail("a GLB chunk runs past the file's end", path, "re-export the file");
      if (first && type != kChunkJson) Fail("the GLB does not start with a JSON chunk", path, "re-export the file");
      if (first) {
        text = data.substr(at + 8, n);
      } else if (type == kChunkBin && !c.has_bin) {
        c.has_bin = true;
        c.bin = data.substr(at + 8, n);
      } else {
        c.rest += data.substr(at, 8 + n);
      }
      first = false;
      at += 8 + n;
    }
  }
  c.j = json::parse(text, nullptr, false);
  if (!c.j.is_object()) Fail("the glTF JSON does not parse", path, "re-export the file");
  return c;
}

// Appends binary data to one buffer and makes bufferViews and accessors for it.
class Appender {
 public:
  explicit Appender(Container* c) : j_(c->j) {
    if (!j_.contains("buffers")) j_["buffers"] = json::array();
    if (!j_.contains("bufferViews")) j_["bufferViews"] = json::array();
    if (!j_.contains("accessors")) j_["accessors"] = json::array();
    auto& buffers = j_["buffers"];
    if (c->glb && (buffers.empty() || !buffers[0].contains("uri"))) {
      if (buffers.empty()) buffers.push_back({{"byteLength", 0}});
      buffer_ = 0;
      data_ = &c->bin;
      embedded_ = false;
    } else {
      buffers.push_back({{"byteLength", 0}});
      buffer_ = static_cast<int>(buffers.size()) - 1;
      data_ = &own_;
      embedded_ = true;
    }
  }

  int View(const void* bytes, size_t n) {
    while (data_->size() % 4) data_->push_back('\0');
    json v = {{"buffer", buffer_}, {"byteOffset", data_->size()}, {"byteLength", n}};
    data_->append(static_cast<const char*>(bytes), n);
    j_["bufferViews"].push_back(v);
    return static_cast<int>(j_["bufferViews"].size()) - 1;
  }

  int Accessor(json a) {
    j_["accessors"].push_back(std::move(a));
    return static_cast<int>(j_["accessors"].size()) - 1;
  }

  // A dense float accessor with min/max.
  int Floats(const std::vector<float>& v, const char* type, int comps) {
    std::vector<double> lo(comps, std::numeric_limits<double>::infinity()), hi(comps, -lo[0]);
    for (size_t i = 0; i < v.size(); ++i) {
      lo[i % comps] = std::min<double>(lo[i % comps], v[i]);
      hi[i % comps] = std::max<double>(hi[i % comps], v[i]);
    }
    return Accessor({{"bufferView", View(v.data(), v.size() * 4)},
                     {"componentType", 5126},
                     {"count", v.size() / comps},
                     {"type", type},
                     {"min", lo},
                     {"max", hi}});
  }

  void Finish() {
    while (data_->size() % 4) data_->push_back('\0');
    auto& b = j_["buffers"][buffer_];
    b["byteLength"] = data_->size();
    if (embedded_) {
      b["uri"] = "data:application/octet-stream;base64," +
                 tinygltf::base64_encode(reinterpret_cast<const unsigned char*>(own_.data()),
                                         static_cast<unsigned int>(own_.size()));
    }
  }

 private:
  json& j_;
  int buffer_ = 0;
  std::string* data_ = nullptr;
  std::string own_;
  bool embedded_ = false;
};

// One frame's morph target of one primitive: sparse POSITION deltas (local frame).
int TargetAccessor(Appender& app, const Eigen::Matrix3d& to_local, const RowMatrixX3d& delta_mm,
                   const GltfPrimitiveRange& r, double eps, int* moved) {
  std::vector<uint32_t> idx;
  std::vector<float> val;
  for (int i = 0; i < r.num_vertices; ++i) {
    const Eigen::Vector3d d = delta_mm.row(r.first_vertex + i).transpose();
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

// The node that takes the head pose.
int HeadNode(const GltfScene& s, const std::string& named, const std::string& path) {
  const int n = static_cast<int>(s.node_names.size());
  if (!named.empty()) {
    for (int i = 0; i < n; ++i)
      if (s.node_names[i] == named) return i;
    Fail("no node is named '" + PrintableName(named) + "'", path,
         "--head-joint names a node of the character");
  }
  int best = -1, best_depth = 1 << 30;
  for (int j : s.skin_joints) {
    std::string lower = s.node_names[j];
    std::transform(lower.begin(), lower.end(), lower.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (lower.find("head") == std::string::npos || lower.find("end") != std::string::npos ||
        lower.find("top") != std::string::npos)
      continue;
    int depth = 0;
    for (int p = s.node_parent[j]; p >= 0 && depth <= n; p = s.node_parent[p]) ++depth;
    if (depth < best_depth) best = j, best_depth = depth;
  }
  return best >= 0 ? best : s.face.node;
}

// Rotation and translation channels: the head pose relative to frame 0, about `pivot`.
void AddHeadPose(Appender& app, json& node, const GltfScene& s, int h, const Eigen::Vector3d& pivot,
                 const std::vector<MotionHeadPose>& poses, int times, json* samplers,
                 json* channels) {
  const Eigen::Matrix4d parent =
      s.node_parent[h] >= 0 ? s.node_world[s.node_parent[h]] : Eigen::Matrix4d::Identity();
  const Eigen::Matrix4d W = s.node_world[h];
  const Eigen::Matrix4d parent_inv = parent.inverse();
  const double mm = s.face.mm_per_unit;
  std::vector<float> trans, rot;
  Eigen::Matrix3d R, S;
  for (const auto& p : poses) {
    const Eigen::Matrix3d Rr = poses[0].rotation.transpose() * p.rotation;
    const Eigen::Vector3d tr = poses[0].rotation.transpose() * (p.translation - poses[0].translation) / mm;
    Eigen::Matrix4d D = Eigen::Matrix4d::Identity();
    D.topLeftCorner<3, 3>() = Rr;
    D.topRightCorner<3, 1>() = pivot + tr - Rr * pivot;
    const Eigen::Affine3d L(parent_inv * D * W);
    L.computeRotationScaling(&R, &S);
    const Eigen::Quaterniond q(R);
    for (int c = 0; c < 3; ++c) trans.push_back(static_cast<float>(L.translation()(c)));
    for (double v : {q.x(), q.y(), q.z(), q.w()}) rot.push_back(static_cast<float>(v));
  }
  if (node.contains("matrix")) {  // an animated node must use TRS
    const Eigen::Affine3d L(parent_inv * W);
    L.computeRotationScaling(&R, &S);
    const Eigen::Quaterniond q(R);
    node.erase("matrix");
    node["translation"] = {L.translation()(0), L.translation()(1), L.translation()(2)};
    node["rotation"] = {q.x(), q.y(), q.z(), q.w()};
    node["scale"] = {S(0, 0), S(1, 1), S(2, 2)};
  }
  const int t_out = app.Floats(trans, "VEC3", 3), r_out = app.Floats(rot, "VEC4", 4);
  for (auto [out, path] : {std::pair<int, const char*>{t_out, "translation"}, {r_out, "rotation"}}) {
    samplers->push_back({{"input", times}, {"output", out}, {"interpolation", "LINEAR"}});
    channels->push_back({{"sampler", samplers->size() - 1}, {"target", {{"node", h}, {"path", path}}}});
  }
}

void CheckInputs(const GltfScene& s, const RowMatrixX3d& rest, const std::vector<RowMatrixX3d>& frames,
                 const std::vector<std::string>& names, const std::vector<MotionHeadPose>& poses,
                 const std::string& path) {
  const auto todo = "fit the target rig on this character's face mesh (facerig fit --in " + path + ")";
  if (rest.rows() != s.mesh.V.rows())
    Fail("the target rig has " + std::to_string(rest.rows()) + " vertices, the face mesh '" +
             PrintableName(s.face.mesh_name) + "' " + std::to_string(s.mesh.V.rows()), path, todo);
  const double extent = (s.mesh.V.colwise().maxCoeff() - s.mesh.V.colwise().minCoeff()).norm();
  if (!((rest - s.mesh.V).rowwise().norm().maxCoeff() <= 1e-4 * extent + 1e-6))
    Fail("the target rig's rest mesh is not the face mesh '" + PrintableName(s.face.mesh_name) + "'",
         path, todo);
  if (frames.empty() || frames.size() != names.size())
    throw InvalidInput("no frames to write onto " + path);
  for (const auto& f : frames)
    if (f.rows() != rest.rows()) throw InvalidInput("a frame's vertex count differs from the rig's");
  if (!poses.empty() && poses.size() != frames.size())
    throw InvalidInput("head poses and frames differ in number");
  if (std::abs(s.face.world.topLeftCorner<3, 3>().determinant()) < 1e-12)
    Fail("the face mesh's node transform is singular", path, "fix the node's scale");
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
      if (acc[p] < 0) acc[p] = TargetAccessor(app, to_local, delta, r, eps, &moved);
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

void WriteContainer(const std::string& out, const Container& c) {
  const std::string text = c.j.dump();
  WriteFileAtomically(out, [&](std::ostream& os) {
    if (!c.glb) {
      os << text << "\n";
      return;
    }
    std::string js = text;
    while (js.size() % 4) js.push_back(' ');
    std::string bin = c.bin;
    while (bin.size() % 4) bin.push_back('\0');
    const bool with_bin = c.has_bin || !bin.empty();
    const uint32_t total = static_cast<uint32_t>(12 + 8 + js.size() + (with_bin ? 8 + bin.size() : 0) +
                                                 c.rest.size());
    auto put = [&](uint32_t v) { os.write(reinterpret_cast<const char*>(&v), 4); };
    put(kGlbMagic);
    put(2);
    put(total);
    put(static_cast<uint32_t>(js.size()));
    put(kChunkJson);
    os << js;
    if (with_bin) {
      put(static_cast<uint32_t>(bin.size()));
      put(kChunkBin);
      os << bin;
    }
    os << c.rest;
  });
}

// A .gltf's relative file references resolve against the output's folder: it must be the same.
void CheckOutputPlace(const Container& c, const std::string& character, const std::string& out) {
  std::string ext = fs::path(out).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if ((ext == ".glb") != c.glb || (ext != ".glb" && ext != ".gltf"))
    throw InvalidInput("--out " + out + " must be a " + (c.glb ? ".glb" : ".gltf") +
                       " like the character " + character + "; name it so");
  bool external = false;
  for (const char* key : {"buffers", "images"})
    if (c.j.contains(key))
      for (const auto& b : c.j[key])
        if (b.contains("uri") && b["uri"].is_string() && b["uri"].get<std::string>().rfind("data:", 0) != 0)
          external = true;
  const auto dir = [](const std::string& p) {
    return fs::weakly_canonical(fs::absolute(p)).parent_path();
  };
  if (external && dir(character) != dir(out))
    throw InvalidInput("the character " + character + " refers to files beside it, --out " + out +
                       "; write the output into the character's folder");
}

}  // namespace

GltfOntoStats WriteAnimationOnto(const std::string& character, const ReadMeshOptions& read,
                                 const std::string& out, const RowMatrixX3d& rest,
                                 const std::vector<RowMatrixX3d>& frames,
                                 const std::vector<std::string>& frame_names,
                                 const std::vector<MotionHeadPose>& head_poses,
                                 const GltfOntoOptions& options) {
  if (!options.Check())
    throw InvalidInput("invalid glTF write-back options (fps > 0, a name, epsilon >= 0)");
  const GltfScene s = ReadGltfScene(character, read);
  CheckInputs(s, rest, frames, frame_names, head_poses, character);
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
    Eigen::Vector3d pivot = s.node_world[h].topRightCorner<3, 1>();
    if (h == s.face.node)
      pivot = 0.5 * (s.mesh.V.colwise().minCoeff() + s.mesh.V.colwise().maxCoeff()).transpose() /
              s.face.mm_per_unit;
    AddHeadPose(app, j["nodes"][h], s, h, pivot, head_poses, times, &samplers, &channels);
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
