// glTF export through tinygltf (its implementation is compiled in core/gltf_io.cc). Images are
// PNG bytes encoded with OpenCV.
#include "retarget/export_gltf.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <utility>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/safe_path.h"

namespace facerig {

bool GltfExportOptions::Check() const {
  return fps > 0 && std::isfinite(fps) && scale > 0 && std::isfinite(scale) &&
         max_influences >= 1 && max_influences <= 8 && sparse_epsilon >= 0 && !name.empty();
}

namespace {

constexpr int kArrayBuffer = TINYGLTF_TARGET_ARRAY_BUFFER;
constexpr int kElementArrayBuffer = TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER;

class Builder {
 public:
  Builder() {
    model_.asset.version = "2.0";
    model_.asset.generator = std::string("facerig ") + FACERIG_VERSION;
    model_.buffers.emplace_back();
  }
  tinygltf::Model& model() { return model_; }

  int AddView(const void* data, size_t bytes, int target) {
    auto& buf = model_.buffers[0].data;
    while (buf.size() % 4) buf.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = buf.size();
    v.byteLength = bytes;
    v.target = target;
    const auto* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + bytes);
    model_.bufferViews.push_back(v);
    return static_cast<int>(model_.bufferViews.size()) - 1;
  }

  // Float accessor of `count` elements of `comps` components (type), with min/max.
  int AddFloats(const std::vector<float>& data, int type, int comps, int target, bool minmax) {
    const int view = AddView(data.data(), data.size() * sizeof(float), target);
    tinygltf::Accessor a;
    a.bufferView = view;
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = data.size() / comps;
    a.type = type;
    if (minmax) MinMax(data, comps, a);
    model_.accessors.push_back(a);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

  static void MinMax(const std::vector<float>& data, int comps, tinygltf::Accessor& a) {
    a.minValues.assign(comps, std::numeric_limits<double>::infinity());
    a.maxValues.assign(comps, -std::numeric_limits<double>::infinity());
    for (size_t i = 0; i < data.size(); ++i) {
      a.minValues[i % comps] = std::min<double>(a.minValues[i % comps], data[i]);
      a.maxValues[i % comps] = std::max<double>(a.maxValues[i % comps], data[i]);
    }
  }

  int AddUInts(const std::vector<uint32_t>& data, int target) {
    const int view = AddView(data.data(), data.size() * sizeof(uint32_t), target);
    tinygltf::Accessor a;
    a.bufferView = view;
    a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    a.count = data.size();
    a.type = TINYGLTF_TYPE_SCALAR;
    model_.accessors.push_back(a);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

  int AddUShort4(const std::vector<uint16_t>& data) {
    const int view = AddView(data.data(), data.size() * sizeof(uint16_t), kArrayBuffer);
    tinygltf::Accessor a;
    a.bufferView = view;
    a.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
    a.count = data.size() / 4;
    a.type = TINYGLTF_TYPE_VEC4;
    model_.accessors.push_back(a);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

  // Sparse VEC3 float accessor over `count` elements: (index, value) pairs; min/max over the
  // densified data (zeros elsewhere).
  int AddSparseVec3(size_t count, const std::vector<uint32_t>& idx,
                    const std::vector<float>& values) {
    tinygltf::Accessor a;
    a.bufferView = -1;
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = count;
    a.type = TINYGLTF_TYPE_VEC3;
    std::vector<float> mm(values);
    if (idx.size() < count) mm.insert(mm.end(), {0.f, 0.f, 0.f});
    MinMax(mm, 3, a);
    a.sparse.isSparse = true;
    a.sparse.count = static_cast<int>(idx.size());
    a.sparse.indices.bufferView = AddView(idx.data(), idx.size() * sizeof(uint32_t), 0);
    a.sparse.indices.byteOffset = 0;
    a.sparse.indices.componentType = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
    a.sparse.values.bufferView = AddView(values.data(), values.size() * sizeof(float), 0);
    a.sparse.values.byteOffset = 0;
    model_.accessors.push_back(a);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

 private:
  tinygltf::Model model_;
};

double SrgbToLinear(double c) {
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}

// Adds the mesh primitive (positions, normals, colours, UVs, indices, material) and returns
// the mesh index; the primitive is mesh.primitives[0].
int AddMeshPrimitive(Builder& b, const Mesh& mesh, const GltfExportOptions& o) {
  tinygltf::Model& m = b.model();
  const int nv = mesh.num_vertices();
  std::vector<float> pos(3 * nv);
  for (int v = 0; v < nv; ++v)
    for (int c = 0; c < 3; ++c) pos[3 * v + c] = static_cast<float>(mesh.V(v, c) * o.scale);
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.attributes["POSITION"] = b.AddFloats(pos, TINYGLTF_TYPE_VEC3, 3, kArrayBuffer, true);
  const RowMatrixX3d N = ComputeVertexNormals(mesh);
  std::vector<float> nrm(3 * nv);
  for (int v = 0; v < nv; ++v) {
    Eigen::Vector3d n = N.row(v);
    if (!(n.norm() > 0.5)) n = Eigen::Vector3d::UnitZ();  // isolated vertex: any unit vector
    n.normalize();
    for (int c = 0; c < 3; ++c) nrm[3 * v + c] = static_cast<float>(n[c]);
  }
  prim.attributes["NORMAL"] = b.AddFloats(nrm, TINYGLTF_TYPE_VEC3, 3, kArrayBuffer, false);
  if (o.colors && mesh.has_colors()) {
    std::vector<float> col(3 * nv);
    for (int v = 0; v < nv; ++v)
      for (int c = 0; c < 3; ++c)
        col[3 * v + c] = static_cast<float>(SrgbToLinear(mesh.C(v, c) / 255.0));
    prim.attributes["COLOR_0"] = b.AddFloats(col, TINYGLTF_TYPE_VEC3, 3, kArrayBuffer, false);
  }
  // UVs only when they are per vertex (a seam would need split vertices, which would break
  // the one-to-one vertex correspondence of the rig).
  const bool per_vertex_uv = mesh.has_uvs() && mesh.FUV == mesh.F && mesh.UV.rows() == nv;
  if (per_vertex_uv) {
    std::vector<float> uv(2 * nv);
    for (int v = 0; v < nv; ++v) {
      uv[2 * v] = static_cast<float>(mesh.UV(v, 0));
      uv[2 * v + 1] = static_cast<float>(1.0 - mesh.UV(v, 1));  // glTF: v down
    }
    prim.attributes["TEXCOORD_0"] = b.AddFloats(uv, TINYGLTF_TYPE_VEC2, 2, kArrayBuffer, false);
  }
  std::vector<uint32_t> idx(3 * mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int c = 0; c < 3; ++c) idx[3 * f + c] = static_cast<uint32_t>(mesh.F(f, c));
  prim.indices = b.AddUInts(idx, kElementArrayBuffer);

  tinygltf::Material mat;
  mat.name = "skin";
  mat.pbrMetallicRoughness.metallicFactor = 0.0;
  mat.pbrMetallicRoughness.roughnessFactor = 0.7;
  mat.doubleSided = true;
  if (o.texture && per_vertex_uv && mesh.has_texture()) {
    std::vector<unsigned char> png;
    if (cv::imencode(".png", mesh.texture, png)) {
      tinygltf::Image img;
      img.name = "texture";
      img.mimeType = "image/png";
      img.bufferView = b.AddView(png.data(), png.size(), 0);
      m.images.push_back(img);
      tinygltf::Sampler s;
      s.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
      s.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
      m.samplers.push_back(s);
      tinygltf::Texture t;
      t.source = static_cast<int>(m.images.size()) - 1;
      t.sampler = static_cast<int>(m.samplers.size()) - 1;
      m.textures.push_back(t);
      mat.pbrMetallicRoughness.baseColorTexture.index = static_cast<int>(m.textures.size()) - 1;
    }
  }
  m.materials.push_back(mat);
  prim.material = static_cast<int>(m.materials.size()) - 1;

  tinygltf::Mesh gm;
  gm.name = o.name;
  gm.primitives.push_back(prim);
  m.meshes.push_back(gm);
  return static_cast<int>(m.meshes.size()) - 1;
}

void CheckPath(const std::string& path, bool* binary) {
  const std::string ext = std::filesystem::path(path).extension().string();
  std::string lower(ext);
  std::transform(lower.begin(), lower.end(), lower.begin(), ::tolower);
  if (lower == ".glb")
    *binary = true;
  else if (lower == ".gltf")
    *binary = false;
  else
    throw InvalidInput("glTF output must end in .glb or .gltf, " + path +
                       "; rename the output file");
}

long long WriteModel(const std::string& path, tinygltf::Model& model, bool binary) {
  tinygltf::TinyGLTF writer;
  std::ostringstream os;
  if (!writer.WriteGltfSceneToStream(&model, os, !binary, binary))
    throw IoError("glTF serialisation failed, " + path);
  const std::string bytes = os.str();
  WriteFileAtomically(path, [&](std::ostream& out) { out.write(bytes.data(), bytes.size()); });
  return static_cast<long long>(bytes.size());
}

int AddSceneNode(tinygltf::Model& m, int mesh_index, const std::string& name) {
  tinygltf::Node n;
  n.name = name;
  n.mesh = mesh_index;
  m.nodes.push_back(n);
  return static_cast<int>(m.nodes.size()) - 1;
}

void CheckFrames(const std::vector<RowMatrixX3d>& disp, const std::vector<std::string>& names,
                 int rows, const std::string& where) {
  if (disp.empty()) throw InvalidInput("no frames to export, " + where);
  if (disp.size() != names.size())
    throw InvalidInput("frames and frame names differ in count, " + where);
  for (const auto& d : disp) {
    if (d.rows() != rows)
      throw InvalidInput("a frame has " + std::to_string(d.rows()) + " rows, expected " +
                         std::to_string(rows) + ", " + where);
    if (!d.allFinite()) throw InvalidInput("a frame is not finite, " + where);
  }
}

// Morph targets from absolute per-target vertex deltas (#V by 3, mesh units).
void AddMorphTargets(Builder& b, int mesh_index, const std::vector<RowMatrixX3d>& deltas,
                     const GltfExportOptions& o) {
  tinygltf::Primitive& prim = b.model().meshes[mesh_index].primitives[0];
  for (const RowMatrixX3d& d : deltas) {
    const int nv = static_cast<int>(d.rows());
    std::map<std::string, int> target;
    if (o.sparse) {
      std::vector<uint32_t> idx;
      std::vector<float> val;
      for (int v = 0; v < nv; ++v) {
        if (d.row(v).norm() <= o.sparse_epsilon) continue;
        idx.push_back(v);
        for (int c = 0; c < 3; ++c) val.push_back(static_cast<float>(d(v, c) * o.scale));
      }
      if (idx.empty()) {  // a sparse accessor needs count >= 1
        idx.push_back(0);
        val.insert(val.end(), {0.f, 0.f, 0.f});
      }
      target["POSITION"] = b.AddSparseVec3(nv, idx, val);
    } else {
      std::vector<float> val(3 * nv);
      for (int v = 0; v < nv; ++v)
        for (int c = 0; c < 3; ++c) val[3 * v + c] = static_cast<float>(d(v, c) * o.scale);
      target["POSITION"] = b.AddFloats(val, TINYGLTF_TYPE_VEC3, 3, kArrayBuffer, true);
    }
    prim.targets.push_back(target);
  }
  b.model().meshes[mesh_index].weights.assign(deltas.size(), 0.0);
}

std::vector<float> Times(int frames, double fps) {
  std::vector<float> t(frames);
  for (int f = 0; f < frames; ++f) t[f] = static_cast<float>(f / fps);
  return t;
}

// The animation (its frame names in extras "frameNames", as the viewer reads them) added as
// the model's only one, the first scene the default; the file written. Returns its bytes.
long long FinishAnimatedModel(const std::string& path, tinygltf::Model& m, tinygltf::Animation anim,
                              const std::vector<std::string>& frame_names, bool binary) {
  tinygltf::Value::Array names;
  for (const auto& n : frame_names) names.emplace_back(n);
  tinygltf::Value::Object extras;
  extras["frameNames"] = tinygltf::Value(names);
  anim.extras = tinygltf::Value(extras);
  m.animations.push_back(std::move(anim));
  m.defaultScene = 0;
  return WriteModel(path, m, binary);
}

// Rotation and translation channels (one key per frame) of `node` from `motion` (mesh units).
void AddRootMotion(Builder& b, tinygltf::Animation& anim, int node, int input,
                   const std::vector<MotionHeadPose>& motion, double scale) {
  std::vector<float> trans, rot;
  for (const auto& p : motion) {
    const Eigen::Quaterniond q(p.rotation);
    for (int c = 0; c < 3; ++c) trans.push_back(static_cast<float>(p.translation(c) * scale));
    for (double v : {q.x(), q.y(), q.z(), q.w()}) rot.push_back(static_cast<float>(v));
  }
  const int t_out = b.AddFloats(trans, TINYGLTF_TYPE_VEC3, 3, 0, false);
  const int r_out = b.AddFloats(rot, TINYGLTF_TYPE_VEC4, 4, 0, false);
  for (const auto& [out, path] : {std::pair<int, const char*>{t_out, "translation"}, {r_out, "rotation"}}) {
    tinygltf::AnimationSampler s;
    s.input = input;
    s.output = out;
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel ch;
    ch.sampler = static_cast<int>(anim.samplers.size()) - 1;
    ch.target_node = node;
    ch.target_path = path;
    anim.channels.push_back(ch);
  }
}

}  // namespace

GltfExportStats ExportAnimationGltf(const std::string& path, const Rig& rig,
                                    const std::vector<RowMatrixX3d>& disp,
                                    const std::vector<std::string>& frame_names,
                                    const GltfExportOptions& o,
                                    const std::vector<MotionHeadPose>& root_motion) {
  if (!o.Check())
    throw InvalidInput(
        "glTF export options out of range, ExportAnimationGltf; fps > 0, "
        "scale > 0, 1 <= max_influences <= 8");
  bool binary = true;
  CheckPath(path, &binary);
  rig.Validate("glTF export rig");
  const int nv = rig.num_vertices(), nf = rig.num_features();
  CheckFrames(disp, frame_names, nf, "ExportAnimationGltf");
  const int frames = static_cast<int>(disp.size());
  if (!root_motion.empty() && root_motion.size() != disp.size())
    throw InvalidInput("the head motion has " + std::to_string(root_motion.size()) +
                       " frames, the animation " + std::to_string(frames) + ", ExportAnimationGltf");

  Builder b;
  tinygltf::Model& m = b.model();
  const int mesh_index = AddMeshPrimitive(b, rig.rest, o);
  GltfExportStats st;
  st.vertices = nv;
  st.frames = frames;
  tinygltf::Animation anim;
  anim.name = o.name + "_motion";
  const std::vector<float> times = Times(frames, o.fps);

  if (o.mode == GltfAnimation::kSkin) {
    if (nf + 1 > 65535)
      throw InvalidInput("too many features for a glTF skin (" + std::to_string(nf) +
                         "), ExportAnimationGltf; use morph targets");
    // Influences per vertex.
    std::vector<uint16_t> j0(4 * nv, 0), j1(4 * nv, 0);
    std::vector<float> w0(4 * nv, 0.f), w1(4 * nv, 0.f);
    const bool two_sets = o.max_influences > 4;
    for (int v = 0; v < nv; ++v) {
      std::vector<std::pair<double, int>> inf;  // (weight, joint)
      double sum = 0;
      for (WeightMatrix::InnerIterator it(rig.weights, v); it; ++it) {
        if (it.value() < 0) {
          ++st.negative_weights;
          st.max_dropped_weight = std::max(st.max_dropped_weight, -it.value());
          continue;
        }
        if (it.value() == 0) continue;
        inf.emplace_back(it.value(), static_cast<int>(it.col()) + 1);
        sum += it.value();
      }
      const double rest_w = 1.0 - sum;
      if (rest_w > 1e-6) inf.emplace_back(rest_w, 0);
      std::sort(inf.begin(), inf.end(), [](const auto& a, const auto& c) {
        return a.first > c.first || (a.first == c.first && a.second < c.second);
      });
      if (static_cast<int>(inf.size()) > o.max_influences) {
        ++st.truncated_vertices;
        st.max_dropped_weight = std::max(st.max_dropped_weight, inf[o.max_influences].first);
        inf.resize(o.max_influences);
      }
      if (inf.empty()) inf.emplace_back(1.0, 0);
      double total = 0;
      for (const auto& p : inf) total += p.first;
      // Renormalise in float; the residual goes to the largest weight.
      float fsum = 0;
      std::vector<float> fw(inf.size());
      for (size_t i = 0; i < inf.size(); ++i) {
        fw[i] = static_cast<float>(inf[i].first / total);
        fsum += fw[i];
      }
      fw[0] += 1.0f - fsum;
      for (size_t i = 0; i < inf.size(); ++i) {
        if (i < 4) {
          j0[4 * v + i] = static_cast<uint16_t>(inf[i].second);
          w0[4 * v + i] = fw[i];
        } else {
          j1[4 * v + i - 4] = static_cast<uint16_t>(inf[i].second);
          w1[4 * v + i - 4] = fw[i];
        }
      }
    }
    tinygltf::Primitive& prim = m.meshes[mesh_index].primitives[0];
    prim.attributes["JOINTS_0"] = b.AddUShort4(j0);
    prim.attributes["WEIGHTS_0"] = b.AddFloats(w0, TINYGLTF_TYPE_VEC4, 4, kArrayBuffer, false);
    if (two_sets) {
      prim.attributes["JOINTS_1"] = b.AddUShort4(j1);
      prim.attributes["WEIGHTS_1"] = b.AddFloats(w1, TINYGLTF_TYPE_VEC4, 4, kArrayBuffer, false);
    }
    // Joints: root (static, at the origin) + one per feature.
    const RowMatrixX3d rest = rig.FeatureRestPositions();
    tinygltf::Node root;
    root.name = "rig_root";
    m.nodes.push_back(root);
    const int root_index = static_cast<int>(m.nodes.size()) - 1;
    tinygltf::Skin skin;
    skin.name = o.name + "_skin";
    skin.skeleton = root_index;
    skin.joints.push_back(root_index);
    std::vector<float> ibm;
    auto push_ibm = [&](const Eigen::Vector3d& t) {
      const float mat[16] = {1,
                             0,
                             0,
                             0,
                             0,
                             1,
                             0,
                             0,
                             0,
                             0,
                             1,
                             0,
                             static_cast<float>(-t.x()),
                             static_cast<float>(-t.y()),
                             static_cast<float>(-t.z()),
                             1};
      ibm.insert(ibm.end(), mat, mat + 16);
    };
    push_ibm(Eigen::Vector3d::Zero());
    for (int k = 0; k < nf; ++k) {
      tinygltf::Node j;
      j.name = "feature_" + std::to_string(rig.feature_ids[k]);
      const Eigen::Vector3d t = rest.row(k).transpose() * o.scale;
      j.translation = {t.x(), t.y(), t.z()};
      m.nodes.push_back(j);
      const int ji = static_cast<int>(m.nodes.size()) - 1;
      m.nodes[root_index].children.push_back(ji);
      skin.joints.push_back(ji);
      push_ibm(t);
    }
    skin.inverseBindMatrices = b.AddFloats(ibm, TINYGLTF_TYPE_MAT4, 16, 0, false);
    m.skins.push_back(skin);
    st.joints = nf + 1;
    // Animation: translation of every feature joint.
    const int input = b.AddFloats(times, TINYGLTF_TYPE_SCALAR, 1, 0, true);
    for (int k = 0; k < nf; ++k) {
      std::vector<float> out(3 * frames);
      for (int f = 0; f < frames; ++f)
        for (int c = 0; c < 3; ++c)
          out[3 * f + c] = static_cast<float>((rest(k, c) + disp[f](k, c)) * o.scale);
      tinygltf::AnimationSampler s;
      s.input = input;
      s.output = b.AddFloats(out, TINYGLTF_TYPE_VEC3, 3, 0, false);
      s.interpolation = "LINEAR";
      anim.samplers.push_back(s);
      tinygltf::AnimationChannel ch;
      ch.sampler = static_cast<int>(anim.samplers.size()) - 1;
      ch.target_node = skin.joints[k + 1];
      ch.target_path = "translation";
      anim.channels.push_back(ch);
    }
    if (!root_motion.empty()) AddRootMotion(b, anim, root_index, input, root_motion, o.scale);
    const int mesh_node = AddSceneNode(m, mesh_index, o.name);
    m.nodes[mesh_node].skin = 0;
    tinygltf::Scene scene;
    scene.name = o.name;
    scene.nodes = {root_index, mesh_node};
    m.scenes.push_back(scene);
  } else {
    std::vector<RowMatrixX3d> deltas;
    const RigEvaluator eval(rig);  // eq. (6), packed once
    for (const RowMatrixX3d& d : disp) deltas.push_back(eval.Apply(d) - rig.rest.V);
    AddMorphTargets(b, mesh_index, deltas, o);
    st.morph_targets = frames;
    tinygltf::Value::Array names;
    for (const auto& n : frame_names) names.emplace_back(n);
    tinygltf::Value::Object extras;
    extras["targetNames"] = tinygltf::Value(names);
    m.meshes[mesh_index].extras = tinygltf::Value(extras);
    const int mesh_node = AddSceneNode(m, mesh_index, o.name);
    const int input = b.AddFloats(times, TINYGLTF_TYPE_SCALAR, 1, 0, true);
    std::vector<float> w(static_cast<size_t>(frames) * frames, 0.f);
    for (int f = 0; f < frames; ++f) w[static_cast<size_t>(f) * frames + f] = 1.f;
    tinygltf::AnimationSampler s;
    s.input = input;
    s.output = b.AddFloats(w, TINYGLTF_TYPE_SCALAR, 1, 0, false);
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel ch;
    ch.sampler = 0;
    ch.target_node = mesh_node;
    ch.target_path = "weights";
    anim.channels.push_back(ch);
    if (!root_motion.empty()) AddRootMotion(b, anim, mesh_node, input, root_motion, o.scale);
    tinygltf::Scene scene;
    scene.name = o.name;
    scene.nodes = {mesh_node};
    m.scenes.push_back(scene);
  }
  st.bytes = FinishAnimatedModel(path, m, std::move(anim), frame_names, binary);
  return st;
}

GltfExportStats ExportBlendshapesGltf(const std::string& path, const Mesh& rest,
                                      const std::vector<RowMatrixX3d>& shapes,
                                      const std::vector<std::string>& names,
                                      const GltfExportOptions& o) {
  if (!o.Check()) throw InvalidInput("glTF export options out of range, ExportBlendshapesGltf");
  bool binary = true;
  CheckPath(path, &binary);
  ValidateMesh(rest, "blendshape rest mesh");
  CheckFrames(shapes, names, rest.num_vertices(), "ExportBlendshapesGltf");
  Builder b;
  tinygltf::Model& m = b.model();
  const int mesh_index = AddMeshPrimitive(b, rest, o);
  std::vector<RowMatrixX3d> deltas;
  for (const RowMatrixX3d& s : shapes) deltas.push_back(s - rest.V);
  AddMorphTargets(b, mesh_index, deltas, o);
  tinygltf::Value::Array tn;
  for (const auto& n : names) tn.emplace_back(n);
  tinygltf::Value::Object extras;
  extras["targetNames"] = tinygltf::Value(tn);
  m.meshes[mesh_index].extras = tinygltf::Value(extras);
  const int node = AddSceneNode(m, mesh_index, o.name);
  tinygltf::Scene scene;
  scene.name = o.name;
  scene.nodes = {node};
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  GltfExportStats st;
  st.vertices = rest.num_vertices();
  st.morph_targets = static_cast<int>(shapes.size());
  st.bytes = WriteModel(path, m, binary);
  return st;
}

GltfExportStats ExportFrameMeshesGltf(const std::string& path, const std::vector<Mesh>& frames,
                                      const std::vector<std::string>& frame_names,
                                      const GltfExportOptions& options) {
  if (!options.Check()) throw InvalidInput("glTF export options out of range, ExportFrameMeshesGltf");
  bool binary = true;
  CheckPath(path, &binary);
  if (frames.empty()) throw InvalidInput("no frames to export, ExportFrameMeshesGltf");
  if (frames.size() != frame_names.size())
    throw InvalidInput("frames and frame names differ in count, ExportFrameMeshesGltf");
  GltfExportOptions o = options;
  o.texture = false;
  Builder b;
  tinygltf::Model& m = b.model();
  const int n = static_cast<int>(frames.size());
  tinygltf::Scene scene;
  scene.name = o.name;
  tinygltf::Animation anim;
  anim.name = o.name + "_frames";
  const int input = b.AddFloats(Times(n, o.fps), TINYGLTF_TYPE_SCALAR, 1, 0, true);
  GltfExportStats st;
  st.frames = n;
  for (int f = 0; f < n; ++f) {
    ValidateMesh(frames[f], "frame mesh '" + frame_names[f] + "'");
    if (frames[f].num_faces() == 0)
      throw InvalidInput("frame mesh '" + frame_names[f] + "' has no faces, ExportFrameMeshesGltf");
    o.name = frame_names[f];
    const int node = AddSceneNode(m, AddMeshPrimitive(b, frames[f], o), frame_names[f]);
    if (f != 0) m.nodes[node].scale = {0.0, 0.0, 0.0};
    scene.nodes.push_back(node);
    st.vertices += frames[f].num_vertices();
    std::vector<float> scale(3 * n, 0.f);
    for (int c = 0; c < 3; ++c) scale[3 * f + c] = 1.f;
    tinygltf::AnimationSampler s;
    s.input = input;
    s.output = b.AddFloats(scale, TINYGLTF_TYPE_VEC3, 3, 0, false);
    s.interpolation = "STEP";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel ch;
    ch.sampler = static_cast<int>(anim.samplers.size()) - 1;
    ch.target_node = node;
    ch.target_path = "scale";
    anim.channels.push_back(ch);
  }
  m.scenes.push_back(scene);
  st.bytes = FinishAnimatedModel(path, m, std::move(anim), frame_names, binary);
  return st;
}

std::vector<std::string> ExportMeshSequence(const std::string& dir, const Rig& rig,
                                            const std::vector<RowMatrixX3d>& disp,
                                            const std::vector<std::string>& frame_names,
                                            const std::string& ext) {
  if (ext != "ply" && ext != "obj")
    throw InvalidInput("mesh sequence format must be ply or obj, got \"" + ext +
                       "\", ExportMeshSequence");
  rig.Validate("mesh sequence rig");
  CheckFrames(disp, frame_names, rig.num_features(), "ExportMeshSequence");
  CheckFileStems(frame_names, "frame name", "ExportMeshSequence");
  MakeDirectories(dir);
  std::vector<std::string> paths;
  Mesh frame = rig.rest;
  frame.N.resize(0, 3);
  const RigEvaluator eval(rig);  // eq. (6), packed once
  for (size_t f = 0; f < disp.size(); ++f) {
    frame.V = eval.Apply(disp[f]);
    const std::string p =
        PathInFolder(dir, frame_names[f], "." + ext, "frame name", "ExportMeshSequence");
    WriteMesh(p, frame);
    paths.push_back(p);
  }
  return paths;
}

}  // namespace facerig
