#include "capture/trim_borders.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>

#include "capture/mesh_edit.h"
#include "core/errors.h"

namespace facerig {

bool TrimBordersOptions::Check() const {
  return std::isfinite(border_width_mm) && border_width_mm >= 0 && std::isfinite(spike_threshold) &&
         (spike_threshold == 0 || spike_threshold > 1) && spike_passes >= 0 && spike_passes <= 100;
}

namespace {

int TrimBand(Mesh& mesh, double width) {
  const Adjacency nbr = VertexNeighbors(mesh);
  const std::vector<char> boundary = BoundaryVertices(mesh);
  const int nv = mesh.num_vertices();
  std::vector<double> dist(nv, std::numeric_limits<double>::infinity());
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (int v = 0; v < nv; ++v) {
    if (boundary[v]) {
      dist[v] = 0;
      queue.push({0.0, v});
    }
  }
  while (!queue.empty()) {
    const auto [d, v] = queue.top();
    queue.pop();
    if (d > dist[v] || d >= width) continue;
    for (const int* u = nbr.begin(v); u != nbr.end(v); ++u) {
      const double nd = d + (mesh.V.row(v) - mesh.V.row(*u)).norm();
      if (nd < dist[*u]) {
        dist[*u] = nd;
        queue.push({nd, *u});
      }
    }
  }
  std::vector<bool> remove(mesh.num_faces(), false);
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (dist[mesh.F(f, k)] < width) remove[f] = true;
  return RemoveFaces(mesh, remove);
}

// One spike pass; returns the number of spike vertices whose faces were removed.
int SpikePass(Mesh& mesh, double threshold, int* faces_removed) {
  const Adjacency nbr = VertexNeighbors(mesh);
  const Adjacency vf = VertexFaces(mesh);
  const std::vector<char> boundary = BoundaryVertices(mesh);
  const int nv = mesh.num_vertices();
  // Score of each boundary vertex; a spike is a local maximum (over its boundary neighbours)
  // of the distance from its neighbours' mean, so the tip goes first and the normal
  // vertices next to it (whose longest edge is the spike's) stay.
  std::vector<double> score(nv, 0.0), umbrella(nv, 0.0);
  std::vector<double> ring;
  for (int v = 0; v < nv; ++v) {
    if (!boundary[v] || nbr.size(v) == 0) continue;
    const Eigen::Vector3d p = mesh.V.row(v);
    double longest = 0;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    ring.clear();
    for (const int* u = nbr.begin(v); u != nbr.end(v); ++u) {
      const Eigen::Vector3d q = mesh.V.row(*u);
      longest = std::max(longest, (q - p).norm());
      mean += q;
      for (const int* w = nbr.begin(*u); w != nbr.end(*u); ++w)
        if (*w != v) ring.push_back((mesh.V.row(*w) - mesh.V.row(*u)).norm());
    }
    if (ring.empty()) continue;
    mean /= nbr.size(v);
    auto mid = ring.begin() + ring.size() / 2;
    std::nth_element(ring.begin(), mid, ring.end());
    const double local = *mid;
    if (local <= 0) continue;
    umbrella[v] = (p - mean).norm();
    score[v] = std::max(longest, umbrella[v]) / local;
  }
  std::vector<bool> spike(nv, false);
  int spikes = 0;
  for (int v = 0; v < nv; ++v) {
    if (score[v] <= threshold) continue;
    bool is_max = true;
    for (const int* u = nbr.begin(v); u != nbr.end(v) && is_max; ++u)
      if (score[*u] > threshold && umbrella[*u] > umbrella[v]) is_max = false;
    if (is_max) {
      spike[v] = true;
      ++spikes;
    }
  }
  if (spikes == 0) return 0;
  std::vector<bool> remove(mesh.num_faces(), false);
  for (int v = 0; v < nv; ++v)
    if (spike[v])
      for (const int* f = vf.begin(v); f != vf.end(v); ++f) remove[*f] = true;
  *faces_removed += RemoveFaces(mesh, remove);
  return spikes;
}

}  // namespace

TrimBordersResult TrimBorders(Mesh& mesh, const TrimBordersOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid TrimBordersOptions, border trimming; use border_width_mm >= 0, "
        "spike_threshold 0 or > 1, spike_passes in [0, 100]");
  }
  TrimBordersResult result;
  if (options.border_width_mm > 0)
    result.border_faces_removed = TrimBand(mesh, options.border_width_mm);
  if (options.spike_threshold > 0) {
    for (int pass = 0; pass < options.spike_passes; ++pass) {
      const int found = SpikePass(mesh, options.spike_threshold, &result.spike_faces_removed);
      result.spikes += found;
      if (found == 0) break;
    }
  }
  return result;
}

}  // namespace facerig
