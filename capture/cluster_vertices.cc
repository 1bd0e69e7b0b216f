// Vertex clustering (see capture/cluster_vertices.h).
#include "capture/cluster_vertices.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>
#include <vector>

#include "core/errors.h"

namespace facerig {

bool ClusterVerticesOptions::Check() const { return cell_mm > 0 && std::isfinite(cell_mm); }

ClusterVerticesResult ClusterVertices(const Mesh& mesh, const ClusterVerticesOptions& options) {
  if (!options.Check()) throw InvalidInput("vertex clustering options out of range, ClusterVertices");
  if (!mesh.V.allFinite()) throw InvalidInput("mesh has non-finite positions, ClusterVertices");
  const int nv = mesh.num_vertices();
  const bool colour = mesh.C.rows() == nv && nv > 0;
  const Eigen::RowVector3d lo = nv > 0 ? Eigen::RowVector3d(mesh.V.colwise().minCoeff())
                                       : Eigen::RowVector3d::Zero();
  // Cell of each vertex, numbered in order of first appearance (keeps the output's order stable).
  std::unordered_map<long long, int> cell_of_key;
  std::vector<int> cell(nv);
  std::vector<Eigen::RowVector3d> sum;
  std::vector<Eigen::RowVector3d> colour_sum;
  std::vector<int> count;
  for (int v = 0; v < nv; ++v) {
    const Eigen::RowVector3d g = ((mesh.V.row(v) - lo) / options.cell_mm).array().floor();
    const long long key = (static_cast<long long>(g(0)) * 1000003LL + static_cast<long long>(g(1))) *
                              1000003LL +
                          static_cast<long long>(g(2));
    const auto [it, added] = cell_of_key.emplace(key, static_cast<int>(sum.size()));
    if (added) {
      sum.emplace_back(Eigen::RowVector3d::Zero());
      colour_sum.emplace_back(Eigen::RowVector3d::Zero());
      count.push_back(0);
    }
    cell[v] = it->second;
    sum[it->second] += mesh.V.row(v);
    if (colour) colour_sum[it->second] += mesh.C.row(v).cast<double>();
    ++count[it->second];
  }
  ClusterVerticesResult r;
  r.cells = static_cast<int>(sum.size());
  r.mesh.V.resize(r.cells, 3);
  if (colour) r.mesh.C.resize(r.cells, 3);
  for (int c = 0; c < r.cells; ++c) {
    r.mesh.V.row(c) = sum[c] / count[c];
    if (colour)
      r.mesh.C.row(c) = (colour_sum[c] / count[c]).array().round().cast<std::uint8_t>().matrix();
  }
  std::vector<std::array<int, 3>> faces;
  faces.reserve(mesh.num_faces());
  std::unordered_map<long long, char> seen;  // a face's sorted corners
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const std::array<int, 3> t = {cell[mesh.F(f, 0)], cell[mesh.F(f, 1)], cell[mesh.F(f, 2)]};
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    std::array<int, 3> s = t;
    std::sort(s.begin(), s.end());
    const long long key = (static_cast<long long>(s[0]) * r.cells + s[1]) * r.cells + s[2];
    if (!seen.emplace(key, 1).second) continue;
    faces.push_back(t);
  }
  r.mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) r.mesh.F(static_cast<Eigen::Index>(f), k) = faces[f][k];
  return r;
}

}  // namespace facerig
