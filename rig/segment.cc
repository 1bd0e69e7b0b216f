#include "rig/segment.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <limits>
#include <queue>
#include <unordered_map>

#include "core/errors.h"
#include "core/topology.h"
#include "landmarks/sample_features.h"
#include "rig/segment_by_paths.h"
#include "rig/segment_by_planes.h"

namespace facerig {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool InRegion(const std::vector<bool>& region, int v) { return region.empty() || region[v]; }

// Geodesic distances from each feature over mesh edges, computed on demand: one Dijkstra
// per feature, resumed only as far as the queries need (they are local: a vertex asks about
// the corners of nearby segments).
class LazyFeatureGeodesics {
 public:
  LazyFeatureGeodesics(const SurfaceGraph& graph, const std::vector<bool>& region,
                       const std::vector<int>& feature_vertices)
      : graph_(graph), region_(region), sources_(feature_vertices),
        searches_(feature_vertices.size()) {}

  // Distance from feature i to vertex v if it is at most `limit`, otherwise +inf.
  double Within(int i, int v, double limit) {
    Search& s = searches_[i];
    if (!s.started) {
      s.started = true;
      s.tentative[sources_[i]] = 0.0;
      s.heap.emplace(0.0, sources_[i]);
    }
    const auto done = s.settled.find(v);
    if (done != s.settled.end()) return done->second <= limit ? done->second : kInf;
    while (!s.heap.empty() && s.heap.top().first <= limit) {
      const auto [d, u] = s.heap.top();
      s.heap.pop();
      if (s.settled.count(u)) continue;
      s.settled[u] = d;
      for (int k = graph_.adj_offset[u]; k < graph_.adj_offset[u + 1]; ++k) {
        const int w = graph_.adj[k];
        if (!InRegion(region_, w) || s.settled.count(w)) continue;
        const double nd = d + graph_.adj_length[k];
        auto it = s.tentative.find(w);
        if (it == s.tentative.end() || nd < it->second) {
          s.tentative[w] = nd;
          s.heap.emplace(nd, w);
        }
      }
      if (u == v) return d;
    }
    return kInf;
  }

 private:
  using Item = std::pair<double, int>;
  struct Search {
    bool started = false;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    std::unordered_map<int, double> tentative, settled;
  };
  const SurfaceGraph& graph_;
  const std::vector<bool>& region_;
  const std::vector<int>& sources_;
  std::vector<Search> searches_;
};

}  // namespace

OpeningSides ComputeOpeningSides(const Mesh& mesh, const SurfaceGraph& graph,
                                 const std::vector<bool>& region, double radius_fraction,
                                 double corner_ratio) {
  const int nv = mesh.num_vertices();
  OpeningSides out;
  out.opening.assign(nv, -1);
  out.side.assign(nv, -1);
  out.to_loop.assign(nv, kInf);
  out.to_corner.assign(nv, kInf);
  Mesh sub;
  sub.V = mesh.V;
  std::vector<int> faces;
  for (int f = 0; f < mesh.num_faces(); ++f)
    if (InRegion(region, mesh.F(f, 0)) && InRegion(region, mesh.F(f, 1)) &&
        InRegion(region, mesh.F(f, 2)))
      faces.push_back(f);
  sub.F.resize(faces.size(), 3);
  for (size_t i = 0; i < faces.size(); ++i) sub.F.row(i) = mesh.F.row(faces[i]);
  std::vector<std::vector<int>> loops = BoundaryLoops(sub);
  if (loops.size() < 2) return out;
  std::vector<double> perimeter(loops.size(), 0.0);
  for (size_t l = 0; l < loops.size(); ++l)
    for (size_t i = 0; i < loops[l].size(); ++i)
      perimeter[l] +=
          (mesh.V.row(loops[l][i]) - mesh.V.row(loops[l][(i + 1) % loops[l].size()])).norm();
  const size_t outer = std::max_element(perimeter.begin(), perimeter.end()) - perimeter.begin();
  // Loop vertices (sources) with their opening and arc; the two corners of each opening.
  std::vector<int> sources, source_opening, source_side, corners, corner_opening;
  std::vector<double> radius;
  for (size_t l = 0; l < loops.size(); ++l) {
    const std::vector<int>& loop = loops[l];
    const int n = static_cast<int>(loop.size());
    if (l == outer || n < 3) continue;
    int c0 = 0, c1 = 1;
    double best = -1.0;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const double d = (mesh.V.row(loop[i]) - mesh.V.row(loop[j])).squaredNorm();
        if (d > best) best = d, c0 = i, c1 = j;
      }
    const int o = out.openings++;
    radius.push_back(radius_fraction * perimeter[l]);
    for (int i = 0; i < n; ++i) {
      if (i == c0 || i == c1) continue;
      sources.push_back(loop[i]);
      source_opening.push_back(o);
      source_side.push_back(i > c0 && i < c1 ? 0 : 1);
    }
    corners.insert(corners.end(), {loop[c0], loop[c1]});
    corner_opening.insert(corner_opening.end(), {o, o});
  }
  if (sources.empty()) return out;
  std::vector<double>& to_loop = out.to_loop;
  std::vector<double>& to_corner = out.to_corner;
  to_loop.assign(nv, kInf);
  to_corner.assign(nv, kInf);
  std::vector<int> nearest(nv, -1), nearest_corner(nv, -1);
  UpdateGeodesicDistances(graph, sources, region, to_loop, &nearest, 0);
  UpdateGeodesicDistances(graph, corners, region, to_corner, &nearest_corner, 0);
  for (int v = 0; v < nv; ++v) {
    if (nearest[v] < 0 || !InRegion(region, v)) continue;
    const int o = source_opening[nearest[v]];
    if (!(to_loop[v] <= radius[o])) continue;
    // At a corner (its nearest corner about as near as the loop itself): on neither side.
    if (nearest_corner[v] >= 0 && corner_opening[nearest_corner[v]] == o &&
        to_corner[v] <= corner_ratio * to_loop[v])
      continue;
    out.opening[v] = o;
    out.side[v] = source_side[nearest[v]];
  }
  return out;
}

namespace {

// Whether segment `s` may hold vertex `v`: no corner of `s` lies across an opening from `v`
// and, over the surface, more than max_corner_detour times as far as in space (reached only
// round the opening's end). Always true when the test is off.
class SameSideTest {
 public:
  SameSideTest(const Mesh& mesh, const SurfaceGraph& graph, const std::vector<int>& fv,
               const RowMatrixX3i& triangles, const SegmentOptions& options)
      : mesh_(mesh), fv_(fv), triangles_(triangles),
        on_(options.method == SegmentMethod::kCombined && options.keep_openings_apart),
        tau_(options.max_corner_detour),
        sides_(on_ ? ComputeOpeningSides(mesh, graph, options.region, options.opening_radius,
                                         options.opening_corner_ratio)
                   : OpeningSides()),
        corner_geodesics_(graph, options.region, fv) {}

  bool on() const { return on_; }

  bool operator()(int v, int s) {
    if (!on_) return true;
    for (int k = 0; k < 3; ++k) {
      const int x = fv_[triangles_(s, k)];
      if (x == v) continue;
      if (!(sides_.opening[v] >= 0 && sides_.opening[x] == sides_.opening[v] &&
            sides_.side[x] != sides_.side[v]))
        continue;
      if (tau_ > 0.0) {  // the other side, and only reached round the opening's end
        const double limit = tau_ * (mesh_.V.row(v) - mesh_.V.row(x)).norm();
        if (corner_geodesics_.Within(triangles_(s, k), v, limit) <= limit) continue;
      }
      return false;
    }
    return true;
  }

 private:
  const Mesh& mesh_;
  const std::vector<int>& fv_;
  const RowMatrixX3i& triangles_;
  bool on_;
  double tau_;
  OpeningSides sides_;
  LazyFeatureGeodesics corner_geodesics_;
};

// Each vertex's segment from the geometric (pyramid) and topological (path) segmentations,
// by the method's rule; -1 where neither may hold it.
void ChooseSegments(const SegmentOptions& options, const PlaneSegmentation& geo,
                    const PathSegmentation& topo, SameSideTest& same_side, Segmentation& out) {
  const int nv = static_cast<int>(geo.vertex_segment.size());
  out.vertex_segment.assign(nv, -1);
  for (int v = 0; v < nv; ++v) {
    if (!options.region.empty() && !options.region[v]) continue;
    const int g = geo.vertex_segment[v];
    const int t = topo.vertex_segment[v];
    if (g < 0) ++out.geometric_outside;
    if (t < 0 && options.method != SegmentMethod::kGeometric) ++out.topological_outside;
    if (g >= 0 && t >= 0 && g != t) ++out.disagreements;
    if (geo.containing[v] > 1) ++out.ambiguous;
    int s = -1;
    switch (options.method) {
      case SegmentMethod::kTopological:
        s = t;
        break;
      case SegmentMethod::kGeometric:
        s = g;
        break;
      case SegmentMethod::kCombined:
        if (geo.containing[v] > 1 && t >= 0) {
          // Several pyramids: the topological segment decides (pyramids overlap where the
          // surface folds, e.g. both lips near a mouth corner; the paths follow the surface).
          s = t;
        } else if (t < 0 && !topo.leaked[v]) {
          // Outside every path-enclosed segment: a strip beyond the border paths (the inner
          // lips between a border chord and the mouth opening, the rim of the face). A
          // pyramid there may belong to the other side of an opening (near a mouth corner
          // the lips are close in space): the strip is grown over the surface below.
          s = -1;
        } else if (g >= 0) {
          s = g;
        } else {
          s = t;
        }
        break;
    }
    // A segment must have the vertex's own Voronoi feature as a corner: pyramids reach far
    // beyond their segment in space (near a mouth corner, into the other lip); such vertices
    // are grown over the surface below instead.
    if (s >= 0 && options.method == SegmentMethod::kCombined && out.vertex_cell[v] >= 0) {
      const int c = out.vertex_cell[v];
      if (out.triangles(s, 0) != c && out.triangles(s, 1) != c && out.triangles(s, 2) != c) {
        s = -1;
        ++out.foreign;
      }
    }
    // No corner of the segment may lie across an opening from the vertex (near a mouth
    // corner a segment with two upper-lip corners and the corner landmark also covers
    // lower-lip vertices in space and in the corner landmark's cell).
    if (s >= 0 && !same_side(v, s)) {
      s = -1;
      ++out.across_opening;
    }
    out.vertex_segment[v] = s;
  }
}

// Vertices left without a segment (strips outside the border paths) take the segment of the
// geodesically nearest assigned vertex: growth runs over the surface, so it never crosses an
// opening. Returns which vertices were grown.
std::vector<bool> GrowOutside(const SurfaceGraph& graph, const SegmentOptions& options, Segmentation& out) {
  const int nv = static_cast<int>(out.vertex_segment.size());
  std::vector<bool> grown(nv, false);
  std::vector<int> sources;
  for (int v = 0; v < nv; ++v)
    if (out.vertex_segment[v] >= 0) sources.push_back(v);
  if (sources.empty()) return grown;
  std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
  std::vector<int> label(nv, -1);
  UpdateGeodesicDistances(graph, sources, options.region, dist, &label, 0);
  for (int v = 0; v < nv; ++v) {
    if (out.vertex_segment[v] >= 0 || label[v] < 0) continue;
    if (!options.region.empty() && !options.region[v]) continue;
    out.vertex_segment[v] = out.vertex_segment[sources[label[v]]];
    grown[v] = true;
    ++out.assigned_outside;
  }
  return grown;
}

// Growth round a mouth corner can carry a segment of one lip into the other: such grown
// vertices are grown again, this time (Dijkstra over mesh edges from every assigned vertex)
// taking a segment only where it passes the same-side test.
void RegrowAcrossOpenings(const SurfaceGraph& graph, const SegmentOptions& options,
                          const std::vector<bool>& grown, SameSideTest& same_side, Segmentation& out) {
  const int nv = static_cast<int>(out.vertex_segment.size());
  std::vector<bool> regrow(nv, false);
  int count = 0;
  for (int v = 0; v < nv; ++v)
    if (out.vertex_segment[v] >= 0 && grown[v] && !same_side(v, out.vertex_segment[v])) {
      regrow[v] = true;
      out.vertex_segment[v] = -1;
      ++count;
    }
  out.across_opening += count;
  if (count > 0) {
    std::vector<double> dist(nv, kInf);
    std::vector<int> label(nv, -1);
    using Item = std::pair<double, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    for (int v = 0; v < nv; ++v) {
      if (out.vertex_segment[v] < 0) continue;
      dist[v] = 0.0;
      label[v] = out.vertex_segment[v];
      heap.emplace(0.0, v);
    }
    // Last segment each vertex rejected (the same segment arrives from several neighbours).
    std::vector<int> rejected(nv, -1);
    while (!heap.empty()) {
      const auto [d, u] = heap.top();
      heap.pop();
      if (d > dist[u]) continue;
      for (int k = graph.adj_offset[u]; k < graph.adj_offset[u + 1]; ++k) {
        const int w = graph.adj[k];
        if (!regrow[w]) continue;
        const double nd = d + graph.adj_length[k];
        if (!(nd < dist[w] - 1e-12)) continue;
        if (label[w] != label[u]) {
          if (rejected[w] == label[u]) continue;
          if (!same_side(w, label[u])) {
            rejected[w] = label[u];
            continue;
          }
          label[w] = label[u];
        }
        dist[w] = nd;
        heap.emplace(nd, w);
      }
    }
    // What the restricted growth cannot reach keeps the nearest assigned vertex's segment.
    std::vector<int> sources;
    for (int v = 0; v < nv; ++v) {
      if (!regrow[v]) continue;
      if (label[v] >= 0) {
        out.vertex_segment[v] = label[v];
      } else {
        ++out.grown_unrestricted;
      }
    }
    if (out.grown_unrestricted > 0) {
      for (int v = 0; v < nv; ++v)
        if (out.vertex_segment[v] >= 0) sources.push_back(v);
      std::vector<double> gd(nv, kInf);
      std::vector<int> gl(nv, -1);
      UpdateGeodesicDistances(graph, sources, options.region, gd, &gl, 0);
      for (int v = 0; v < nv; ++v)
        if (regrow[v] && out.vertex_segment[v] < 0 && gl[v] >= 0)
          out.vertex_segment[v] = out.vertex_segment[sources[gl[v]]];
    }
  }
}

}  // namespace

Segmentation SegmentMesh(const Mesh& mesh, const Features& features,
                         const SegmentOptions& options) {
  if (!options.Check()) {
    throw InvalidInput("invalid segmentation options, segment; check min_angle_deg, opening_radius >= 0, opening_corner_ratio >= 1, max_corner_detour 0 or >= 1");
  }
  const int nv = mesh.num_vertices();
  if (!options.region.empty() && static_cast<int>(options.region.size()) != nv) {
    throw InvalidInput("region has " + std::to_string(options.region.size()) + " flags for " +
                       std::to_string(nv) + " vertices, segment; pass one flag per vertex");
  }
  ValidateFeatures(features, mesh, "segment");
  const std::vector<int> fv = features.vertices();
  const SegmentationMesh sm = BuildSegmentationMesh(mesh, fv, options.region, options.mesh);
  Segmentation out;
  out.triangles = sm.triangles;
  out.neighbors = sm.neighbors;
  out.vertex_cell = sm.vertex_cell;
  out.quality = sm.quality;
  // Corners are the mesh positions of the feature vertices (features.json may be stale).
  RowMatrixX3d pos(fv.size(), 3);
  for (size_t i = 0; i < fv.size(); ++i) pos.row(i) = mesh.V.row(fv[i]);
  const std::vector<SegmentPlanes> planes = ComputeSegmentPlanes(pos, out.triangles, out.neighbors);
  const PlaneSegmentation geo =
      SegmentByPlanes(mesh, pos, out.triangles, planes, sm.vertex_cell, options.region);
  PathSegmentation topo;
  const SurfaceGraph graph = BuildSurfaceGraph(mesh);
  if (options.method != SegmentMethod::kGeometric) {
    topo = SegmentByPaths(mesh, graph, fv, out.triangles, options.region);
    out.leaked_segments = topo.leaked_segments;
    out.missing_paths = topo.missing_paths;
  } else {
    topo.vertex_segment.assign(nv, -1);
  }
  SameSideTest same_side(mesh, graph, fv, out.triangles, options);
  ChooseSegments(options, geo, topo, same_side, out);
  if (options.assign_outside) {
    const std::vector<bool> grown = GrowOutside(graph, options, out);
    if (same_side.on()) RegrowAcrossOpenings(graph, options, grown, same_side, out);
  }
  // Features belong to a segment they are a corner of (their weights are exact anyway).
  std::vector<int> count(out.triangles.rows(), 0);
  for (int v = 0; v < nv; ++v)
    if (out.vertex_segment[v] >= 0) ++count[out.vertex_segment[v]];
  out.empty_segments = static_cast<int>(std::count(count.begin(), count.end(), 0));
  return out;
}

}  // namespace facerig
