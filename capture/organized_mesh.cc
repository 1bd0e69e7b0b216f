#include "capture/organized_mesh.h"

#include <array>
#include <cmath>
#include <numeric>
#include <vector>

#include "core/errors.h"

namespace facerig {
namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void Unite(int a, int b) { parent[Find(a)] = Find(b); }
};

}  // namespace

bool OrganizedMeshOptions::Check() const {
  return max_edge_factor >= 1.0 && max_edge_mm > 0.0 && pixel_angle > 0.0 &&
         std::isfinite(pixel_angle) && min_component_faces >= 0;
}

Mesh RemoveSmallComponents(const Mesh& mesh, int min_faces) {
  if (min_faces <= 1 || mesh.num_faces() == 0) {
    std::vector<bool> keep(mesh.num_faces(), true);
    return SubMesh(mesh, keep);
  }
  UnionFind uf(mesh.num_vertices());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    uf.Unite(mesh.F(f, 0), mesh.F(f, 1));
    uf.Unite(mesh.F(f, 0), mesh.F(f, 2));
  }
  std::vector<int> count(mesh.num_vertices(), 0);
  for (int f = 0; f < mesh.num_faces(); ++f) ++count[uf.Find(mesh.F(f, 0))];
  std::vector<bool> keep(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) keep[f] = count[uf.Find(mesh.F(f, 0))] >= min_faces;
  return SubMesh(mesh, keep);
}

Mesh MeshOrganizedPoints(const cv::Mat& points_in, const cv::Mat& colors,
                         const Eigen::Vector3d& viewpoint, const OrganizedMeshOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "organized mesh options are out of range, MeshOrganizedPoints; use "
        "max_edge_factor >= 1, max_edge_mm > 0, pixel_angle > 0");
  }
  if (points_in.empty() || (points_in.type() != CV_64FC3 && points_in.type() != CV_32FC3)) {
    throw InvalidInput(
        "point grid is empty or not CV_64FC3/CV_32FC3, MeshOrganizedPoints; "
        "pass an H x W grid of 3D points");
  }
  if (!colors.empty() && (colors.type() != CV_8UC3 || colors.size() != points_in.size())) {
    throw InvalidInput(
        "colour grid does not match the point grid, MeshOrganizedPoints; pass an "
        "H x W CV_8UC3 image or none");
  }
  cv::Mat points;
  points_in.convertTo(points, CV_64FC3);
  const int h = points.rows, w = points.cols;
  std::vector<int> index(static_cast<size_t>(h) * w, -1);
  std::vector<Eigen::Vector3d> pos;
  for (int y = 0; y < h; ++y) {
    const cv::Vec3d* row = points.ptr<cv::Vec3d>(y);
    for (int x = 0; x < w; ++x) {
      const cv::Vec3d& p = row[x];
      if (std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2])) {
        index[static_cast<size_t>(y) * w + x] = static_cast<int>(pos.size());
        pos.emplace_back(p[0], p[1], p[2]);
      }
    }
  }
  // Edge test: length against the spacing expected at the edge's distance from the viewpoint.
  auto edge_ok = [&](int a, int b) {
    const double len = (pos[a] - pos[b]).norm();
    if (len > options.max_edge_mm) return false;
    const double dist = std::min((pos[a] - viewpoint).norm(), (pos[b] - viewpoint).norm());
    return len <= options.max_edge_factor * options.pixel_angle * dist;
  };
  std::vector<std::array<int, 3>> faces;
  faces.reserve(pos.size() * 2);
  for (int y = 0; y + 1 < h; ++y) {
    for (int x = 0; x + 1 < w; ++x) {
      const int a = index[static_cast<size_t>(y) * w + x];
      const int b = index[static_cast<size_t>(y) * w + x + 1];
      const int c = index[static_cast<size_t>(y + 1) * w + x];
      const int d = index[static_cast<size_t>(y + 1) * w + x + 1];
      const int n_valid = (a >= 0) + (b >= 0) + (c >= 0) + (d >= 0);
      auto add = [&](int i, int j, int k) {
        if (edge_ok(i, j) && edge_ok(j, k) && edge_ok(k, i)) faces.push_back({i, j, k});
      };
      // All four triangles below have the same orientation in the image plane.
      if (n_valid == 4) {
        // Split along the shorter diagonal.
        if ((pos[a] - pos[d]).squaredNorm() <= (pos[b] - pos[c]).squaredNorm()) {
          add(a, c, d);
          add(a, d, b);
        } else {
          add(a, c, b);
          add(b, c, d);
        }
      } else if (n_valid == 3) {
        if (a < 0) add(b, c, d);
        if (b < 0) add(a, c, d);
        if (c < 0) add(a, d, b);
        if (d < 0) add(a, c, b);
      }
    }
  }
  // The grid's handedness relative to the viewer is the same for every cell; find it by a vote.
  long long facing = 0;
  for (size_t i = 0; i < faces.size(); i += 7) {
    const auto& f = faces[i];
    const Eigen::Vector3d n = (pos[f[1]] - pos[f[0]]).cross(pos[f[2]] - pos[f[0]]);
    facing += n.dot(viewpoint - pos[f[0]]) >= 0.0 ? 1 : -1;
  }
  const bool flip = facing < 0;

  Mesh mesh;
  mesh.V.resize(static_cast<Eigen::Index>(pos.size()), 3);
  for (size_t i = 0; i < pos.size(); ++i) mesh.V.row(static_cast<Eigen::Index>(i)) = pos[i];
  mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) {
    const auto& f = faces[i];
    mesh.F.row(static_cast<Eigen::Index>(i)) << f[0], flip ? f[2] : f[1], flip ? f[1] : f[2];
  }
  if (!colors.empty()) {
    mesh.C.resize(mesh.V.rows(), 3);
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const int i = index[static_cast<size_t>(y) * w + x];
        if (i < 0) continue;
        const cv::Vec3b bgr = colors.at<cv::Vec3b>(y, x);
        mesh.C.row(i) << bgr[2], bgr[1], bgr[0];
      }
    }
  }
  return RemoveSmallComponents(mesh, options.min_component_faces);
}

}  // namespace facerig
