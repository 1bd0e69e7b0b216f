#include "core/topology.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <numeric>
#include <unordered_map>
#include <unordered_set>

namespace facerig {
namespace {

struct UnionFind {
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Unite(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  std::vector<int> parent;
};

uint64_t EdgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<uint64_t>(static_cast<uint32_t>(a)) << 32) | static_cast<uint32_t>(b);
}

bool IsDegenerate(const Mesh& mesh, int f) {
  const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
  if (a == b || b == c || a == c) return true;
  const Eigen::Vector3d pa = mesh.V.row(a), pb = mesh.V.row(b), pc = mesh.V.row(c);
  return 0.5 * (pb - pa).cross(pc - pa).norm() < 1e-12;
}

// Undirected edge -> number of incident faces; faces with a repeated vertex index have no
// proper edges and are skipped.
std::unordered_map<uint64_t, int> EdgeFaceCounts(const Mesh& mesh) {
  std::unordered_map<uint64_t, int> counts;
  counts.reserve(static_cast<size_t>(mesh.num_faces()) * 2);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    if (a == b || b == c || a == c) continue;
    ++counts[EdgeKey(a, b)];
    ++counts[EdgeKey(b, c)];
    ++counts[EdgeKey(c, a)];
  }
  return counts;
}

}  // namespace

std::vector<int> FaceComponents(const Mesh& mesh, std::vector<int>* sizes) {
  UnionFind uf(mesh.num_vertices());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    uf.Unite(mesh.F(f, 0), mesh.F(f, 1));
    uf.Unite(mesh.F(f, 0), mesh.F(f, 2));
  }
  std::vector<int> label_of_root(mesh.num_vertices(), -1);
  std::vector<int> labels(mesh.num_faces());
  std::vector<int> counts;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const int r = uf.Find(mesh.F(f, 0));
    if (label_of_root[r] < 0) {
      label_of_root[r] = static_cast<int>(counts.size());
      counts.push_back(0);
    }
    labels[f] = label_of_root[r];
    ++counts[labels[f]];
  }
  if (sizes) *sizes = counts;
  return labels;
}

std::vector<std::vector<int>> BoundaryLoops(const Mesh& mesh) {
  const auto counts = EdgeFaceCounts(mesh);
  // Directed boundary halfedges a->b (face orientation); next is looked up by start vertex.
  std::unordered_multimap<int, int> next;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (mesh.F(f, 0) == mesh.F(f, 1) || mesh.F(f, 1) == mesh.F(f, 2) || mesh.F(f, 0) == mesh.F(f, 2))
      continue;
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      const auto it = counts.find(EdgeKey(a, b));
      if (it != counts.end() && it->second == 1) next.emplace(a, b);
    }
  }
  std::vector<std::vector<int>> loops;
  while (!next.empty()) {
    auto it = next.begin();
    const int start = it->first;
    std::vector<int> loop{start};
    int cur = it->second;
    next.erase(it);
    while (cur != start) {
      auto nit = next.find(cur);
      if (nit == next.end()) break;  // open chain at a non-manifold vertex
      loop.push_back(cur);
      cur = nit->second;
      next.erase(nit);
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

TopologyStats ComputeTopologyStats(const Mesh& mesh) {
  TopologyStats s;
  s.vertices = mesh.num_vertices();
  s.faces = mesh.num_faces();
  if (s.vertices > 0) {
    s.bbox_min = mesh.V.colwise().minCoeff().transpose();
    s.bbox_max = mesh.V.colwise().maxCoeff().transpose();
  }
  std::vector<int> sizes;
  FaceComponents(mesh, &sizes);
  s.components = static_cast<int>(sizes.size());

  std::vector<char> used(s.vertices, 0);
  for (int f = 0; f < s.faces; ++f)
    for (int k = 0; k < 3; ++k) used[mesh.F(f, k)] = 1;
  s.isolated_vertices = static_cast<int>(std::count(used.begin(), used.end(), 0));

  const auto counts = EdgeFaceCounts(mesh);
  s.edges = static_cast<int>(counts.size());
  for (const auto& [key, n] : counts) {
    if (n == 1) ++s.boundary_edges;
    if (n > 2) ++s.nonmanifold_edges;
  }
  {
    // Boundary loops: connected components of the boundary-edge graph.
    UnionFind uf(s.vertices);
    std::vector<char> on_boundary(s.vertices, 0);
    for (const auto& [key, n] : counts) {
      if (n != 1) continue;
      const int a = static_cast<int>(key >> 32), b = static_cast<int>(key & 0xffffffffu);
      uf.Unite(a, b);
      on_boundary[a] = on_boundary[b] = 1;
    }
    for (int v = 0; v < s.vertices; ++v)
      if (on_boundary[v] && uf.Find(v) == v) ++s.boundary_loops;
  }

  // Non-manifold vertices: the faces around a vertex must form a single fan, i.e. be
  // connected through the edges incident to that vertex.
  {
    std::vector<std::vector<std::pair<int, int>>> around(s.vertices);  // (other vertex, face)
    for (int f = 0; f < s.faces; ++f) {
      const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
      if (a == b || b == c || a == c) continue;
      around[a].push_back({b, f});
      around[a].push_back({c, f});
      around[b].push_back({c, f});
      around[b].push_back({a, f});
      around[c].push_back({a, f});
      around[c].push_back({b, f});
    }
    for (int v = 0; v < s.vertices; ++v) {
      auto& list = around[v];
      if (list.size() <= 2) continue;
      std::vector<int> faces;
      for (const auto& p : list) faces.push_back(p.second);
      std::sort(faces.begin(), faces.end());
      faces.erase(std::unique(faces.begin(), faces.end()), faces.end());
      UnionFind uf(static_cast<int>(faces.size()));
      auto local = [&](int f) {
        return static_cast<int>(std::lower_bound(faces.begin(), faces.end(), f) - faces.begin());
      };
      std::sort(list.begin(), list.end());
      for (size_t i = 1; i < list.size(); ++i)
        if (list[i].first == list[i - 1].first) uf.Unite(local(list[i].second), local(list[i - 1].second));
      int fans = 0;
      for (int i = 0; i < static_cast<int>(faces.size()); ++i)
        if (uf.Find(i) == i) ++fans;
      if (fans > 1) ++s.nonmanifold_vertices;
    }
  }

  std::unordered_set<std::string> seen;
  for (int f = 0; f < s.faces; ++f) {
    if (IsDegenerate(mesh, f)) ++s.degenerate_faces;
    std::array<int, 3> t{mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
    std::sort(t.begin(), t.end());
    const std::string key(reinterpret_cast<const char*>(t.data()), sizeof(t));
    if (!seen.insert(key).second) ++s.duplicate_faces;
  }
  return s;
}

nlohmann::json ToJson(const TopologyStats& s) {
  nlohmann::json j;
  j["vertices"] = s.vertices;
  j["faces"] = s.faces;
  j["edges"] = s.edges;
  j["components"] = s.components;
  j["isolated_vertices"] = s.isolated_vertices;
  j["boundary_loops"] = s.boundary_loops;
  j["boundary_edges"] = s.boundary_edges;
  j["nonmanifold_edges"] = s.nonmanifold_edges;
  j["nonmanifold_vertices"] = s.nonmanifold_vertices;
  j["degenerate_faces"] = s.degenerate_faces;
  j["duplicate_faces"] = s.duplicate_faces;
  j["bbox_min_mm"] = {s.bbox_min.x(), s.bbox_min.y(), s.bbox_min.z()};
  j["bbox_max_mm"] = {s.bbox_max.x(), s.bbox_max.y(), s.bbox_max.z()};
  return j;
}

}  // namespace facerig
