#include "rig/segmentation_mesh.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "core/errors.h"
#include "landmarks/sample_features.h"

namespace facerig {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Angles (degrees) of triangle (p0, p1, p2) at each corner.
std::array<double, 3> Angles(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                             const Eigen::Vector3d& p2) {
  const Eigen::Vector3d p[3] = {p0, p1, p2};
  std::array<double, 3> out{};
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d u = p[(k + 1) % 3] - p[k], v = p[(k + 2) % 3] - p[k];
    const double nu = u.norm(), nv = v.norm();
    if (nu <= 0.0 || nv <= 0.0) {
      out[k] = 0.0;
      continue;
    }
    out[k] = std::atan2(u.cross(v).norm(), u.dot(v)) * 180.0 / kPi;
  }
  return out;
}

long long EdgeKey(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<long long>(a) << 32) | static_cast<unsigned int>(b);
}

}  // namespace

RowMatrixX3i ComputeTriangleNeighbors(const RowMatrixX3i& triangles) {
  std::map<long long, std::vector<std::pair<int, int>>> edge_tris;
  for (int t = 0; t < triangles.rows(); ++t)
    for (int k = 0; k < 3; ++k)
      edge_tris[EdgeKey(triangles(t, k), triangles(t, (k + 1) % 3))].push_back({t, k});
  RowMatrixX3i nb = RowMatrixX3i::Constant(triangles.rows(), 3, -1);
  for (const auto& [key, list] : edge_tris) {
    if (list.size() > 2) {
      throw InvalidInput("segmentation edge (" + std::to_string(key >> 32) + "," +
                         std::to_string(key & 0xffffffff) + ") is shared by " +
                         std::to_string(list.size()) +
                         " triangles, segmentation; the segmentation mesh must be manifold");
    }
    if (list.size() == 2) {
      nb(list[0].first, list[0].second) = list[1].first;
      nb(list[1].first, list[1].second) = list[0].first;
    }
  }
  return nb;
}

TriangleQuality ComputeTriangleQuality(const RowMatrixX3d& points, const RowMatrixX3i& triangles) {
  TriangleQuality q;
  q.triangles = static_cast<int>(triangles.rows());
  if (q.triangles == 0) return q;
  q.min_angle_deg = 180.0;
  q.min_edge_mm = std::numeric_limits<double>::infinity();
  double sum_min = 0.0, sum_edge = 0.0;
  std::map<long long, int> edge_count;
  for (int t = 0; t < triangles.rows(); ++t) {
    const Eigen::Vector3d p0 = points.row(triangles(t, 0)).transpose();
    const Eigen::Vector3d p1 = points.row(triangles(t, 1)).transpose();
    const Eigen::Vector3d p2 = points.row(triangles(t, 2)).transpose();
    const auto ang = Angles(p0, p1, p2);
    const double mn = *std::min_element(ang.begin(), ang.end());
    q.min_angle_deg = std::min(q.min_angle_deg, mn);
    q.max_angle_deg = std::max(q.max_angle_deg, *std::max_element(ang.begin(), ang.end()));
    sum_min += mn;
    for (int k = 0; k < 3; ++k) {
      const int a = triangles(t, k), b = triangles(t, (k + 1) % 3);
      if (++edge_count[EdgeKey(a, b)] == 1) {
        const double l = (points.row(a) - points.row(b)).norm();
        q.min_edge_mm = std::min(q.min_edge_mm, l);
        q.max_edge_mm = std::max(q.max_edge_mm, l);
        sum_edge += l;
      }
    }
  }
  q.mean_min_angle_deg = sum_min / q.triangles;
  q.mean_edge_mm = sum_edge / static_cast<double>(edge_count.size());
  for (const auto& [key, c] : edge_count) {
    (void)key;
    if (c == 1) ++q.boundary_edges;
    if (c == 2) ++q.interior_edges;
  }
  return q;
}

SegmentationMesh BuildSegmentationMesh(const Mesh& mesh, const std::vector<int>& features,
                                       const std::vector<bool>& region,
                                       const SegmentationMeshOptions& options) {
  if (!options.Check()) {
    throw InvalidInput("min_angle_deg " + std::to_string(options.min_angle_deg) +
                       " out of [0,60), segmentation mesh; use a small angle such as 0.5");
  }
  const int nv = mesh.num_vertices();
  if (features.size() < 3) {
    throw InvalidInput("only " + std::to_string(features.size()) +
                       " features, segmentation mesh; at least 3 are needed for a triangle");
  }
  std::vector<bool> seen(nv, false);
  for (int v : features) {
    if (v < 0 || v >= nv) {
      throw InvalidInput("feature vertex " + std::to_string(v) + " out of range, " +
                         "segmentation mesh; use vertex indices of this mesh");
    }
    if (seen[v]) {
      throw InvalidInput("feature vertex " + std::to_string(v) + " repeated, " +
                         "segmentation mesh; duplicate features make zero-area segments");
    }
    seen[v] = true;
  }
  SegmentationMesh out;
  const SurfaceGraph graph = BuildSurfaceGraph(mesh);
  out.vertex_distance.assign(nv, std::numeric_limits<double>::infinity());
  out.vertex_cell.assign(nv, -1);
  UpdateGeodesicDistances(graph, features, region, out.vertex_distance, &out.vertex_cell, 0);

  // Candidate triangles: one per distinct triple of cells meeting in a face.
  struct Candidate {
    std::array<int, 3> f;
    int face;
    double min_angle;
  };
  std::map<std::array<int, 3>, int> index;
  std::vector<Candidate> cand;
  RowMatrixX3d pts(features.size(), 3);
  for (size_t i = 0; i < features.size(); ++i) pts.row(i) = mesh.V.row(features[i]);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    std::array<int, 3> c;
    bool ok = true;
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k);
      if ((!region.empty() && !region[v]) || out.vertex_cell[v] < 0) ok = false;
      c[k] = out.vertex_cell[v];
    }
    if (!ok || c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
    std::array<int, 3> key = c;
    std::sort(key.begin(), key.end());
    if (index.count(key)) continue;
    const auto ang =
        Angles(pts.row(c[0]).transpose(), pts.row(c[1]).transpose(), pts.row(c[2]).transpose());
    index[key] = static_cast<int>(cand.size());
    cand.push_back({c, f, *std::min_element(ang.begin(), ang.end())});
  }
  // Geodesic length of each Voronoi-adjacent feature pair, through the shared cell border.
  std::map<long long, double> geodesic;
  for (int u = 0; u < nv; ++u) {
    const int lu = out.vertex_cell[u];
    if (lu < 0) continue;
    for (int k = graph.adj_offset[u]; k < graph.adj_offset[u + 1]; ++k) {
      const int w = graph.adj[k];
      const int lw = out.vertex_cell[w];
      if (lw < 0 || lw == lu || (!region.empty() && (!region[u] || !region[w]))) continue;
      const double d = out.vertex_distance[u] + graph.adj_length[k] + out.vertex_distance[w];
      auto it = geodesic.find(EdgeKey(lu, lw));
      if (it == geodesic.end() || d < it->second) geodesic[EdgeKey(lu, lw)] = d;
    }
  }
  int removed_detour = 0;
  {
    std::vector<Candidate> kept_cand;
    for (const Candidate& c : cand) {
      bool ok = true;
      for (int k = 0; k < 3 && ok; ++k) {
        const int a = c.f[k], b = c.f[(k + 1) % 3];
        const double chord = (pts.row(a) - pts.row(b)).norm();
        auto it = geodesic.find(EdgeKey(a, b));
        if (it != geodesic.end() && it->second > options.max_detour * chord) ok = false;
      }
      if (ok) {
        kept_cand.push_back(c);
      } else {
        ++removed_detour;
      }
    }
    cand.swap(kept_cand);
  }
  // Greedy manifold selection, best-shaped first (ties: lower face index).
  std::vector<int> order(cand.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return cand[a].min_angle > cand[b].min_angle; });
  std::map<long long, int> undirected;
  std::map<std::pair<int, int>, int> directed;
  std::vector<int> kept;
  int removed_nm = 0, removed_deg = 0;
  for (int i : order) {
    const Candidate& c = cand[i];
    if (c.min_angle < options.min_angle_deg) {
      ++removed_deg;
      continue;
    }
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      const int a = c.f[k], b = c.f[(k + 1) % 3];
      if (undirected[EdgeKey(a, b)] >= 2 || directed.count({a, b})) ok = false;
    }
    if (!ok) {
      ++removed_nm;
      continue;
    }
    for (int k = 0; k < 3; ++k) {
      const int a = c.f[k], b = c.f[(k + 1) % 3];
      ++undirected[EdgeKey(a, b)];
      directed[{a, b}] = i;
    }
    kept.push_back(i);
  }
  // A triangle may still touch others only at a corner (bow-tie); that is harmless here.
  std::sort(kept.begin(), kept.end(), [&](int a, int b) { return cand[a].face < cand[b].face; });
  if (kept.empty()) {
    throw InvalidInput("no segmentation triangle could be formed from " +
                       std::to_string(features.size()) +
                       " features, segmentation mesh; features must spread over the surface");
  }
  out.triangles.resize(kept.size(), 3);
  out.junction_face.resize(kept.size());
  for (size_t t = 0; t < kept.size(); ++t) {
    for (int k = 0; k < 3; ++k) out.triangles(t, k) = cand[kept[t]].f[k];
    out.junction_face[t] = cand[kept[t]].face;
  }
  out.neighbors = ComputeTriangleNeighbors(out.triangles);
  out.quality = ComputeTriangleQuality(pts, out.triangles);
  out.quality.removed_nonmanifold = removed_nm;
  out.quality.removed_degenerate = removed_deg;
  out.quality.removed_detour = removed_detour;
  return out;
}

}  // namespace facerig
