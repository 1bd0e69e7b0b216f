#include "capture/denoise.h"

#include <cmath>

#include "capture/mesh_edit.h"
#include "core/errors.h"

namespace facerig {

bool DenoiseOptions::Check() const {
  return iterations >= 0 && iterations <= 100 && std::isfinite(spatial_sigma_edges) &&
         spatial_sigma_edges > 0;
}

DenoiseResult Denoise(Mesh& mesh, const DenoiseOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid DenoiseOptions, denoising; use iterations in [0, 100] and "
        "spatial_sigma_edges > 0");
  }
  DenoiseResult result;
  if (options.iterations == 0 || mesh.num_faces() == 0) return result;
  const int nv = mesh.num_vertices();
  const Adjacency nbr = VertexNeighbors(mesh);
  const std::vector<char> boundary = BoundaryVertices(mesh);
  const RowMatrixX3d original = mesh.V;
  // Two-ring neighbourhoods (the one-ring alone is too small for a stable height estimate).
  std::vector<int> mark(nv, -1);
  std::vector<int> ring;
  for (int it = 0; it < options.iterations; ++it) {
    const RowMatrixX3d normals = ComputeVertexNormals(mesh);
    RowMatrixX3d next = mesh.V;
    for (int v = 0; v < nv; ++v) {
      if (nbr.size(v) == 0 || (options.fix_boundary && boundary[v])) continue;
      const Eigen::Vector3d p = mesh.V.row(v);
      const Eigen::Vector3d n = normals.row(v);
      if (n.squaredNorm() == 0) continue;
      ring.clear();
      const int stamp = it * nv + v;
      mark[v] = stamp;
      double edge_sum = 0;
      for (const int* u = nbr.begin(v); u != nbr.end(v); ++u) {
        edge_sum += (mesh.V.row(*u) - mesh.V.row(v)).norm();
        if (mark[*u] != stamp) {
          mark[*u] = stamp;
          ring.push_back(*u);
        }
      }
      const size_t first_ring = ring.size();
      for (size_t i = 0; i < first_ring; ++i)
        for (const int* w = nbr.begin(ring[i]); w != nbr.end(ring[i]); ++w)
          if (mark[*w] != stamp) {
            mark[*w] = stamp;
            ring.push_back(*w);
          }
      const double sigma_c = options.spatial_sigma_edges * edge_sum / nbr.size(v);
      // Height kernel width: the spread of the neighbours' heights (adapts to the noise).
      double h_mean = 0, h_sq = 0;
      int count = 0;
      for (int q : ring) {
        const Eigen::Vector3d d = mesh.V.row(q).transpose() - p;
        if (d.norm() > 2 * sigma_c) continue;
        const double h = n.dot(d);
        h_mean += h;
        h_sq += h * h;
        ++count;
      }
      if (count < 3) continue;
      h_mean /= count;
      const double sigma_s =
          std::max(std::sqrt(std::max(h_sq / count - h_mean * h_mean, 0.0)), 1e-6 * sigma_c);
      double sum = 0, norm = 0;
      for (int q : ring) {
        const Eigen::Vector3d d = mesh.V.row(q).transpose() - p;
        const double t = d.norm();
        if (t > 2 * sigma_c) continue;
        const double h = n.dot(d);
        const double w =
            std::exp(-t * t / (2 * sigma_c * sigma_c)) * std::exp(-h * h / (2 * sigma_s * sigma_s));
        sum += w * h;
        norm += w;
      }
      if (norm > 0) next.row(v) = (p + n * (sum / norm)).transpose();
    }
    mesh.V = next;
    ++result.iterations;
  }
  double total = 0;
  for (int v = 0; v < nv; ++v) {
    const double d = (mesh.V.row(v) - original.row(v)).norm();
    total += d;
    result.max_displacement_mm = std::max(result.max_displacement_mm, d);
  }
  result.mean_displacement_mm = nv > 0 ? total / nv : 0;
  if (mesh.has_normals()) UpdateNormals(mesh);
  return result;
}

}  // namespace facerig
