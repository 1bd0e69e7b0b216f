#include "capture/fix_nonmanifold.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <unordered_map>

#include "capture/mesh_edit.h"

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

// (edge key, face) for every face edge, sorted by key: faces of an edge are contiguous.
std::vector<std::pair<std::uint64_t, int>> SortedEdgeFaces(const Mesh& mesh) {
  std::vector<std::pair<std::uint64_t, int>> ef;
  ef.reserve(static_cast<size_t>(mesh.num_faces()) * 3);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) ef.push_back({EdgeKey(mesh.F(f, k), mesh.F(f, (k + 1) % 3)), f});
  std::sort(ef.begin(), ef.end());
  return ef;
}

// True when face f traverses a -> b (in its own vertex order).
bool HasDirected(const Mesh& mesh, int f, int a, int b) {
  for (int k = 0; k < 3; ++k)
    if (mesh.F(f, k) == a && mesh.F(f, (k + 1) % 3) == b) return true;
  return false;
}

void FlipFace(Mesh& mesh, int f) {
  std::swap(mesh.F(f, 1), mesh.F(f, 2));
  if (mesh.FUV.rows() == mesh.F.rows()) std::swap(mesh.FUV(f, 1), mesh.FUV(f, 2));
}

}  // namespace

DegenerateFacesResult RemoveDegenerateFaces(Mesh& mesh, double min_area_mm2,
                                            std::vector<int>* merged_into) {
  DegenerateFacesResult result;
  const int nv = mesh.num_vertices();
  std::vector<int> rep(nv);
  std::iota(rep.begin(), rep.end(), 0);
  auto find = [&rep](int x) {
    while (rep[x] != x) x = rep[x] = rep[rep[x]];
    return x;
  };
  for (int pass = 0; pass < 3; ++pass) {
    bool merged_any = false;
    std::vector<bool> remove(mesh.num_faces(), false);
    for (int f = 0; f < mesh.num_faces(); ++f) {
      int idx[3];
      for (int k = 0; k < 3; ++k) idx[k] = find(mesh.F(f, k));
      if (idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2]) {
        remove[f] = true;
        continue;
      }
      const Eigen::Vector3d p[3] = {mesh.V.row(idx[0]), mesh.V.row(idx[1]), mesh.V.row(idx[2])};
      const double area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).norm();
      double len[3], longest = 0;
      int shortest = 0;
      for (int k = 0; k < 3; ++k) {
        len[k] = (p[(k + 1) % 3] - p[k]).norm();
        longest = std::max(longest, len[k]);
        if (len[k] < len[shortest]) shortest = k;
      }
      if (area < min_area_mm2 || area < 1e-10 * longest * longest) {
        // Collapse the shortest edge: merge its second vertex into its first.
        const int a = idx[shortest], b = idx[(shortest + 1) % 3];
        rep[std::max(a, b)] = std::min(a, b);
        ++result.vertices_merged;
        merged_any = true;
        remove[f] = true;
      }
    }
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) mesh.F(f, k) = find(mesh.F(f, k));
    // Faces that collapsed with the merge (neighbours across the collapsed edge).
    for (int f = 0; f < mesh.num_faces(); ++f) {
      const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
      if (a == b || b == c || a == c) remove[f] = true;
    }
    result.degenerate_faces_removed += RemoveFaces(mesh, remove);
    if (!merged_any) break;
  }

  // Duplicates: sort faces by their sorted vertex triple; equal triples are adjacent, the
  // earliest face (lowest index) of each run is kept.
  std::vector<std::pair<std::array<int, 3>, int>> keys(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    std::array<int, 3> t{mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
    std::sort(t.begin(), t.end());
    keys[f] = {t, f};
  }
  std::sort(keys.begin(), keys.end());
  std::vector<bool> remove(mesh.num_faces(), false);
  for (size_t i = 1; i < keys.size(); ++i)
    if (keys[i].first == keys[i - 1].first) remove[keys[i].second] = true;
  result.duplicate_faces_removed = RemoveFaces(mesh, remove);

  if (merged_into) {
    merged_into->assign(nv, -1);
    for (int v = 0; v < nv; ++v)
      if (find(v) != v) (*merged_into)[v] = find(v);
  }
  return result;
}

int SplitNonManifoldVertices(Mesh& mesh, std::vector<int>* split_from, int* vertices_added) {
  const Adjacency vf = VertexFaces(mesh);
  const int nv = mesh.num_vertices();
  int found = 0, added = 0;
  std::vector<std::pair<int, int>> around;  // (other vertex, local face index)
  for (int v = 0; v < nv; ++v) {
    const int n = vf.size(v);
    if (n < 2) continue;
    const int* faces = vf.begin(v);
    around.clear();
    for (int i = 0; i < n; ++i) {
      const int f = faces[i];
      for (int k = 0; k < 3; ++k)
        if (mesh.F(f, k) != v) around.push_back({mesh.F(f, k), i});
    }
    std::sort(around.begin(), around.end());
    UnionFind uf(n);
    for (size_t i = 1; i < around.size(); ++i)
      if (around[i].first == around[i - 1].first) uf.Unite(around[i].second, around[i - 1].second);
    std::vector<int> fan_size(n, 0);
    int fans = 0;
    for (int i = 0; i < n; ++i)
      if (fan_size[uf.Find(i)]++ == 0) ++fans;
    if (fans < 2) continue;
    ++found;
    const int keep =
        static_cast<int>(std::max_element(fan_size.begin(), fan_size.end()) - fan_size.begin());
    std::vector<int> copy_of_root(n, -1);
    for (int i = 0; i < n; ++i) {
      const int root = uf.Find(i);
      if (root == keep) continue;
      if (copy_of_root[root] < 0) {
        copy_of_root[root] = DuplicateVertex(mesh, v);
        if (split_from) split_from->push_back(v);
        ++added;
      }
      const int f = faces[i];
      for (int k = 0; k < 3; ++k)
        if (mesh.F(f, k) == v) mesh.F(f, k) = copy_of_root[root];
    }
  }
  if (vertices_added) *vertices_added += added;
  return found;
}

NonManifoldResult FixNonManifold(Mesh& mesh, std::vector<int>* split_from) {
  NonManifoldResult result;
  const int nf = mesh.num_faces();
  std::vector<bool> remove(nf, false);
  {
    const auto ef = SortedEdgeFaces(mesh);
    // Manifold patches: faces joined across edges with exactly two faces.
    UnionFind patches(nf);
    std::vector<std::pair<size_t, size_t>> nonmanifold;  // ranges in ef
    for (size_t i = 0; i < ef.size();) {
      size_t j = i;
      while (j < ef.size() && ef[j].first == ef[i].first) ++j;
      if (j - i == 2) patches.Unite(ef[i].second, ef[i + 1].second);
      if (j - i > 2) nonmanifold.push_back({i, j});
      i = j;
    }
    result.nonmanifold_edges = static_cast<int>(nonmanifold.size());
    std::vector<int> patch_size(nf, 0);
    for (int f = 0; f < nf; ++f) ++patch_size[patches.Find(f)];
    for (const auto& [i, j] : nonmanifold) {
      std::vector<int> faces;
      for (size_t k = i; k < j; ++k)
        if (!remove[ef[k].second]) faces.push_back(ef[k].second);
      if (faces.size() <= 2) continue;
      std::stable_sort(faces.begin(), faces.end(), [&](int a, int b) {
        return patch_size[patches.Find(a)] > patch_size[patches.Find(b)];
      });
      const int a = static_cast<int>(ef[i].first >> 32);
      const int b = static_cast<int>(ef[i].first & 0xffffffffu);
      const int first = faces[0];
      const bool first_ab = HasDirected(mesh, first, a, b);
      int second = -1;
      for (size_t k = 1; k < faces.size() && second < 0; ++k)
        if (HasDirected(mesh, faces[k], a, b) != first_ab) second = faces[k];
      if (second < 0) second = faces[1];
      for (int f : faces)
        if (f != first && f != second) remove[f] = true;
    }
  }
  result.faces_removed += RemoveFaces(mesh, remove);

  // Consistent orientation: breadth-first over manifold edges.
  {
    const int n = mesh.num_faces();
    const auto ef = SortedEdgeFaces(mesh);
    // Face -> neighbours across manifold edges.
    std::vector<std::array<int, 3>> nbr(n, {-1, -1, -1});
    for (size_t i = 0; i + 1 < ef.size(); ++i) {
      if (ef[i].first != ef[i + 1].first) continue;
      if (i + 2 < ef.size() && ef[i + 2].first == ef[i].first) continue;
      if (i > 0 && ef[i - 1].first == ef[i].first) continue;
      const int f = ef[i].second, g = ef[i + 1].second;
      const int a = static_cast<int>(ef[i].first >> 32);
      const int b = static_cast<int>(ef[i].first & 0xffffffffu);
      for (int k = 0; k < 3; ++k) {
        const int u = mesh.F(f, k), w = mesh.F(f, (k + 1) % 3);
        if ((u == a && w == b) || (u == b && w == a)) nbr[f][k] = g;
        const int u2 = mesh.F(g, k), w2 = mesh.F(g, (k + 1) % 3);
        if ((u2 == a && w2 == b) || (u2 == b && w2 == a)) nbr[g][k] = f;
      }
    }
    std::vector<int> flip(n, -1);  // -1 unvisited, 0 keep, 1 flip
    std::vector<bool> conflict(n, false);
    std::vector<int> queue, component;
    for (int seed = 0; seed < n; ++seed) {
      if (flip[seed] >= 0) continue;
      component.clear();
      queue.assign(1, seed);
      flip[seed] = 0;
      for (size_t q = 0; q < queue.size(); ++q) {
        const int f = queue[q];
        component.push_back(f);
        for (int k = 0; k < 3; ++k) {
          const int g = nbr[f][k];
          if (g < 0 || conflict[g]) continue;
          const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
          // Consistent neighbours traverse the shared edge in opposite directions.
          const int want = flip[f] ^ (HasDirected(mesh, g, a, b) ? 1 : 0);
          if (flip[g] < 0) {
            flip[g] = want;
            queue.push_back(g);
          } else if (flip[g] != want) {
            conflict[g] = true;  // non-orientable here: drop the face
          }
        }
      }
      int flips = 0;
      for (int f : component) flips += flip[f];
      if (2 * flips > static_cast<int>(component.size()))
        for (int f : component) flip[f] ^= 1;
    }
    std::vector<bool> drop(n, false);
    for (int f = 0; f < n; ++f) {
      if (conflict[f]) {
        drop[f] = true;
      } else if (flip[f] == 1) {
        FlipFace(mesh, f);
        ++result.faces_flipped;
      }
    }
    result.faces_removed += RemoveFaces(mesh, drop);
  }

  result.nonmanifold_vertices = SplitNonManifoldVertices(mesh, split_from, &result.vertices_added);
  return result;
}

}  // namespace facerig
