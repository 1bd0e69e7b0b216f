#include "capture/fill_holes.h"

#include <Eigen/Geometry>
#include <Eigen/Sparse>
#include <Eigen/SparseLU>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "capture/mesh_edit.h"
#include "core/errors.h"
#include "core/topology.h"

namespace facerig {

bool FillHolesOptions::Check() const {
  return max_hole_edges >= 3 && max_hole_edges <= 1000 && std::isfinite(max_hole_diameter_mm) &&
         max_hole_diameter_mm >= 0;
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Liepa's weight: largest dihedral angle first, then area.
struct Weight {
  double angle = kInf;
  double area = kInf;
  bool operator<(const Weight& o) const {
    return angle < o.angle || (angle == o.angle && area < o.area);
  }
  bool valid() const { return angle < kInf; }
};

double Angle(const Eigen::Vector3d& n1, const Eigen::Vector3d& n2) {
  return std::acos(std::clamp(n1.dot(n2), -1.0, 1.0));
}

// Shared per-call data about the mesh before filling.
struct MeshInfo {
  // Edge -> (number of faces, a face) for every edge.
  std::unordered_map<std::uint64_t, std::pair<int, int>> edges;
  Adjacency neighbors;
  bool HasEdge(int a, int b) const { return edges.count(EdgeKey(a, b)) > 0; }
  // Unit normal of the mesh face on the boundary edge (a, b).
  Eigen::Vector3d BoundaryFaceNormal(const Mesh& mesh, int a, int b) const {
    const auto it = edges.find(EdgeKey(a, b));
    if (it == edges.end()) return Eigen::Vector3d::Zero();
    const int f = it->second.second;
    return TriangleNormal(mesh.V.row(mesh.F(f, 0)), mesh.V.row(mesh.F(f, 1)),
                          mesh.V.row(mesh.F(f, 2)));
  }
};

using Tri = std::array<int, 3>;

// Minimum-weight triangulation of the loop; triangles in local loop indices, oriented to
// continue the surrounding faces. Empty if every triangulation needs an existing edge.
std::vector<Tri> Triangulate(const Mesh& mesh, const MeshInfo& info, const std::vector<int>& loop) {
  const int n = static_cast<int>(loop.size());
  std::vector<Eigen::Vector3d> p(n);
  for (int i = 0; i < n; ++i) p[i] = mesh.V.row(loop[i]);
  std::vector<Eigen::Vector3d> rim(n);  // normal of the mesh face on edge (i, i+1)
  for (int i = 0; i < n; ++i) rim[i] = info.BoundaryFaceNormal(mesh, loop[i], loop[(i + 1) % n]);
  std::vector<Weight> w(static_cast<size_t>(n) * n);
  std::vector<int> lambda(static_cast<size_t>(n) * n, -1);
  auto W = [&](int i, int k) -> Weight& { return w[static_cast<size_t>(i) * n + k]; };
  auto L = [&](int i, int k) -> int& { return lambda[static_cast<size_t>(i) * n + k]; };
  // New triangle (i, m, k) is stored as (k, m, i) so it traverses rim edges backwards.
  auto normal = [&](int i, int m, int k) { return TriangleNormal(p[k], p[m], p[i]); };
  for (int i = 0; i + 1 < n; ++i) W(i, i + 1) = Weight{0, 0};
  for (int len = 2; len < n; ++len) {
    for (int i = 0; i + len < n; ++i) {
      const int k = i + len;
      if (!(i == 0 && k == n - 1) && info.HasEdge(loop[i], loop[k])) continue;
      Weight best;
      int best_m = -1;
      for (int m = i + 1; m < k; ++m) {
        const Weight& a = W(i, m);
        const Weight& b = W(m, k);
        if (!a.valid() || !b.valid()) continue;
        // No zero-area triangles (a rim that touches itself at a split vertex has two
        // vertices at one position).
        const double area = 0.5 * (p[m] - p[i]).cross(p[k] - p[i]).norm();
        const double longest = std::max({(p[m] - p[i]).squaredNorm(), (p[k] - p[i]).squaredNorm(),
                                         (p[k] - p[m]).squaredNorm()});
        if (area < 1e-12 || area < 1e-8 * longest) continue;
        const Eigen::Vector3d nt = normal(i, m, k);
        double angle = std::max(a.angle, b.angle);
        angle = std::max(angle, Angle(nt, m == i + 1 ? rim[i] : normal(i, L(i, m), m)));
        angle = std::max(angle, Angle(nt, k == m + 1 ? rim[m] : normal(m, L(m, k), k)));
        if (i == 0 && k == n - 1) angle = std::max(angle, Angle(nt, rim[n - 1]));
        const Weight total{angle, a.area + b.area + area};
        if (total < best) {
          best = total;
          best_m = m;
        }
      }
      W(i, k) = best;
      L(i, k) = best_m;
    }
  }
  std::vector<Tri> tris;
  if (!W(0, n - 1).valid()) return tris;
  std::vector<std::pair<int, int>> stack{{0, n - 1}};
  while (!stack.empty()) {
    const auto [i, k] = stack.back();
    stack.pop_back();
    if (k - i < 2) continue;
    const int m = L(i, k);
    tris.push_back({k, m, i});
    stack.push_back({i, m});
    stack.push_back({m, k});
  }
  return tris;
}

// Liepa's refinement on a local patch: vertices 0..n-1 are the loop, new ones follow.
class Patch {
 public:
  Patch(const Mesh& mesh, const MeshInfo& info, const std::vector<int>& loop, std::vector<Tri> tris)
      : mesh_(mesh), info_(info), loop_(loop), tris_(std::move(tris)) {
    const int n = static_cast<int>(loop.size());
    for (int i = 0; i < n; ++i) {
      const int v = loop[i];
      pos_.push_back(mesh.V.row(v));
      double sum = 0;
      for (const int* u = info.neighbors.begin(v); u != info.neighbors.end(v); ++u)
        sum += (mesh.V.row(*u) - mesh.V.row(v)).norm();
      const int deg = info.neighbors.size(v);
      sigma_.push_back(deg > 0 ? sum / deg : 0.0);
    }
    for (int t = 0; t < static_cast<int>(tris_.size()); ++t)
      for (int k = 0; k < 3; ++k) AddEdgeTri(tris_[t][k], tris_[t][(k + 1) % 3], t);
  }

  void Refine() {
    const double alpha = std::sqrt(2.0);
    const size_t max_vertices = 50 * loop_.size() + 1000;
    for (int pass = 0; pass < 100 && pos_.size() < max_vertices; ++pass) {
      bool split = false;
      const int count = static_cast<int>(tris_.size());
      for (int t = 0; t < count; ++t) {
        const Tri tri = tris_[t];
        const Eigen::Vector3d c = (pos_[tri[0]] + pos_[tri[1]] + pos_[tri[2]]) / 3.0;
        const double sc = (sigma_[tri[0]] + sigma_[tri[1]] + sigma_[tri[2]]) / 3.0;
        bool ok = true;
        for (int k = 0; k < 3 && ok; ++k) {
          const double d = alpha * (c - pos_[tri[k]]).norm();
          ok = d > sc && d > sigma_[tri[k]];
        }
        if (!ok) continue;
        Split(t, c, sc);
        split = true;
        Relax(tri[0], tri[1]);
        Relax(tri[1], tri[2]);
        Relax(tri[2], tri[0]);
      }
      if (!split) break;
      for (int sweep = 0; sweep < 20; ++sweep) {
        bool flipped = false;
        std::vector<std::uint64_t> keys;
        keys.reserve(edges_.size());
        for (const auto& [key, ts] : edges_) keys.push_back(key);
        for (const auto key : keys)
          flipped |= Relax(static_cast<int>(key >> 32), static_cast<int>(key & 0xffffffffu));
        if (!flipped) break;
      }
    }
  }

  const std::vector<Tri>& tris() const { return tris_; }
  const std::vector<Eigen::Vector3d>& positions() const { return pos_; }

 private:
  void AddEdgeTri(int a, int b, int t) {
    auto& slot = edges_.try_emplace(EdgeKey(a, b), std::array<int, 2>{-1, -1}).first->second;
    (slot[0] < 0 ? slot[0] : slot[1]) = t;
  }
  void ReplaceEdgeTri(int a, int b, int from, int to) {
    auto& slot = edges_.at(EdgeKey(a, b));
    (slot[0] == from ? slot[0] : slot[1]) = to;
  }
  int Global(int local) const { return local < static_cast<int>(loop_.size()) ? loop_[local] : -1; }

  void Split(int t, const Eigen::Vector3d& c, double sc) {
    const int x = static_cast<int>(pos_.size());
    pos_.push_back(c);
    sigma_.push_back(sc);
    const Tri tri = tris_[t];
    const int a = tri[0], b = tri[1], cc = tri[2];
    const int t1 = static_cast<int>(tris_.size()), t2 = t1 + 1;
    tris_[t] = {a, b, x};
    tris_.push_back({b, cc, x});
    tris_.push_back({cc, a, x});
    ReplaceEdgeTri(b, cc, t, t1);
    ReplaceEdgeTri(cc, a, t, t2);
    AddEdgeTri(a, x, t);
    AddEdgeTri(a, x, t2);
    AddEdgeTri(b, x, t);
    AddEdgeTri(b, x, t1);
    AddEdgeTri(cc, x, t1);
    AddEdgeTri(cc, x, t2);
  }

  static double CornerAngle(const Eigen::Vector3d& at, const Eigen::Vector3d& p,
                            const Eigen::Vector3d& q) {
    const Eigen::Vector3d u = p - at, v = q - at;
    return std::atan2(u.cross(v).norm(), u.dot(v));
  }

  // Swaps edge (a, b) when it is not locally Delaunay; returns whether it did.
  bool Relax(int a, int b) {
    const auto it = edges_.find(EdgeKey(a, b));
    if (it == edges_.end() || it->second[0] < 0 || it->second[1] < 0) return false;
    int t0 = it->second[0], t1 = it->second[1];
    // Orient: t0 = (a, b, c), t1 = (b, a, d).
    auto rotate_to = [&](int t, int first) {
      Tri tri = tris_[t];
      for (int r = 0; r < 2 && tri[0] != first; ++r) tri = {tri[1], tri[2], tri[0]};
      return tri;
    };
    Tri r0 = rotate_to(t0, a);
    if (r0[1] != b) {
      std::swap(t0, t1);
      r0 = rotate_to(t0, a);
    }
    const Tri r1 = rotate_to(t1, b);
    if (r0[0] != a || r0[1] != b || r1[0] != b || r1[1] != a) return false;
    const int c = r0[2], d = r1[2];
    if (c == d || edges_.count(EdgeKey(c, d))) return false;
    const int gc = Global(c), gd = Global(d);
    if (gc >= 0 && gd >= 0 && info_.HasEdge(gc, gd)) return false;
    const double opposite =
        CornerAngle(pos_[c], pos_[a], pos_[b]) + CornerAngle(pos_[d], pos_[a], pos_[b]);
    if (opposite <= M_PI + 1e-9) return false;
    // The swap must not fold the quad: both new triangles keep the old orientation.
    const Eigen::Vector3d n_old =
        (pos_[b] - pos_[a]).cross(pos_[c] - pos_[a]) + (pos_[a] - pos_[b]).cross(pos_[d] - pos_[b]);
    const Eigen::Vector3d n0 = (pos_[d] - pos_[a]).cross(pos_[c] - pos_[a]);
    const Eigen::Vector3d n1 = (pos_[b] - pos_[d]).cross(pos_[c] - pos_[d]);
    if (n0.dot(n_old) <= 0 || n1.dot(n_old) <= 0) return false;
    tris_[t0] = {a, d, c};
    tris_[t1] = {d, b, c};
    edges_.erase(it);
    edges_[EdgeKey(c, d)] = {t0, t1};
    ReplaceEdgeTri(a, d, t1, t0);
    ReplaceEdgeTri(b, c, t0, t1);
    return true;
  }

  const Mesh& mesh_;
  const MeshInfo& info_;
  const std::vector<int>& loop_;
  std::vector<Tri> tris_;
  std::vector<Eigen::Vector3d> pos_;
  std::vector<double> sigma_;
  std::unordered_map<std::uint64_t, std::array<int, 2>> edges_;
};

// Solves L^order x = 0 on the unknown vertices with the rest fixed, column-wise on `values`
// (#V by k). nbr(v) gives the merged neighbourhood of every vertex that appears.
template <typename Neighbors>
bool SolveFairing(int order, const std::vector<int>& unknowns, const Neighbors& nbr,
                  Eigen::MatrixXd& values) {
  const int nu = static_cast<int>(unknowns.size());
  std::unordered_map<int, int> column;
  for (int i = 0; i < nu; ++i) column[unknowns[i]] = i;
  std::vector<Eigen::Triplet<double>> triplets;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(nu, values.cols());
  std::unordered_map<int, double> row;
  auto add_laplacian = [&](int v, double scale) {
    const auto& nv = nbr(v);
    if (nv.empty()) return;
    const double wgt = scale / static_cast<double>(nv.size());
    for (int u : nv) row[u] += wgt;
    row[v] -= scale;
  };
  for (int i = 0; i < nu; ++i) {
    row.clear();
    const int v = unknowns[i];
    if (order == 1) {
      add_laplacian(v, 1.0);
    } else {
      const auto& nv = nbr(v);
      for (int u : nv) add_laplacian(u, 1.0 / static_cast<double>(nv.size()));
      add_laplacian(v, -1.0);
    }
    for (const auto& [u, coef] : row) {
      const auto it = column.find(u);
      if (it != column.end()) {
        triplets.emplace_back(i, it->second, coef);
      } else {
        rhs.row(i) -= coef * values.row(u);
      }
    }
  }
  Eigen::SparseMatrix<double> A(nu, nu);
  A.setFromTriplets(triplets.begin(), triplets.end());
  Eigen::SparseLU<Eigen::SparseMatrix<double>> solver;
  solver.compute(A);
  if (solver.info() != Eigen::Success) return false;
  const Eigen::MatrixXd x = solver.solve(rhs);
  if (solver.info() != Eigen::Success || !x.allFinite()) return false;
  for (int i = 0; i < nu; ++i) values.row(unknowns[i]) = x.row(i);
  return true;
}

}  // namespace

FillHolesResult FillHoles(Mesh& mesh, const FillHolesOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid FillHolesOptions, hole filling; use max_hole_edges in [3, 1000] "
        "and max_hole_diameter_mm >= 0");
  }
  FillHolesResult result;
  if (mesh.num_faces() == 0) return result;
  std::vector<std::vector<int>> loops = BoundaryLoops(mesh);
  if (loops.empty()) return result;

  // The longest loop of each component is its outer border, not a hole, unless it is small
  // next to the component (a closed head scan with only holes): then every loop is a hole.
  const std::vector<int> face_label = FaceComponents(mesh);
  std::vector<int> vertex_label(mesh.num_vertices(), -1);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) vertex_label[mesh.F(f, k)] = face_label[f];
  const int nc =
      face_label.empty() ? 0 : *std::max_element(face_label.begin(), face_label.end()) + 1;
  std::vector<Eigen::AlignedBox3d> comp_box(nc);
  for (int v = 0; v < mesh.num_vertices(); ++v)
    if (vertex_label[v] >= 0) comp_box[vertex_label[v]].extend(mesh.V.row(v).transpose());
  std::vector<double> length(loops.size(), 0.0);
  std::unordered_map<int, int> border_of;  // component -> loop index
  for (size_t l = 0; l < loops.size(); ++l) {
    const auto& loop = loops[l];
    for (size_t i = 0; i < loop.size(); ++i)
      length[l] += (mesh.V.row(loop[i]) - mesh.V.row(loop[(i + 1) % loop.size()])).norm();
    const int comp = vertex_label[loop[0]];
    auto it = border_of.find(comp);
    if (it == border_of.end() || length[l] > length[it->second])
      border_of[comp] = static_cast<int>(l);
  }
  for (auto& [comp, l] : border_of) {
    Eigen::AlignedBox3d box;
    for (int v : loops[l]) box.extend(mesh.V.row(v).transpose());
    if (box.diagonal().norm() < 0.25 * comp_box[comp].diagonal().norm()) l = -1;
  }

  MeshInfo info;
  info.edges.reserve(static_cast<size_t>(mesh.num_faces()) * 2);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      auto& e = info.edges[EdgeKey(mesh.F(f, k), mesh.F(f, (k + 1) % 3))];
      ++e.first;
      e.second = f;
    }
  }
  info.neighbors = VertexNeighbors(mesh);
  const bool colors = mesh.has_colors();
  const bool normals = mesh.has_normals();
  const bool uvs = mesh.has_uvs();
  std::vector<int> uv_of_vertex;
  if (uvs) {
    uv_of_vertex.assign(mesh.num_vertices(), -1);
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) uv_of_vertex[mesh.F(f, k)] = mesh.FUV(f, k);
  }

  for (size_t l = 0; l < loops.size(); ++l) {
    const auto& loop = loops[l];
    if (border_of[vertex_label[loop[0]]] == static_cast<int>(l)) continue;
    ++result.holes_found;
    const int n = static_cast<int>(loop.size());
    bool too_large = n > options.max_hole_edges;
    if (!too_large && options.max_hole_diameter_mm > 0) {
      double diameter = 0;
      for (int i = 0; i < n && !too_large; ++i)
        for (int j = i + 1; j < n; ++j)
          diameter = std::max(diameter, (mesh.V.row(loop[i]) - mesh.V.row(loop[j])).squaredNorm());
      too_large = std::sqrt(diameter) > options.max_hole_diameter_mm;
    }
    if (too_large) {
      ++result.holes_too_large;
      continue;
    }
    if (n < 3) {
      ++result.holes_failed;
      continue;
    }
    std::vector<Tri> tris = Triangulate(mesh, info, loop);
    if (tris.empty()) {
      ++result.holes_failed;
      continue;
    }
    Patch patch(mesh, info, loop, std::move(tris));
    if (options.refine) patch.Refine();

    // Append the patch: local index -> global index.
    const int nv0 = mesh.num_vertices();
    const int n_new = static_cast<int>(patch.positions().size()) - n;
    std::vector<int> global(patch.positions().size());
    for (int i = 0; i < n; ++i) global[i] = loop[i];
    mesh.V.conservativeResize(nv0 + n_new, 3);
    if (colors) mesh.C.conservativeResize(nv0 + n_new, 3);
    if (normals) mesh.N.conservativeResize(nv0 + n_new, 3);
    std::vector<int> unknowns;
    for (int j = 0; j < n_new; ++j) {
      global[n + j] = nv0 + j;
      mesh.V.row(nv0 + j) = patch.positions()[n + j].transpose();
      if (colors) mesh.C.row(nv0 + j).setZero();
      if (normals) mesh.N.row(nv0 + j).setZero();
      unknowns.push_back(nv0 + j);
      result.new_vertices.push_back(nv0 + j);
    }
    const int nf0 = mesh.num_faces();
    const int nt = static_cast<int>(patch.tris().size());
    mesh.F.conservativeResize(nf0 + nt, 3);
    for (int t = 0; t < nt; ++t)
      for (int k = 0; k < 3; ++k) mesh.F(nf0 + t, k) = global[patch.tris()[t][k]];
    result.vertices_added += n_new;
    result.faces_added += nt;
    ++result.holes_filled;

    // Merged neighbourhoods: mesh neighbours (rim only) plus patch neighbours.
    std::unordered_map<int, std::vector<int>> nbr;
    for (const Tri& t : patch.tris()) {
      for (int k = 0; k < 3; ++k) {
        nbr[global[t[k]]].push_back(global[t[(k + 1) % 3]]);
        nbr[global[t[k]]].push_back(global[t[(k + 2) % 3]]);
      }
    }
    for (int i = 0; i < n; ++i) {
      auto& list = nbr[loop[i]];
      list.insert(list.end(), info.neighbors.begin(loop[i]), info.neighbors.end(loop[i]));
    }
    for (auto& [v, list] : nbr) {
      std::sort(list.begin(), list.end());
      list.erase(std::unique(list.begin(), list.end()), list.end());
    }
    const std::vector<int> empty;
    auto neighbors = [&](int v) -> const std::vector<int>& {
      const auto it = nbr.find(v);
      if (it != nbr.end()) return it->second;
      // Second ring outside the hole: only its own neighbourhood size is never needed.
      return empty;
    };
    // For the bi-Laplacian the rim's Laplacian needs the rim's full neighbourhood (above); the
    // vertices beyond the rim only enter with their fixed positions.
    if (!unknowns.empty()) {
      if (options.fairing != Fairing::kNone) {
        Eigen::MatrixXd values(mesh.num_vertices(), 3);
        // Only the rows of involved vertices matter; fill those.
        for (const auto& [v, list] : nbr) {
          values.row(v) = mesh.V.row(v);
          for (int u : list) values.row(u) = mesh.V.row(u);
        }
        const int order = options.fairing == Fairing::kBiLaplacian ? 2 : 1;
        bool ok = SolveFairing(order, unknowns, neighbors, values);
        if (!ok && order == 2) ok = SolveFairing(1, unknowns, neighbors, values);
        if (ok)
          for (int v : unknowns) mesh.V.row(v) = values.row(v);
      }
      if (colors) {
        Eigen::MatrixXd c(mesh.num_vertices(), 3);
        for (int i = 0; i < n; ++i) c.row(loop[i]) = mesh.C.row(loop[i]).cast<double>();
        for (int v : unknowns) c.row(v).setZero();
        if (SolveFairing(1, unknowns, neighbors, c)) {
          for (int v : unknowns)
            for (int k = 0; k < 3; ++k)
              mesh.C(v, k) = static_cast<std::uint8_t>(std::clamp(std::lround(c(v, k)), 0L, 255L));
        }
      }
    }
    if (uvs) {
      // Rim vertices take the UV of one of their corners; inner vertices interpolate.
      const int nuv0 = static_cast<int>(mesh.UV.rows());
      mesh.UV.conservativeResize(nuv0 + n_new, 2);
      Eigen::MatrixXd uv(mesh.num_vertices(), 2);
      for (int i = 0; i < n; ++i) uv.row(loop[i]) = mesh.UV.row(uv_of_vertex[loop[i]]);
      for (int v : unknowns) uv.row(v).setZero();
      if (!unknowns.empty()) SolveFairing(1, unknowns, neighbors, uv);
      for (int j = 0; j < n_new; ++j) mesh.UV.row(nuv0 + j) = uv.row(nv0 + j);
      mesh.FUV.conservativeResize(nf0 + nt, 3);
      for (int t = 0; t < nt; ++t) {
        for (int k = 0; k < 3; ++k) {
          const int local = patch.tris()[t][k];
          mesh.FUV(nf0 + t, k) = local < n ? uv_of_vertex[loop[local]] : nuv0 + (local - n);
        }
      }
    }
  }
  return result;
}

}  // namespace facerig
