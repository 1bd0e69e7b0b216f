#include "register/surface_locator.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace facerig {

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

// ---------------------------------------------------------------------------------------
// SurfaceLocator

SurfaceLocator::SurfaceLocator(const Mesh& mesh) : mesh_(mesh) {
  if (mesh.num_faces() == 0 || mesh.num_vertices() == 0)
    throw InvalidInput("surface has no faces, SurfaceLocator; give a triangle mesh");
  const auto [lo, hi] = BoundingBox(mesh);
  double edge = 0;
  for (int f = 0; f < mesh.num_faces(); ++f)
    edge += (mesh.V.row(mesh.F(f, 0)) - mesh.V.row(mesh.F(f, 1))).norm();
  edge /= mesh.num_faces();
  const Eigen::Vector3d ext = (hi - lo).cwiseMax(1e-9);
  // About 2 mean edges per cell, at most ~2M cells.
  cell_ = std::max(2.0 * edge, 1e-9);
  while ((ext / cell_).array().ceil().prod() > 2e6) cell_ *= 1.5;
  origin_ = lo;
  for (int k = 0; k < 3; ++k) dims_[k] = std::max(1, static_cast<int>(std::ceil(ext[k] / cell_)));
  const size_t ncell = static_cast<size_t>(dims_.x()) * dims_.y() * dims_.z();
  std::vector<int> count(ncell + 1, 0);
  auto cell_range = [&](int f, Eigen::Vector3i& c0, Eigen::Vector3i& c1) {
    Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                    c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d mn = a.cwiseMin(b).cwiseMin(c), mx = a.cwiseMax(b).cwiseMax(c);
    for (int k = 0; k < 3; ++k) {
      c0[k] =
          std::clamp(static_cast<int>(std::floor((mn[k] - origin_[k]) / cell_)), 0, dims_[k] - 1);
      c1[k] =
          std::clamp(static_cast<int>(std::floor((mx[k] - origin_[k]) / cell_)), 0, dims_[k] - 1);
    }
  };
  Eigen::Vector3i c0, c1;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> fill;
    if (pass == 1) {
      cell_offset_.assign(ncell + 1, 0);
      for (size_t i = 0; i < ncell; ++i) cell_offset_[i + 1] = cell_offset_[i] + count[i];
      cell_faces_.resize(cell_offset_[ncell]);
      fill.assign(cell_offset_.begin(), cell_offset_.end() - 1);
    }
    for (int f = 0; f < mesh.num_faces(); ++f) {
      cell_range(f, c0, c1);
      for (int z = c0.z(); z <= c1.z(); ++z)
        for (int y = c0.y(); y <= c1.y(); ++y)
          for (int x = c0.x(); x <= c1.x(); ++x) {
            const int ci = CellIndex(x, y, z);
            if (pass == 0)
              ++count[ci];
            else
              cell_faces_[fill[ci]++] = f;
          }
    }
  }
}

SurfaceLocator::Hit SurfaceLocator::Closest(const Eigen::Vector3d& p, double max_distance,
                                            int hint_face) const {
  Hit best;
  double best_d2 = max_distance < kInf ? max_distance * max_distance : kInf;
  auto test = [&](int f) {
    const Eigen::Vector3d q = ClosestPointOnTriangle(p, mesh_.V.row(mesh_.F(f, 0)),
                                                mesh_.V.row(mesh_.F(f, 1)), mesh_.V.row(mesh_.F(f, 2)));
    const double d2 = (q - p).squaredNorm();
    if (d2 < best_d2 || (best.face < 0 && d2 <= best_d2) || (d2 == best_d2 && f < best.face)) {
      best_d2 = d2;
      best.face = f;
      best.point = q;
    }
  };
  if (hint_face >= 0 && hint_face < mesh_.num_faces()) test(hint_face);
  Eigen::Vector3i pc;
  for (int k = 0; k < 3; ++k) pc[k] = static_cast<int>(std::floor((p[k] - origin_[k]) / cell_));
  // Distance from p to the grid box, so that rings start where cells exist.
  const int max_ring =
      dims_.maxCoeff() + std::max({std::abs(pc.x()), std::abs(pc.y()), std::abs(pc.z())}) + 1;
  // Squared distance from p to cell (x, y, z): cells farther than the best so far are skipped.
  auto cell_d2 = [&](int x, int y, int z) {
    const Eigen::Vector3d lo = origin_ + cell_ * Eigen::Vector3d(x, y, z);
    const Eigen::Vector3d d = (lo - p).cwiseMax(p - lo - Eigen::Vector3d::Constant(cell_));
    return d.cwiseMax(0.0).squaredNorm();
  };
  for (int r = 0; r <= max_ring; ++r) {
    // Every point in ring r is at least (r - 1) * cell away from p.
    const double lower = (r - 1) * cell_;
    if (lower > 0 && lower * lower > best_d2) break;
    for (int z = pc.z() - r; z <= pc.z() + r; ++z) {
      if (z < 0 || z >= dims_.z()) continue;
      for (int y = pc.y() - r; y <= pc.y() + r; ++y) {
        if (y < 0 || y >= dims_.y()) continue;
        const bool shell_yz = std::abs(z - pc.z()) == r || std::abs(y - pc.y()) == r;
        for (int x = pc.x() - r; x <= pc.x() + r; ++x) {
          if (x < 0 || x >= dims_.x()) continue;
          if (!shell_yz && std::abs(x - pc.x()) != r) continue;
          if (cell_d2(x, y, z) > best_d2) continue;
          const int ci = CellIndex(x, y, z);
          for (int i = cell_offset_[ci]; i < cell_offset_[ci + 1]; ++i) test(cell_faces_[i]);
        }
      }
    }
  }
  if (best.face >= 0) best.distance = std::sqrt(best_d2);
  return best;
}

}  // namespace facerig
