// The glTF reader (core/gltf_io.h) and the one translation unit with the tinygltf
// implementation. Images are decoded with OpenCV, so tinygltf's stb image code is left out:
// TINYGLTF_NO_STB_IMAGE(_WRITE) and TINYGLTF_NO_EXTERNAL_IMAGE are PUBLIC definitions of
// facerig_core (core/CMakeLists), so every includer of tiny_gltf.h sees the same declarations.
#define TINYGLTF_IMPLEMENTATION
#include "core/gltf_io.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "core/io_detail.h"
#include "core/safe_path.h"

namespace facerig {
namespace fs = std::filesystem;

namespace {

using io_detail::Fail;

// What tinygltf's file callbacks may read: files inside `dir`, at most `budget` bytes in all.
struct FileGuard {
  std::string dir;
  long long budget = 0;
  std::string refused;  // the first name refused for leaving `dir`
};

bool Inside(const std::string& file, const FileGuard& g) {
  const fs::path base = fs::path(g.dir).lexically_normal();
  const fs::path rel = fs::path(file).lexically_normal().lexically_relative(base);
  return !rel.empty() && !PathInside(g.dir, rel.string()).empty();
}

bool GuardedExists(const std::string& file, void* user) {
  auto* g = static_cast<FileGuard*>(user);
  if (!Inside(file, *g)) {
    // tinygltf tries the glTF's folder, then "./": only the first says where the name points.
    if (g->refused.empty() && file.rfind(g->dir, 0) == 0) g->refused = file;
    return false;
  }
  std::error_code ec;
  return fs::is_regular_file(file, ec);
}

std::string NoExpansion(const std::string& path, void*) { return path; }

bool GuardedRead(std::vector<unsigned char>* out, std::string* err, const std::string& file,
                 void* user) {
  auto* g = static_cast<FileGuard*>(user);
  if (!GuardedExists(file, user)) return false;
  std::error_code ec;
  const auto size = static_cast<long long>(fs::file_size(file, ec));
  if (ec || size > g->budget) {
    if (err) *err = "external file is over the size limit";
    return false;
  }
  g->budget -= size;
  std::ifstream in(file, std::ios::binary);
  out->resize(static_cast<size_t>(size));
  if (size > 0) in.read(reinterpret_cast<char*>(out->data()), size);
  return static_cast<bool>(in);
}

bool NoWrite(std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
  return false;
}

// Keeps an embedded image's encoded bytes (decoded later with OpenCV). A bufferView image's
// bytes are not touched here: tinygltf does not bound-check that view; ImageBytes does.
bool KeepImageBytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int,
                    const unsigned char* bytes, int size, void*) {
  if (image->bufferView < 0 && bytes && size > 0) image->image.assign(bytes, bytes + size);
  return true;
}

tinygltf::Model LoadModel(const std::string& path, long long max_bytes) {
  const io_detail::FileBytes file(path, max_bytes);
  const std::string_view data = file.view();
  FileGuard guard{io_detail::DirName(path), max_bytes, ""};
  tinygltf::TinyGLTF loader;
  loader.SetFsCallbacks({&GuardedExists, &NoExpansion, &GuardedRead, &NoWrite, &guard});
  loader.SetImageLoader(&KeepImageBytes, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  const auto* bytes = reinterpret_cast<const unsigned char*>(data.data());
  const bool binary = data.size() >= 4 && data.substr(0, 4) == "glTF";
  const std::string base = io_detail::DirName(path);
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, bytes,
                                           static_cast<unsigned int>(data.size()), base)
                : loader.LoadASCIIFromString(&model, &err, &warn, data.data(),
                                             static_cast<unsigned int>(data.size()), base);
  } catch (const std::exception& e) {  // tinygltf's JSON parser may throw on malformed text
    err = e.what();
    ok = false;
  }
  if (!guard.refused.empty()) {
    Fail("external file '" + PrintableName(guard.refused) + "' is outside the glTF's folder", path,
         "keep the .gltf's buffers beside it (or use a .glb)");
  }
  if (!ok) {
    std::string first = err.substr(0, err.find('\n'));
    if (first.empty()) first = "not a valid glTF 2.0 file";
    Fail("cannot read glTF (" + PrintableName(first) + ")", path);
  }
  return model;
}

size_t ComponentBytes(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

double Component(const unsigned char* p, int type, bool normalized) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return normalized ? p[0] / 255.0 : p[0];
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    default:
      return 0.0;  // signed types are not accepted by the callers
  }
}

// Bytes [offset, offset + length) of bufferView `index`, bounds-checked against its buffer.
std::string_view ViewBytes(const tinygltf::Model& m, int index, const std::string& what,
                           const std::string& path) {
  if (index < 0 || index >= static_cast<int>(m.bufferViews.size()))
    Fail(what + " refers to bufferView " + std::to_string(index) + ", which does not exist", path);
  const tinygltf::BufferView& v = m.bufferViews[index];
  if (v.buffer < 0 || v.buffer >= static_cast<int>(m.buffers.size()))
    Fail("bufferView " + std::to_string(index) + " refers to a missing buffer", path);
  const auto& data = m.buffers[v.buffer].data;
  if (v.byteOffset > data.size() || v.byteLength > data.size() - v.byteOffset)
    Fail("bufferView " + std::to_string(index) + " lies outside its buffer", path);
  return {reinterpret_cast<const char*>(data.data()) + v.byteOffset, v.byteLength};
}

// Accessor `index` as count x comps doubles; `types` are the accepted component types.
std::vector<double> ReadAccessor(const tinygltf::Model& m, int index, int type,
                                 const std::vector<int>& types, long long max_count,
                                 const std::string& what, const std::string& path) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size()))
    Fail(what + " refers to accessor " + std::to_string(index) + ", which does not exist", path);
  const tinygltf::Accessor& a = m.accessors[index];
  const std::string name = what + " (accessor " + std::to_string(index) + ")";
  if (a.type != type) Fail(name + " has the wrong type", path);
  if (std::find(types.begin(), types.end(), a.componentType) == types.end())
    Fail(name + " has an unsupported component type " + std::to_string(a.componentType), path);
  if (a.sparse.isSparse) Fail(name + " is sparse, which is not read here", path);
  if (a.count < 1 || static_cast<long long>(a.count) > max_count)
    Fail(name + " has " + std::to_string(a.count) + " elements (1.." + std::to_string(max_count) +
             " allowed)", path);
  const size_t comps = static_cast<size_t>(tinygltf::GetNumComponentsInType(a.type));
  std::vector<double> out(a.count * comps, 0.0);
  if (a.bufferView < 0) return out;  // glTF: an accessor without a view is zeros
  const std::string_view bytes = ViewBytes(m, a.bufferView, name, path);
  const size_t elem = comps * ComponentBytes(a.componentType);
  const size_t stride_given = m.bufferViews[a.bufferView].byteStride;
  const size_t stride = stride_given ? stride_given : elem;
  if (stride < elem) Fail(name + " has a byteStride smaller than its element", path);
  // count <= 2^26 and stride <= 2^31 keep this product far from overflow.
  if (a.byteOffset > bytes.size() || stride > (1u << 31) ||
      (a.count - 1) * stride + elem > bytes.size() - a.byteOffset)
    Fail(name + " reads past the end of its bufferView", path);
  const auto* base = reinterpret_cast<const unsigned char*>(bytes.data()) + a.byteOffset;
  const size_t cb = ComponentBytes(a.componentType);
  for (size_t i = 0; i < a.count; ++i)
    for (size_t c = 0; c < comps; ++c)
      out[i * comps + c] = Component(base + i * stride + c * cb, a.componentType, a.normalized);
  return out;
}

Eigen::Matrix4d LocalMatrix(const tinygltf::Node& n, int index, const std::string& path) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  if (n.matrix.size() == 16) {
    for (int k = 0; k < 16; ++k) M(k % 4, k / 4) = n.matrix[k];  // column-major
  } else {
    Eigen::Affine3d T = Eigen::Affine3d::Identity();
    if (n.translation.size() == 3) T.translate(Eigen::Vector3d(n.translation.data()));
    if (n.rotation.size() == 4) {
      Eigen::Quaterniond q(n.rotation[3], n.rotation[0], n.rotation[1], n.rotation[2]);
      if (!(q.norm() > 1e-9)) Fail("node " + std::to_string(index) + " has a zero rotation", path);
      T.rotate(q.normalized());
    }
    if (n.scale.size() == 3) T.scale(Eigen::Vector3d(n.scale.data()));
    M = T.matrix();
  }
  if (!M.allFinite()) Fail("node " + std::to_string(index) + " has a non-finite transform", path);
  return M;
}

// World matrices and parents of the default scene's nodes (a node reached twice is refused).
void WalkScene(const tinygltf::Model& m, const std::string& path, GltfScene* s) {
  const int n = static_cast<int>(m.nodes.size());
  s->node_world.assign(n, Eigen::Matrix4d::Identity());
  s->node_parent.assign(n, -2);
  s->node_names.resize(n);
  for (int i = 0; i < n; ++i) s->node_names[i] = m.nodes[i].name;
  std::vector<int> roots;
  const int scene = m.defaultScene >= 0 ? m.defaultScene : (m.scenes.empty() ? -1 : 0);
  if (scene >= static_cast<int>(m.scenes.size())) Fail("the default scene does not exist", path);
  if (scene >= 0) {
    roots = m.scenes[scene].nodes;
  } else {  // no scene: every node that is no node's child
    std::vector<bool> child(n, false);
    for (const auto& node : m.nodes)
      for (int c : node.children)
        if (c >= 0 && c < n) child[c] = true;
    for (int i = 0; i < n; ++i)
      if (!child[i]) roots.push_back(i);
  }
  std::vector<bool> seen(n, false);
  std::vector<int> stack;
  for (int r : roots) {
    if (r < 0 || r >= n) Fail("the scene refers to node " + std::to_string(r) + ", which does not exist", path);
    stack.push_back(r);
    s->node_parent[r] = -1;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      if (seen[i]) Fail("node " + std::to_string(i) + " is reached twice (the node tree has a cycle)", path);
      seen[i] = true;
      const int p = s->node_parent[i];
      const Eigen::Matrix4d local = LocalMatrix(m.nodes[i], i, path);
      s->node_world[i] = p >= 0 ? Eigen::Matrix4d(s->node_world[p] * local) : local;
      for (int c : m.nodes[i].children) {
        if (c < 0 || c >= n) Fail("node " + std::to_string(i) + " has a missing child", path);
        if (seen[c]) Fail("node " + std::to_string(c) + " is reached twice (the node tree has a cycle)", path);
        s->node_parent[c] = i;
        stack.push_back(c);
      }
    }
  }
  for (const auto& skin : m.skins)
    for (int j : skin.joints)
      if (j >= 0 && j < n &&
          std::find(s->skin_joints.begin(), s->skin_joints.end(), j) == s->skin_joints.end())
        s->skin_joints.push_back(j);
}

// Vertices a mesh instance adds (POSITION counts, a shared accessor once).
long long MeshVertexCount(const tinygltf::Model& m, int mesh) {
  std::vector<int> seen;
  long long total = 0;
  for (const auto& prim : m.meshes[mesh].primitives) {
    auto it = prim.attributes.find("POSITION");
    if (it == prim.attributes.end() || it->second < 0 ||
        it->second >= static_cast<int>(m.accessors.size()))
      continue;
    if (std::find(seen.begin(), seen.end(), it->second) != seen.end()) continue;
    seen.push_back(it->second);
    total += static_cast<long long>(m.accessors[it->second].count);
  }
  return total;
}

// Merges the copies exporters make where primitives or UV islands meet: a vertex at exactly
// the position of an earlier one is welded to it when the two lie in different primitives or
// have different UVs (`uv`: 2 per vertex, or empty). Copies in one primitive with the same UV
// are the surface's own (e.g. lips that touch along a slit) and stay apart. `vertex_of` maps
// each joined vertex to its row in the welded mesh, first occurrences keeping their order.
void WeldCoincident(Mesh* mesh, const std::vector<int>& primitive_of, const std::vector<double>& uv,
                    std::vector<int>* vertex_of) {
  const int n = static_cast<int>(mesh->V.rows());
  const bool uvs = uv.size() == 2u * n;
  std::map<std::array<double, 3>, std::vector<int>> at;  // position -> joined vertices kept
  vertex_of->assign(n, -1);
  int kept = 0;
  for (int v = 0; v < n; ++v) {
    std::vector<int>& group = at[{mesh->V(v, 0), mesh->V(v, 1), mesh->V(v, 2)}];
    for (int u : group) {
      const bool other_uv = uvs && (uv[2 * u] != uv[2 * v] || uv[2 * u + 1] != uv[2 * v + 1]);
      if (primitive_of[u] != primitive_of[v] || other_uv) {
        (*vertex_of)[v] = (*vertex_of)[u];
        break;
      }
    }
    if ((*vertex_of)[v] >= 0) continue;
    group.push_back(v);
    (*vertex_of)[v] = kept;
    mesh->V.row(kept++) = mesh->V.row(v);
  }
  mesh->V.conservativeResize(kept, 3);
  for (int f = 0; f < mesh->F.rows(); ++f)
    for (int c = 0; c < 3; ++c) mesh->F(f, c) = (*vertex_of)[mesh->F(f, c)];
}

// Node `n` when it is a mesh instance of the default scene.
int CheckedInstance(const tinygltf::Model& m, const GltfScene& s, int n, const std::string& path) {
  if (n < 0 || n >= static_cast<int>(m.nodes.size()) || m.nodes[n].mesh < 0 ||
      m.nodes[n].mesh >= static_cast<int>(m.meshes.size()) || s.node_parent[n] == -2)
    Fail("node " + std::to_string(n) + " is not a mesh instance of the scene", path);
  return n;
}

// The node to read: the named node or mesh, else the largest mesh instance.
int PickNode(const tinygltf::Model& m, const GltfScene& s, const std::string& name,
             const std::string& path, std::vector<std::string>* candidates) {
  int best = -1;
  long long best_count = -1;
  std::vector<int> named;
  for (int i = 0; i < static_cast<int>(m.nodes.size()); ++i) {
    const int mesh = m.nodes[i].mesh;
    if (mesh < 0) continue;
    if (mesh >= static_cast<int>(m.meshes.size()))
      Fail("node " + std::to_string(i) + " refers to a missing mesh", path);
    if (s.node_parent[i] == -2) continue;  // not in the scene
    const long long count = MeshVertexCount(m, mesh);
    candidates->push_back("node '" + PrintableName(m.nodes[i].name) + "' mesh '" +
                          PrintableName(m.meshes[mesh].name) + "' (" + std::to_string(count) +
                          " vertices)");
    if (!name.empty() && (m.nodes[i].name == name || m.meshes[mesh].name == name)) named.push_back(i);
    if (count > best_count || (count == best_count && m.nodes[i].name < m.nodes[best].name)) {
      best = i;
      best_count = count;
    }
  }
  if (candidates->empty()) Fail("the glTF has no mesh", path, "give a file that contains a mesh");
  if (name.empty()) return best;
  if (named.empty()) {
    std::string list;
    for (const auto& c : *candidates) list += (list.empty() ? "" : ", ") + c;
    Fail("no node or mesh is named '" + PrintableName(name) + "'", path,
         "--mesh names one of: " + list);
  }
  return named.front();
}

cv::Mat DecodeTexture(const tinygltf::Model& m, int material, const std::string& path,
                      std::string* texture_path) {
  if (material < 0 || material >= static_cast<int>(m.materials.size())) return {};
  const int tex = m.materials[material].pbrMetallicRoughness.baseColorTexture.index;
  if (tex < 0 || tex >= static_cast<int>(m.textures.size())) return {};
  const int src = m.textures[tex].source;
  if (src < 0 || src >= static_cast<int>(m.images.size())) return {};
  const tinygltf::Image& img = m.images[src];
  cv::Mat image;
  if (img.bufferView >= 0) {
    const std::string_view b = ViewBytes(m, img.bufferView, "image " + std::to_string(src), path);
    if (!b.empty())
      image = cv::imdecode(cv::Mat(1, static_cast<int>(b.size()), CV_8UC1,
                                   const_cast<char*>(b.data())), cv::IMREAD_COLOR);
  } else if (!img.image.empty()) {
    image = cv::imdecode(cv::Mat(1, static_cast<int>(img.image.size()), CV_8UC1,
                                 const_cast<unsigned char*>(img.image.data())), cv::IMREAD_COLOR);
  } else if (!img.uri.empty()) {
    const std::string file = FileNamedIn(io_detail::DirName(path), img.uri);
    std::error_code ec;
    if (!file.empty() && fs::is_regular_file(file, ec)) {
      image = cv::imread(file, cv::IMREAD_COLOR);
      if (!image.empty()) *texture_path = fs::absolute(file).string();
    }
  }
  return image;
}

// Appends one triangle primitive's vertices (world, mm), faces and UVs to `mesh`.
void AddPrimitive(const tinygltf::Model& m, const tinygltf::Primitive& prim, int p,
                  const Eigen::Matrix4d& world, double mm, const std::string& path, Mesh* mesh,
                  std::vector<double>* uv, bool* all_uvs, GltfPrimitiveRange* range,
                  std::map<int, GltfPrimitiveRange>* by_position) {
  const std::string what = "primitive " + std::to_string(p);
  if (prim.mode != TINYGLTF_MODE_TRIANGLES && prim.mode != -1)
    Fail(what + " is not a triangle list (mode " + std::to_string(prim.mode) + ")", path,
         "export the mesh as triangles");
  auto pos_it = prim.attributes.find("POSITION");
  if (pos_it == prim.attributes.end()) Fail(what + " has no POSITION", path);
  const int first = static_cast<int>(mesh->V.rows());
  range->primitive = p;
  long long nv = 0;
  auto shared = by_position->find(pos_it->second);
  if (shared != by_position->end()) {
    *range = shared->second;
    range->primitive = p;
    range->shared = true;
    nv = range->num_vertices;
  } else {
    const std::vector<double> pos =
        ReadAccessor(m, pos_it->second, TINYGLTF_TYPE_VEC3, {TINYGLTF_COMPONENT_TYPE_FLOAT},
                     kGltfMaxVertices - first, what + " POSITION", path);
    nv = static_cast<long long>(pos.size() / 3);
    mesh->V.conservativeResize(first + nv, 3);
    for (long long i = 0; i < nv; ++i) {
      const Eigen::Vector4d x(pos[3 * i], pos[3 * i + 1], pos[3 * i + 2], 1.0);
      mesh->V.row(first + i) = (world * x).head<3>().transpose() * mm;
    }
    *range = {p, first, static_cast<int>(nv), false};
    (*by_position)[pos_it->second] = *range;
    auto uv_it = prim.attributes.find("TEXCOORD_0");
    if (uv_it == prim.attributes.end()) {
      *all_uvs = false;
    } else if (*all_uvs) {
      const std::vector<double> t = ReadAccessor(
          m, uv_it->second, TINYGLTF_TYPE_VEC2,
          {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
           TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
          nv, what + " TEXCOORD_0", path);
      if (static_cast<long long>(t.size()) != 2 * nv)
        Fail(what + " TEXCOORD_0 count differs from POSITION's", path);
      for (long long i = 0; i < nv; ++i) {
        uv->push_back(t[2 * i]);
        uv->push_back(1.0 - t[2 * i + 1]);  // glTF v runs down the image
      }
    }
  }
  std::vector<double> idx;
  if (prim.indices >= 0) {
    idx = ReadAccessor(m, prim.indices, TINYGLTF_TYPE_SCALAR,
                       {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                        TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT},
                       3 * kGltfMaxTriangles, what + " indices", path);
  } else {
    idx.resize(static_cast<size_t>(nv));
    for (long long i = 0; i < nv; ++i) idx[i] = static_cast<double>(i);
  }
  if (idx.size() % 3) Fail(what + " index count is not a multiple of 3", path);
  const long long nf = static_cast<long long>(idx.size() / 3);
  const long long f0 = mesh->F.rows();
  if (f0 + nf > kGltfMaxTriangles) Fail("the mesh has over " + std::to_string(kGltfMaxTriangles) + " triangles", path);
  mesh->F.conservativeResize(f0 + nf, 3);
  for (long long f = 0; f < nf; ++f)
    for (int c = 0; c < 3; ++c) {
      const double v = idx[3 * f + c];
      if (v >= static_cast<double>(nv))
        Fail(what + " index " + std::to_string(static_cast<long long>(v)) + " is out of range (" +
                 std::to_string(nv) + " vertices)", path);
      mesh->F(f0 + f, c) = range->first_vertex + static_cast<int>(v);
    }
}

}  // namespace

bool IsGltfPath(const std::string& path) { return FormatFromPath(path) == MeshFormat::kGltf; }

namespace {

// The mesh instance at `node` as the face: s->face and s->mesh.
void ReadNodeMesh(const tinygltf::Model& m, int node, const ReadMeshOptions& options,
                  const std::string& path, GltfScene* s) {
  GltfFaceMesh& face = s->face;
  face = GltfFaceMesh();
  s->mesh = Mesh();
  face.node = node;
  face.mesh = m.nodes[face.node].mesh;
  face.node_name = m.nodes[face.node].name;
  face.mesh_name = m.meshes[face.mesh].name;
  face.world = s->node_world[face.node];
  face.mm_per_unit = options.gltf_mm_per_unit * options.scale;
  const auto& prims = m.meshes[face.mesh].primitives;
  if (prims.empty() || static_cast<int>(prims.size()) > kGltfMaxPrimitives)
    Fail("mesh '" + PrintableName(face.mesh_name) + "' has " + std::to_string(prims.size()) +
             " primitives (1.." + std::to_string(kGltfMaxPrimitives) + " allowed)", path);
  face.existing_targets = static_cast<int>(prims[0].targets.size());
  std::vector<double> uv;
  bool all_uvs = true;
  std::map<int, GltfPrimitiveRange> by_position;
  for (int p = 0; p < static_cast<int>(prims.size()); ++p) {
    if (static_cast<int>(prims[p].targets.size()) != face.existing_targets)
      Fail("the primitives of mesh '" + PrintableName(face.mesh_name) +
               "' have different morph target counts", path);
    face.primitives.emplace_back();
    AddPrimitive(m, prims[p], p, face.world, face.mm_per_unit, path, &s->mesh, &uv, &all_uvs,
                 &face.primitives.back(), &by_position);
  }
  Mesh& mesh = s->mesh;
  if (mesh.V.rows() == 0) Fail("mesh has no vertices", path, "give a file that contains a mesh");
  face.joined_vertices = static_cast<int>(mesh.V.rows());
  const RowMatrixX3i corners = mesh.F;  // joined (unwelded) vertex per corner
  if (options.gltf_weld) {
    std::vector<int> primitive_of(face.joined_vertices, 0);
    for (const GltfPrimitiveRange& r : face.primitives)
      if (!r.shared)
        for (int i = 0; i < r.num_vertices; ++i) primitive_of[r.first_vertex + i] = r.primitive;
    WeldCoincident(&mesh, primitive_of, all_uvs ? uv : std::vector<double>(), &face.vertex_of);
  }
  if (all_uvs && static_cast<long long>(uv.size()) == 2 * face.joined_vertices) {
    mesh.UV = Eigen::Map<const RowMatrixX2d>(uv.data(), face.joined_vertices, 2);
    mesh.FUV = corners;
    if (options.load_texture)
      for (const auto& prim : prims) {
        mesh.texture = DecodeTexture(m, prim.material, path, &mesh.texture_path);
        if (!mesh.texture.empty()) break;
      }
  }
  ValidateMesh(mesh, path);
}

}  // namespace

GltfScene ReadGltfScene(const std::string& path, const ReadMeshOptions& options) {
  if (!options.Check()) Fail("invalid mesh read options", path, "fix the options");
  const tinygltf::Model m = LoadModel(path, options.max_bytes);
  GltfScene s;
  WalkScene(m, path, &s);
  int node = PickNode(m, s, options.gltf_mesh, path, &s.candidates);
  if (options.gltf_node >= 0) {
    node = options.gltf_node;
  } else if (options.gltf_mesh.empty() && options.gltf_face_picker && s.candidates.size() > 1) {
    ReadMeshOptions plain = options;
    plain.gltf_face_picker = nullptr;
    node = options.gltf_face_picker(path, plain);
  }
  ReadNodeMesh(m, CheckedInstance(m, s, node, path), options, path, &s);
  return s;
}

std::vector<GltfInstance> ReadGltfInstances(const std::string& path, const ReadMeshOptions& options) {
  if (!options.Check()) Fail("invalid mesh read options", path, "fix the options");
  const tinygltf::Model m = LoadModel(path, options.max_bytes);
  GltfScene s;
  WalkScene(m, path, &s);
  ReadMeshOptions geometry = options;
  geometry.load_texture = false;
  std::vector<GltfInstance> out;
  for (int n = 0; n < static_cast<int>(m.nodes.size()); ++n) {
    if (m.nodes[n].mesh < 0 || s.node_parent[n] == -2) continue;
    ReadNodeMesh(m, CheckedInstance(m, s, n, path), geometry, path, &s);
    out.push_back({n, s.face.node_name, s.face.mesh_name, std::move(s.mesh)});
  }
  if (out.empty()) Fail("the glTF has no mesh", path, "give a file that contains a mesh");
  return out;
}

std::vector<double> ReadGltfScalars(const std::string& path, const ReadMeshOptions& options,
                                    int index) {
  const tinygltf::Model m = LoadModel(path, options.max_bytes);
  return ReadAccessor(m, index, TINYGLTF_TYPE_SCALAR,
                      {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                       TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                      kGltfMaxVertices, "animation output", path);
}

std::vector<std::vector<double>> ReadGltfAccessors(const std::string& path,
                                                   const ReadMeshOptions& options,
                                                   const std::vector<std::pair<int, int>>& wanted) {
  const tinygltf::Model m = LoadModel(path, options.max_bytes);
  std::vector<std::vector<double>> out;
  for (const auto& [index, comps] : wanted) {
    const int type = comps == 1    ? TINYGLTF_TYPE_SCALAR
                     : comps == 2  ? TINYGLTF_TYPE_VEC2
                     : comps == 3  ? TINYGLTF_TYPE_VEC3
                     : comps == 4  ? TINYGLTF_TYPE_VEC4
                     : comps == 16 ? TINYGLTF_TYPE_MAT4
                                   : -1;
    if (type < 0) throw InvalidInput("ReadGltfAccessors: unsupported component count");
    out.push_back(ReadAccessor(m, index, type,
                               {TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT},
                               kGltfMaxVertices, "accessor", path));
  }
  return out;
}

}  // namespace facerig
