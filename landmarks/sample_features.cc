#include "landmarks/sample_features.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <utility>

#include "core/errors.h"

namespace facerig {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool InRegion(const std::vector<bool>& region, int v) { return region.empty() || region[v]; }

// Fast-marching style update of w through the triangle (u, v, w) from the planar unfolding of
// the virtual source seen by u and v; returns +inf when the characteristic misses the edge uv.
double TriangleUpdate(const Eigen::Vector3d& pu, const Eigen::Vector3d& pv,
                      const Eigen::Vector3d& pw, double du, double dv) {
  const Eigen::Vector3d e = pv - pu;
  const double l = e.norm();
  if (l <= 0.0) return kInf;
  const Eigen::Vector3d ex = e / l;
  const Eigen::Vector3d rw = pw - pu;
  const double wx = rw.dot(ex);
  const double wy = (rw - wx * ex).norm();
  if (wy <= 1e-12 * l) return kInf;
  const double sx = (du * du - dv * dv + l * l) / (2.0 * l);
  const double sy2 = du * du - sx * sx;
  if (sy2 <= 0.0) return kInf;
  const double sy = -std::sqrt(sy2);
  // Where the ray from the virtual source to w crosses the line of uv.
  const double t = -sy / (wy - sy);
  const double cx = sx + (wx - sx) * t;
  if (cx < 0.0 || cx > l) return kInf;
  return std::hypot(wx - sx, wy - sy);
}

}  // namespace

SurfaceGraph BuildSurfaceGraph(const Mesh& mesh) {
  const int nv = mesh.num_vertices();
  SurfaceGraph g;
  g.mesh = &mesh;
  std::vector<std::pair<int, int>> edges;
  edges.reserve(mesh.num_faces() * 6);
  std::vector<int> face_count(nv + 1, 0);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int a = mesh.F(f, k), b = mesh.F(f, (k + 1) % 3);
      if (a < 0 || a >= nv || b < 0 || b >= nv) {
        throw InvalidInput("face " + std::to_string(f) + " has a vertex out of range, " +
                           "geodesic graph; validate the mesh first");
      }
      if (a == b) continue;
      edges.emplace_back(a, b);
      edges.emplace_back(b, a);
      ++face_count[a];
    }
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  g.adj_offset.assign(nv + 1, 0);
  for (const auto& e : edges) ++g.adj_offset[e.first + 1];
  for (int i = 0; i < nv; ++i) g.adj_offset[i + 1] += g.adj_offset[i];
  g.adj.resize(edges.size());
  g.adj_length.resize(edges.size());
  for (size_t i = 0; i < edges.size(); ++i) {
    g.adj[i] = edges[i].second;
    g.adj_length[i] = (mesh.V.row(edges[i].first) - mesh.V.row(edges[i].second)).norm();
  }
  g.vf_offset.assign(nv + 1, 0);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) ++g.vf_offset[mesh.F(f, k) + 1];
  for (int i = 0; i < nv; ++i) g.vf_offset[i + 1] += g.vf_offset[i];
  g.vf.resize(g.vf_offset[nv]);
  std::vector<int> fill(g.vf_offset.begin(), g.vf_offset.end() - 1);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) g.vf[fill[mesh.F(f, k)]++] = f;
  return g;
}

void UpdateGeodesicDistances(const SurfaceGraph& graph, const std::vector<int>& sources,
                             const std::vector<bool>& region, std::vector<double>& dist,
                             std::vector<int>* label_out, int first_label) {
  const Mesh& mesh = *graph.mesh;
  const int nv = mesh.num_vertices();
  if (static_cast<int>(dist.size()) != nv) dist.assign(nv, kInf);
  std::vector<int> local_label;
  std::vector<int>& label = label_out ? *label_out : local_label;
  if (static_cast<int>(label.size()) != nv) label.assign(nv, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (size_t i = 0; i < sources.size(); ++i) {
    const int s = sources[i];
    if (s < 0 || s >= nv) {
      throw InvalidInput("geodesic source vertex " + std::to_string(s) + " out of range, " +
                         "geodesic distances; use vertex indices of this mesh");
    }
    dist[s] = 0.0;
    label[s] = first_label + static_cast<int>(i);
    queue.emplace(0.0, s);
  }
  auto relax = [&](int w, double d, int lab) {
    if (d < dist[w] - 1e-12) {
      dist[w] = d;
      label[w] = lab;
      queue.emplace(d, w);
    }
  };
  while (!queue.empty()) {
    const auto [d, u] = queue.top();
    queue.pop();
    if (d > dist[u]) continue;
    const int lab = label[u];
    for (int k = graph.adj_offset[u]; k < graph.adj_offset[u + 1]; ++k) {
      const int w = graph.adj[k];
      if (InRegion(region, w)) relax(w, d + graph.adj_length[k], lab);
    }
    for (int k = graph.vf_offset[u]; k < graph.vf_offset[u + 1]; ++k) {
      const int f = graph.vf[k];
      int c = 0;
      while (mesh.F(f, c) != u) ++c;
      const int v1 = mesh.F(f, (c + 1) % 3), v2 = mesh.F(f, (c + 2) % 3);
      if (!InRegion(region, v1) || !InRegion(region, v2)) continue;
      for (int side = 0; side < 2; ++side) {
        const int v = side ? v2 : v1, w = side ? v1 : v2;
        if (label[v] != lab || !std::isfinite(dist[v])) continue;
        const double t = TriangleUpdate(mesh.V.row(u).transpose(), mesh.V.row(v).transpose(),
                                        mesh.V.row(w).transpose(), d, dist[v]);
        if (std::isfinite(t)) relax(w, t, lab);
      }
    }
  }
}

std::vector<double> GeodesicDistances(const Mesh& mesh, const std::vector<int>& sources,
                                      const std::vector<bool>& region, std::vector<int>* label) {
  const SurfaceGraph graph = BuildSurfaceGraph(mesh);
  std::vector<double> dist(mesh.num_vertices(), kInf);
  if (label) label->assign(mesh.num_vertices(), -1);
  UpdateGeodesicDistances(graph, sources, region, dist, label);
  return dist;
}

bool SampleFeaturesOptions::Check() const {
  return count >= 0 && spacing_mm >= 0.0 && std::isfinite(spacing_mm) &&
         (count > 0 || spacing_mm > 0.0);
}

namespace {

SamplingStats StatsFrom(const Mesh& mesh, const SurfaceGraph& graph,
                        const std::vector<bool>& region, const std::vector<double>& dist,
                        const std::vector<int>& label, int count) {
  SamplingStats s;
  s.count = count;
  std::vector<double> nearest(count, kInf);
  for (int u = 0; u < mesh.num_vertices(); ++u) {
    if (!InRegion(region, u) || label[u] < 0) continue;
    if (std::isfinite(dist[u])) s.coverage_radius_mm = std::max(s.coverage_radius_mm, dist[u]);
    for (int k = graph.adj_offset[u]; k < graph.adj_offset[u + 1]; ++k) {
      const int w = graph.adj[k];
      if (!InRegion(region, w) || label[w] < 0 || label[w] == label[u]) continue;
      const double d = dist[u] + graph.adj_length[k] + dist[w];
      nearest[label[u]] = std::min(nearest[label[u]], d);
      nearest[label[w]] = std::min(nearest[label[w]], d);
    }
  }
  double sum = 0.0;
  int n = 0;
  s.min_spacing_mm = kInf;
  for (double d : nearest) {
    if (!std::isfinite(d)) continue;
    s.min_spacing_mm = std::min(s.min_spacing_mm, d);
    s.max_spacing_mm = std::max(s.max_spacing_mm, d);
    sum += d;
    ++n;
  }
  if (n == 0) s.min_spacing_mm = 0.0;
  s.mean_spacing_mm = n ? sum / n : 0.0;
  return s;
}

}  // namespace

std::vector<int> FarthestPointSampling(const Mesh& mesh, const std::vector<int>& seeds,
                                       const std::vector<bool>& region,
                                       const SampleFeaturesOptions& options, SamplingStats* stats) {
  if (!options.Check()) {
    throw InvalidInput("invalid sampling options (count " + std::to_string(options.count) +
                       ", spacing " + std::to_string(options.spacing_mm) +
                       " mm), feature sampling; give a count > 0 or a spacing > 0");
  }
  const int nv = mesh.num_vertices();
  if (!region.empty() && static_cast<int>(region.size()) != nv) {
    throw InvalidInput("region has " + std::to_string(region.size()) + " flags for " +
                       std::to_string(nv) + " vertices, feature sampling; pass one per vertex");
  }
  int region_size = 0;
  for (int v = 0; v < nv; ++v) region_size += InRegion(region, v) ? 1 : 0;
  if (region_size == 0) {
    throw InvalidInput("empty sampling region, feature sampling; select at least one vertex");
  }
  std::vector<bool> is_feature(nv, false);
  for (size_t i = 0; i < seeds.size(); ++i) {
    const int s = seeds[i];
    if (s < 0 || s >= nv || !InRegion(region, s)) {
      throw InvalidInput("seed " + std::to_string(i) + " (vertex " + std::to_string(s) +
                         ") is outside the mesh or the sampling region, feature sampling; " +
                         "use fiducials on the sampled surface");
    }
    if (is_feature[s]) {
      throw InvalidInput("seed vertex " + std::to_string(s) + " repeated, feature sampling; " +
                         "each fiducial needs its own vertex");
    }
    is_feature[s] = true;
  }
  if (options.count > 0 && options.count < static_cast<int>(seeds.size())) {
    throw InvalidInput("count " + std::to_string(options.count) + " is below the " +
                       std::to_string(seeds.size()) + " seeds, feature sampling; raise --count");
  }
  const SurfaceGraph graph = BuildSurfaceGraph(mesh);
  std::vector<double> dist(nv, kInf);
  std::vector<int> label(nv, -1);
  std::vector<int> picked = seeds;
  if (!seeds.empty()) UpdateGeodesicDistances(graph, seeds, region, dist, &label, 0);
  const int target = options.count > 0 ? std::min(options.count, region_size) : region_size;
  while (static_cast<int>(picked.size()) < target) {
    int best = -1;
    double best_d = -1.0;
    for (int v = 0; v < nv; ++v) {
      if (!InRegion(region, v) || is_feature[v]) continue;
      if (dist[v] > best_d) {  // strict: lowest index wins ties (determinism)
        best_d = dist[v];
        best = v;
      }
    }
    if (best < 0) break;
    if (options.spacing_mm > 0.0 && best_d < options.spacing_mm) break;
    is_feature[best] = true;
    UpdateGeodesicDistances(graph, {best}, region, dist, &label, static_cast<int>(picked.size()));
    picked.push_back(best);
  }
  if (stats) *stats = StatsFrom(mesh, graph, region, dist, label, static_cast<int>(picked.size()));
  return picked;
}

SamplingStats ComputeSamplingStats(const Mesh& mesh, const std::vector<int>& features,
                                   const std::vector<bool>& region) {
  const SurfaceGraph graph = BuildSurfaceGraph(mesh);
  std::vector<double> dist(mesh.num_vertices(), kInf);
  std::vector<int> label(mesh.num_vertices(), -1);
  UpdateGeodesicDistances(graph, features, region, dist, &label, 0);
  return StatsFrom(mesh, graph, region, dist, label, static_cast<int>(features.size()));
}

Features SampleFeatures(const Mesh& mesh, const std::vector<int>& seeds,
                        const std::vector<std::string>& seed_names, const std::vector<bool>& region,
                        const SampleFeaturesOptions& options, SamplingStats* stats) {
  const std::vector<int> vertices = FarthestPointSampling(mesh, seeds, region, options, stats);
  return MakeFeatures(mesh, vertices, seed_names);
}

}  // namespace facerig
