#include "capture/mesh_edit.h"

#include <algorithm>
#include <unordered_map>

namespace facerig {

int RemoveFaces(Mesh& mesh, const std::vector<bool>& remove) {
  const bool uvs = mesh.FUV.rows() == mesh.F.rows();
  int out = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (remove[f]) continue;
    if (out != f) {
      mesh.F.row(out) = mesh.F.row(f);
      if (uvs) mesh.FUV.row(out) = mesh.FUV.row(f);
    }
    ++out;
  }
  const int removed = mesh.num_faces() - out;
  mesh.F.conservativeResize(out, 3);
  if (uvs) mesh.FUV.conservativeResize(out, 3);
  return removed;
}

int DuplicateVertex(Mesh& mesh, int v) {
  const int n = mesh.num_vertices();
  const bool colors = mesh.has_colors(), normals = mesh.has_normals();
  mesh.V.conservativeResize(n + 1, 3);
  mesh.V.row(n) = mesh.V.row(v);
  if (colors) {
    mesh.C.conservativeResize(n + 1, 3);
    mesh.C.row(n) = mesh.C.row(v);
  }
  if (normals) {
    mesh.N.conservativeResize(n + 1, 3);
    mesh.N.row(n) = mesh.N.row(v);
  }
  return n;
}

std::vector<int> RemoveUnreferencedVertices(Mesh& mesh) {
  const int nv = mesh.num_vertices();
  std::vector<int> new_from_old(nv, -1);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) new_from_old[mesh.F(f, k)] = 0;
  const bool colors = mesh.has_colors(), normals = mesh.has_normals();
  int out = 0;
  for (int v = 0; v < nv; ++v) {
    if (new_from_old[v] < 0) continue;
    new_from_old[v] = out;
    if (out != v) {
      mesh.V.row(out) = mesh.V.row(v);
      if (colors) mesh.C.row(out) = mesh.C.row(v);
      if (normals) mesh.N.row(out) = mesh.N.row(v);
    }
    ++out;
  }
  mesh.V.conservativeResize(out, 3);
  if (colors) mesh.C.conservativeResize(out, 3);
  if (normals) mesh.N.conservativeResize(out, 3);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) mesh.F(f, k) = new_from_old[mesh.F(f, k)];
  return new_from_old;
}

double MedianEdgeLength(const Mesh& mesh) {
  std::vector<double> lengths;
  lengths.reserve(static_cast<size_t>(mesh.num_faces()) * 3);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      lengths.push_back((mesh.V.row(mesh.F(f, k)) - mesh.V.row(mesh.F(f, (k + 1) % 3))).norm());
  if (lengths.empty()) return 0.0;
  auto mid = lengths.begin() + lengths.size() / 2;
  std::nth_element(lengths.begin(), mid, lengths.end());
  return *mid;
}

Eigen::Vector3d TriangleNormal(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                               const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

std::vector<char> BoundaryVertices(const Mesh& mesh) {
  std::unordered_map<std::uint64_t, int> count;
  count.reserve(static_cast<size_t>(mesh.num_faces()) * 2);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) ++count[EdgeKey(mesh.F(f, k), mesh.F(f, (k + 1) % 3))];
  std::vector<char> boundary(mesh.num_vertices(), 0);
  for (const auto& [key, n] : count) {
    if (n != 1) continue;
    boundary[static_cast<int>(key >> 32)] = 1;
    boundary[static_cast<int>(key & 0xffffffffu)] = 1;
  }
  return boundary;
}

}  // namespace facerig
