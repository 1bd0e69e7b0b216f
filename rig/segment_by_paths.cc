#include "rig/segment_by_paths.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <map>
#include <queue>

namespace facerig {
namespace {

bool InRegion(const std::vector<bool>& region, int v) { return region.empty() || region[v]; }

}  // namespace

namespace {

// Reusable A* state: arrays over all vertices, reset lazily by a visit stamp.
struct AStarScratch {
  std::vector<double> g;
  std::vector<int> parent, stamp;
  int current = 0;
  explicit AStarScratch(int n) : g(n), parent(n), stamp(n, 0) {}
};

std::vector<int> AStar(const SurfaceGraph& graph, int from, int to, const std::vector<bool>& region,
                       AStarScratch& sc) {
  const Mesh& mesh = *graph.mesh;
  const int nv = mesh.num_vertices();
  if (from < 0 || to < 0 || from >= nv || to >= nv) return {};
  ++sc.current;
  const Eigen::Vector3d goal = mesh.V.row(to).transpose();
  auto h = [&](int v) { return (mesh.V.row(v).transpose() - goal).norm(); };
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  sc.g[from] = 0.0;
  sc.parent[from] = -1;
  sc.stamp[from] = sc.current;
  open.emplace(h(from), from);
  bool found = false;
  while (!open.empty()) {
    const auto [f, u] = open.top();
    open.pop();
    const double gu = sc.g[u];
    if (f > gu + h(u) + 1e-9) continue;  // stale entry
    if (u == to) {
      found = true;
      break;
    }
    for (int k = graph.adj_offset[u]; k < graph.adj_offset[u + 1]; ++k) {
      const int w = graph.adj[k];
      if (!InRegion(region, w)) continue;
      const double gw = gu + graph.adj_length[k];
      if (sc.stamp[w] != sc.current || gw < sc.g[w] - 1e-12) {
        sc.stamp[w] = sc.current;
        sc.g[w] = gw;
        sc.parent[w] = u;
        open.emplace(gw + h(w), w);
      }
    }
  }
  if (!found) return {};
  std::vector<int> path;
  for (int v = to; v >= 0; v = sc.parent[v]) path.push_back(v);
  std::reverse(path.begin(), path.end());
  return path;
}

}  // namespace

std::vector<int> AStarPath(const SurfaceGraph& graph, int from, int to,
                           const std::vector<bool>& region) {
  AStarScratch scratch(graph.mesh->num_vertices());
  return AStar(graph, from, to, region, scratch);
}

PathSegmentation SegmentByPaths(const Mesh& mesh, const SurfaceGraph& graph,
                                const std::vector<int>& features, const RowMatrixX3i& triangles,
                                const std::vector<bool>& region) {
  const int nv = mesh.num_vertices();
  const int ns = static_cast<int>(triangles.rows());
  PathSegmentation out;
  out.vertex_segment.assign(nv, -1);
  out.on_path.assign(nv, false);
  out.leaked.assign(nv, false);
  std::vector<int> path_owner(nv, -1);  // a segment of the first path through the vertex
  std::map<std::pair<int, int>, int> done;
  AStarScratch scratch(nv);
  for (int s = 0; s < ns; ++s) {
    for (int k = 0; k < 3; ++k) {
      int a = triangles(s, k), b = triangles(s, (k + 1) % 3);
      if (a > b) std::swap(a, b);
      if (done.count({a, b})) continue;
      done[{a, b}] = s;
      const std::vector<int> path = AStar(graph, features[a], features[b], region, scratch);
      if (path.empty()) {
        ++out.missing_paths;
        continue;
      }
      for (int v : path) {
        out.on_path[v] = true;
        if (path_owner[v] < 0) path_owner[v] = s;
      }
    }
  }
  // Seed: walk greedily from the first corner towards the centroid of the three features.
  std::vector<int> seed(ns, -1);
  for (int s = 0; s < ns; ++s) {
    const Eigen::Vector3d centroid =
        (mesh.V.row(features[triangles(s, 0)]) + mesh.V.row(features[triangles(s, 1)]) +
         mesh.V.row(features[triangles(s, 2)]))
            .transpose() /
        3.0;
    int v = features[triangles(s, 0)];
    double dv = (mesh.V.row(v).transpose() - centroid).norm();
    for (int step = 0; step < nv; ++step) {
      int best = v;
      double bd = dv;
      for (int k = graph.adj_offset[v]; k < graph.adj_offset[v + 1]; ++k) {
        const int w = graph.adj[k];
        if (!InRegion(region, w)) continue;
        const double d = (mesh.V.row(w).transpose() - centroid).norm();
        if (d < bd) {
          bd = d;
          best = w;
        }
      }
      if (best == v) break;
      v = best;
      dv = bd;
    }
    if (out.on_path[v]) {  // step off the path to the closest free neighbour
      int best = -1;
      double bd = std::numeric_limits<double>::infinity();
      for (int k = graph.adj_offset[v]; k < graph.adj_offset[v + 1]; ++k) {
        const int w = graph.adj[k];
        if (!InRegion(region, w) || out.on_path[w]) continue;
        const double d = (mesh.V.row(w).transpose() - centroid).norm();
        if (d < bd) {
          bd = d;
          best = w;
        }
      }
      v = best;
    }
    seed[s] = v;
  }
  // BFS over free vertices; a component reached from two seeds is ambiguous (leak).
  std::vector<int> comp(nv, -1);
  std::vector<int> comp_segment;
  for (int s = 0; s < ns; ++s) {
    const int v0 = seed[s];
    if (v0 < 0) continue;
    if (comp[v0] >= 0) {
      int& owner = comp_segment[comp[v0]];
      out.leaked_segments += owner >= 0 ? 2 : 1;
      owner = -1;
      continue;
    }
    const int c = static_cast<int>(comp_segment.size());
    comp_segment.push_back(s);
    std::deque<int> queue = {v0};
    comp[v0] = c;
    while (!queue.empty()) {
      const int u = queue.front();
      queue.pop_front();
      for (int k = graph.adj_offset[u]; k < graph.adj_offset[u + 1]; ++k) {
        const int w = graph.adj[k];
        if (comp[w] >= 0 || out.on_path[w] || !InRegion(region, w)) continue;
        comp[w] = c;
        queue.push_back(w);
      }
    }
  }
  for (int v = 0; v < nv; ++v) {
    if (out.on_path[v]) {
      out.vertex_segment[v] = path_owner[v];
    } else if (comp[v] >= 0) {
      out.vertex_segment[v] = comp_segment[comp[v]];
      out.leaked[v] = comp_segment[comp[v]] < 0;
    }
  }
  return out;
}

}  // namespace facerig
