// Container, Appender and head-pose helpers of the glTF write-back (retarget/gltf_edit.h).
#include "retarget/gltf_edit.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/safe_path.h"

namespace tinygltf {  // defined with the tinygltf implementation (core/gltf_io.cc)
std::string base64_encode(unsigned char const* bytes, unsigned int len);
}

namespace facerig::gltf_edit {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

[[noreturn]] void Fail(const std::string& what, const std::string& where, const std::string& todo) {
  throw InvalidInput(what + ", " + where + "; " + todo);
}

constexpr uint32_t kGlbMagic = 0x46546C67, kChunkJson = 0x4E4F534A, kChunkBin = 0x004E4942;

uint32_t U32(const std::string& s, size_t at) {
  uint32_t v;
  std::memcpy(&v, s.data() + at, 4);
  return v;
}

}  // namespace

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

Appender::Appender(Container* c) : j_(c->j) {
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

int Appender::View(const void* bytes, size_t n) {
  while (data_->size() % 4) data_->push_back('\0');
  json v = {{"buffer", buffer_}, {"byteOffset", data_->size()}, {"byteLength", n}};
  data_->append(static_cast<const char*>(bytes), n);
  j_["bufferViews"].push_back(v);
  return static_cast<int>(j_["bufferViews"].size()) - 1;
}

int Appender::Accessor(json a) {
  j_["accessors"].push_back(std::move(a));
  return static_cast<int>(j_["accessors"].size()) - 1;
}

int Appender::Floats(const std::vector<float>& v, const char* type, int comps) {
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

int Appender::PlainFloats(const std::vector<float>& v, const char* type, int comps) {
  return Accessor({{"bufferView", View(v.data(), v.size() * 4)},
                   {"componentType", 5126},
                   {"count", v.size() / comps},
                   {"type", type}});
}

int Appender::UShorts(const std::vector<uint16_t>& v, const char* type, int comps) {
  return Accessor({{"bufferView", View(v.data(), v.size() * 2)},
                   {"componentType", 5123},
                   {"count", v.size() / comps},
                   {"type", type}});
}

void Appender::Finish() {
  while (data_->size() % 4) data_->push_back('\0');
  auto& b = j_["buffers"][buffer_];
  b["byteLength"] = data_->size();
  if (embedded_) {
    b["uri"] = "data:application/octet-stream;base64," +
               tinygltf::base64_encode(reinterpret_cast<const unsigned char*>(own_.data()),
                                       static_cast<unsigned int>(own_.size()));
  }
}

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

Eigen::Vector3d HeadPivot(const GltfScene& s, int h) {
  if (h != s.face.node) return s.node_world[h].topRightCorner<3, 1>();
  return 0.5 * (s.mesh.V.colwise().minCoeff() + s.mesh.V.colwise().maxCoeff()).transpose() /
         s.face.mm_per_unit;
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

void CheckOntoInputs(const GltfScene& s, const RowMatrixX3d& rest,
                     const std::vector<RowMatrixX3d>& frames, int frame_rows,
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
    if (f.rows() != frame_rows || f.cols() != 3)
      throw InvalidInput("a frame's size differs from the rig's (" + std::to_string(frame_rows) + " rows)");
  if (!poses.empty() && poses.size() != frames.size())
    throw InvalidInput("head poses and frames differ in number");
  if (std::abs(s.face.world.topLeftCorner<3, 3>().determinant()) < 1e-12)
    Fail("the face mesh's node transform is singular", path, "fix the node's scale");
}

}  // namespace facerig::gltf_edit
