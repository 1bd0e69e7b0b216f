// Topological segmentation (the paper's "graph-based method"): A* (Hart, Nilsson, Raphael
// 1968) along mesh edges between the two features of every segmentation edge; the paths cut
// the surface; a breadth-first search from a vertex inside each segment collects the vertices
// its three paths enclose. Vertices no segment reaches are the non-expressive area.
#pragma once

#include <vector>

#include "core/mesh.h"
#include "landmarks/sample_features.h"

namespace facerig {

/// Shortest edge path from `from` to `to` (vertex indices, both ends included) by A* with the
/// straight-line distance as the (admissible) heuristic, inside `region` (empty = all).
/// Returns an empty vector when `to` cannot be reached.
std::vector<int> AStarPath(const SurfaceGraph& graph, int from, int to,
                           const std::vector<bool>& region);

struct PathSegmentation {
  /// #V segment enclosing the vertex; -1 outside every segment; vertices on a path get one of
  /// the (at most two) segments of that path's edge.
  std::vector<int> vertex_segment;
  /// #V true for vertices on a path.
  std::vector<bool> on_path;
  /// #V true for vertices of a component reached from two seeds (left at -1, ambiguous);
  /// the other -1 vertices are outside every segment's paths.
  std::vector<bool> leaked;
  /// Segments whose search reached another segment's seed (their paths did not close):
  /// those vertices are left to the geometric method (-1 here).
  int leaked_segments = 0;
  /// Segmentation edges whose A* found no path (disconnected surface).
  int missing_paths = 0;
};

/// `feature_vertices` #F vertex indices; `triangles` #S by 3 feature indices.
PathSegmentation SegmentByPaths(const Mesh& mesh, const SurfaceGraph& graph,
                                const std::vector<int>& feature_vertices,
                                const RowMatrixX3i& triangles, const std::vector<bool>& region);

}  // namespace facerig
