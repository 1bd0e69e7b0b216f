// WriteSkinOnto (retarget/gltf_onto.h): the features as joints of the face mesh's skin.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "core/errors.h"
#include "core/gltf_io.h"
#include "core/safe_path.h"
#include "retarget/gltf_edit.h"
#include "retarget/gltf_onto.h"

namespace facerig {
namespace {
using namespace gltf_edit;
using nlohmann::json;
using Mat4 = Eigen::Matrix4d;
using Mat4s = std::vector<Mat4, Eigen::aligned_allocator<Mat4>>;
using Influences = std::vector<std::pair<int, double>>;  // (joint slot in the skin, weight)

[[noreturn]] void Fail(const std::string& what, const std::string& where, const std::string& todo) {
  throw InvalidInput(what + ", " + where + "; " + todo);
}

Mat4 Translation(const Eigen::Vector3d& t) {
  Mat4 M = Mat4::Identity();
  M.topRightCorner<3, 1>() = t;
  return M;
}

// The face mesh's skin as the file has it (unskinned: skin -1, no joints).
struct FaceSkin {
  int skin = -1;
  std::vector<int> joints;  // nodes, skin order
  Mat4s ibm;                // per joint
  std::vector<Influences> influences;  // per joined (unwelded) face vertex
};

int IntAt(const json& v, const char* what, const std::string& path) {
  if (!v.is_number_integer()) Fail(std::string(what) + " is not an index", path, "re-export the file");
  return v.get<int>();
}

FaceSkin ReadFaceSkin(const Container& c, const GltfScene& s, const std::string& path,
                      const ReadMeshOptions& read) {
  FaceSkin fs;
  fs.influences.resize(s.face.joined_vertices);
  const json& node = c.j["nodes"][s.face.node];
  if (!node.contains("skin")) return fs;
  fs.skin = IntAt(node["skin"], "the face node's skin", path);
  if (!c.j.contains("skins") || fs.skin < 0 || fs.skin >= static_cast<int>(c.j["skins"].size()))
    Fail("the face node refers to a missing skin", path, "re-export the file");
  const json& skin = c.j["skins"][fs.skin];
  for (const json& v : skin.value("joints", json::array())) {
    const int n = IntAt(v, "a skin joint", path);
    if (n < 0 || n >= static_cast<int>(s.node_names.size()))
      Fail("a skin joint refers to a missing node", path, "re-export the file");
    fs.joints.push_back(n);
  }
  if (fs.joints.empty()) Fail("the face mesh's skin has no joints", path, "re-export the file");
  std::vector<std::pair<int, int>> want;
  if (skin.contains("inverseBindMatrices"))
    want.push_back({IntAt(skin["inverseBindMatrices"], "inverseBindMatrices", path), 16});
  std::vector<const GltfPrimitiveRange*> sets;  // one per JOINTS_n/WEIGHTS_n pair
  const json& prims = c.j["meshes"][s.face.mesh]["primitives"];
  for (const GltfPrimitiveRange& r : s.face.primitives) {
    if (r.shared) continue;  // the same vertex rows as an earlier primitive
    const json& at = prims[r.primitive]["attributes"];
    for (int n = 0;; ++n) {
      const std::string jn = "JOINTS_" + std::to_string(n), wn = "WEIGHTS_" + std::to_string(n);
      if (!at.contains(jn) || !at.contains(wn)) break;
      want.push_back({IntAt(at[jn], "JOINTS", path), 4});
      want.push_back({IntAt(at[wn], "WEIGHTS", path), 4});
      sets.push_back(&r);
    }
  }
  const std::vector<std::vector<double>> data = ReadGltfAccessors(path, read, want);
  size_t at = 0;
  fs.ibm.assign(fs.joints.size(), Mat4::Identity());
  if (skin.contains("inverseBindMatrices")) {
    if (data[0].size() != 16 * fs.joints.size())
      Fail("the skin's inverseBindMatrices do not match its joints", path, "re-export the file");
    for (size_t k = 0; k < fs.joints.size(); ++k)
      for (int e = 0; e < 16; ++e) fs.ibm[k](e % 4, e / 4) = data[0][16 * k + e];  // column-major
    at = 1;
  }
  for (const GltfPrimitiveRange* r : sets) {
    const std::vector<double>& J = data[at++];
    const std::vector<double>& W = data[at++];
    if (J.size() != 4u * r->num_vertices || W.size() != J.size())
      Fail("JOINTS/WEIGHTS of primitive " + std::to_string(r->primitive) + " do not match its vertices",
           path, "re-export the file");
    for (int i = 0; i < r->num_vertices; ++i)
      for (int k = 0; k < 4; ++k) {
        const double w = W[4 * i + k];
        if (!(w > 0)) continue;
        const int slot = static_cast<int>(J[4 * i + k]);
        if (slot < 0 || slot >= static_cast<int>(fs.joints.size()))
          Fail("a JOINTS value is outside the skin's joints", path, "re-export the file");
        fs.influences[r->first_vertex + i].push_back({slot, w});
      }
  }
  return fs;
}

// The joint the features hang from: the head joint when it is one of the skin's, else the
// joint carrying the most weight over the face.
int HostSlot(const FaceSkin& fs, int head) {
  for (size_t k = 0; k < fs.joints.size(); ++k)
    if (fs.joints[k] == head) return static_cast<int>(k);
  std::vector<double> sum(fs.joints.size(), 0.0);
  for (const Influences& in : fs.influences)
    for (const auto& [slot, w] : in) sum[slot] += w;
  return static_cast<int>(std::max_element(sum.begin(), sum.end()) - sum.begin());
}

// A vertex's new influences: the host's share split over the rig row's non-negative weights
// (features at slots first_feature + k), the rest kept; the largest `keep`, renormalised.
Influences Blend(const Influences& old, bool skinned, int host, int first_feature,
                 const WeightMatrix& W, int v, int keep, GltfOntoStats* st) {
  Influences out;
  double share = skinned ? 0.0 : 1.0;
  for (const auto& [slot, w] : old) {
    if (slot == host)
      share += w;
    else
      out.push_back({slot, w});
  }
  if (skinned && old.empty()) share = 1.0;
  double pos = 0.0;
  for (WeightMatrix::InnerIterator it(W, v); it; ++it) {
    if (it.value() < 0) ++st->negative_weights;
    if (it.value() > 0) pos += it.value();
  }
  if (share > 0) {
    const double scale = pos > 1.0 ? share / pos : share;
    for (WeightMatrix::InnerIterator it(W, v); it; ++it)
      if (it.value() > 0) out.push_back({first_feature + static_cast<int>(it.col()), scale * it.value()});
    if (pos < 1.0) out.push_back({host, share * (1.0 - pos)});
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return a.second > b.second || (a.second == b.second && a.first < b.first);
  });
  while (!out.empty() && !(out.back().second > 1e-9)) out.pop_back();
  if (static_cast<int>(out.size()) > keep) ++st->truncated_vertices, out.resize(keep);
  double sum = 0.0;
  for (const auto& p : out) sum += p.second;
  for (auto& p : out) p.second /= sum;
  return out;
}

// JOINTS_0/1 and WEIGHTS_0/1 of every primitive of the face mesh from the new influences.
void WriteWeights(Appender& app, json& prims, const GltfScene& s, const std::vector<Influences>& in,
                  int keep) {
  const int sets = keep > 4 ? 2 : 1;
  std::vector<std::vector<int>> made(s.face.primitives.size());
  for (size_t p = 0; p < s.face.primitives.size(); ++p) {
    const GltfPrimitiveRange& r = s.face.primitives[p];
    for (size_t q = 0; q < p && r.shared; ++q)
      if (!s.face.primitives[q].shared && s.face.primitives[q].first_vertex == r.first_vertex)
        made[p] = made[q];
    if (made[p].empty())
      for (int set = 0; set < sets; ++set) {
        std::vector<uint16_t> joints;
        std::vector<float> weights;
        for (int i = 0; i < r.num_vertices; ++i)
          for (int k = 4 * set; k < 4 * set + 4; ++k) {
            const Influences& v = in[r.first_vertex + i];
            const bool has = k < static_cast<int>(v.size());
            joints.push_back(has ? static_cast<uint16_t>(v[k].first) : 0);
            weights.push_back(has ? static_cast<float>(v[k].second) : 0.0f);
          }
        made[p].push_back(app.UShorts(joints, "VEC4", 4));
        made[p].push_back(app.PlainFloats(weights, "VEC4", 4));
      }
    json& at = prims[r.primitive]["attributes"];
    for (int n = 0; n < 16; ++n) at.erase("JOINTS_" + std::to_string(n)), at.erase("WEIGHTS_" + std::to_string(n));
    for (int set = 0; set < sets; ++set) {
      at["JOINTS_" + std::to_string(set)] = made[p][2 * set];
      at["WEIGHTS_" + std::to_string(set)] = made[p][2 * set + 1];
    }
  }
}

// Adds `node` under `parent` (its children list), returning its index.
int AddChild(json& j, int parent, json node) {
  j["nodes"].push_back(std::move(node));
  const int n = static_cast<int>(j["nodes"].size()) - 1;
  json& p = j["nodes"][parent];
  if (!p.contains("children")) p["children"] = json::array();
  p["children"].push_back(n);
  return n;
}

}  // namespace

GltfOntoStats WriteSkinOnto(const std::string& character, const ReadMeshOptions& read,
                            const std::string& out, const Rig& rig,
                            const std::vector<RowMatrixX3d>& disp,
                            const std::vector<std::string>& frame_names,
                            const std::vector<MotionHeadPose>& head_poses,
                            const GltfOntoOptions& options) {
  if (!options.Check())
    throw InvalidInput("invalid glTF write-back options (fps > 0, a name, epsilon >= 0, 1..8 influences)");
  rig.Validate("the target rig");
  const GltfScene s = ReadGltfScene(character, read);
  CheckOntoInputs(s, rig.rest.V, disp, rig.num_features(), frame_names, head_poses, character);
  Container c = ParseContainer(character, read.max_bytes);
  CheckOutputPlace(c, character, out);
  const FaceSkin fs = ReadFaceSkin(c, s, character, read);
  const int head = HeadNode(s, options.head_joint, character);
  json& j = c.j;
  Appender app(&c);
  GltfOntoStats st;
  st.frames = static_cast<int>(disp.size());
  st.primitives = static_cast<int>(s.face.primitives.size());
  st.face_node = s.face.node_name;

  // The host joint and its inverse bind matrix; joints, slots and matrices of the new skin.
  const bool skinned = fs.skin >= 0;
  std::vector<int> joints = fs.joints;
  Mat4s ibm = fs.ibm;
  int host_slot = 0, host = -1;
  if (skinned) {
    host_slot = HostSlot(fs, head);
    host = fs.joints[host_slot];
  } else {
    host = AddChild(j, s.face.node, {{"name", "facerig_face"}});
    joints.push_back(host);
    ibm.push_back(Mat4::Identity());
    ++st.joints_added;
  }
  st.host_node = j["nodes"][host].value("name", "");
  const Mat4 ibm_host = ibm[host_slot];
  const Mat4 world_inv = s.face.world.inverse();
  const Eigen::Matrix3d to_joint =
      ibm_host.topLeftCorner<3, 3>() * world_inv.topLeftCorner<3, 3>() / s.face.mm_per_unit;
  const int first_feature = static_cast<int>(joints.size());
  const RowMatrixX3d rest = rig.FeatureRestPositions();
  std::vector<Eigen::Vector3d> rest_local(rig.num_features());
  for (int k = 0; k < rig.num_features(); ++k) {
    const Eigen::Vector4d q = world_inv * Eigen::Vector4d(rest(k, 0) / s.face.mm_per_unit,
                                                          rest(k, 1) / s.face.mm_per_unit,
                                                          rest(k, 2) / s.face.mm_per_unit, 1.0);
    rest_local[k] = (ibm_host * q).head<3>();
    const Eigen::Vector3d& r = rest_local[k];
    joints.push_back(AddChild(j, host, {{"name", "feature_" + std::to_string(rig.feature_ids[k])},
                                        {"translation", {r(0), r(1), r(2)}}}));
    ibm.push_back(Translation(-r) * ibm_host);
    ++st.joints_added;
  }
  std::vector<Influences> in(s.face.joined_vertices);
  for (int u = 0; u < s.face.joined_vertices; ++u)
    in[u] = Blend(fs.influences[u], skinned, host_slot, first_feature, rig.weights,
                  s.face.VertexRow(u), options.max_influences, &st);
  WriteWeights(app, j["meshes"][s.face.mesh]["primitives"], s, in, options.max_influences);
  std::vector<float> m;
  for (const Mat4& M : ibm)
    for (int e = 0; e < 16; ++e) m.push_back(static_cast<float>(M(e % 4, e / 4)));
  json skin = {{"name", options.name}, {"joints", joints}, {"inverseBindMatrices", app.PlainFloats(m, "MAT4", 16)}};
  if (skinned && j["skins"][fs.skin].contains("skeleton")) skin["skeleton"] = j["skins"][fs.skin]["skeleton"];
  if (!j.contains("skins")) j["skins"] = json::array();
  j["skins"].push_back(skin);
  j["nodes"][s.face.node]["skin"] = j["skins"].size() - 1;

  // The animation: each feature joint's translation per frame, and the head pose.
  std::vector<float> t;
  for (size_t f = 0; f < disp.size(); ++f) t.push_back(static_cast<float>(f / options.fps));
  const int times = app.Floats(t, "SCALAR", 1);
  json samplers = json::array(), channels = json::array();
  for (int k = 0; k < rig.num_features(); ++k) {
    std::vector<float> tr;
    for (const RowMatrixX3d& d : disp) {
      const Eigen::Vector3d x = rest_local[k] + to_joint * d.row(k).transpose();
      for (int a = 0; a < 3; ++a) tr.push_back(static_cast<float>(x(a)));
    }
    samplers.push_back({{"input", times}, {"output", app.Floats(tr, "VEC3", 3)}, {"interpolation", "LINEAR"}});
    channels.push_back({{"sampler", samplers.size() - 1},
                        {"target", {{"node", joints[first_feature + k]}, {"path", "translation"}}}});
  }
  if (options.head_pose && !head_poses.empty()) {
    AddHeadPose(app, j["nodes"][head], s, head, HeadPivot(s, head), head_poses, times, &samplers, &channels);
    st.head_node = s.node_names[head];
  }
  if (!j.contains("animations")) j["animations"] = json::array();
  j["animations"].push_back({{"name", options.name}, {"samplers", samplers}, {"channels", channels}});
  app.Finish();
  WriteContainer(out, c);
  std::error_code ec;
  st.bytes = static_cast<long long>(std::filesystem::file_size(out, ec));
  return st;
}

}  // namespace facerig
