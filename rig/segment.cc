#include "rig/segment.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <limits>

#include "core/errors.h"
#include "landmarks/sample_features.h"
#include "rig/segment_by_paths.h"
#include "rig/segment_by_planes.h"

namespace facerig {

Segmentation SegmentMesh(const Mesh& mesh, const Features& features,
                         const SegmentOptions& options) {
  if (!options.Check()) {
    throw InvalidInput("invalid segmentation options, segment; check min_angle_deg");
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
  if (options.method != SegmentMethod::kGeometric) {
    const SurfaceGraph graph = BuildSurfaceGraph(mesh);
    topo = SegmentByPaths(mesh, graph, fv, out.triangles, options.region);
    out.leaked_segments = topo.leaked_segments;
    out.missing_paths = topo.missing_paths;
  } else {
    topo.vertex_segment.assign(nv, -1);
  }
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
    out.vertex_segment[v] = s;
  }
  // Vertices left without a segment (strips outside the border paths) take the segment of the
  // geodesically nearest assigned vertex: growth runs over the surface, so it never crosses an
  // opening.
  if (options.assign_outside) {
    const SurfaceGraph graph = BuildSurfaceGraph(mesh);
    std::vector<int> sources;
    for (int v = 0; v < nv; ++v)
      if (out.vertex_segment[v] >= 0) sources.push_back(v);
    if (!sources.empty()) {
      std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
      std::vector<int> label(nv, -1);
      UpdateGeodesicDistances(graph, sources, options.region, dist, &label, 0);
      for (int v = 0; v < nv; ++v) {
        if (out.vertex_segment[v] >= 0 || label[v] < 0) continue;
        if (!options.region.empty() && !options.region[v]) continue;
        out.vertex_segment[v] = out.vertex_segment[sources[label[v]]];
        ++out.assigned_outside;
      }
    }
  }
  // Features belong to a segment they are a corner of (their weights are exact anyway).
  std::vector<int> count(out.triangles.rows(), 0);
  for (int v = 0; v < nv; ++v)
    if (out.vertex_segment[v] >= 0) ++count[out.vertex_segment[v]];
  out.empty_segments = static_cast<int>(std::count(count.begin(), count.end(), 0));
  return out;
}

}  // namespace facerig
