#include "core/point_grid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"

namespace facerig {

PointGrid::PointGrid(const RowMatrixX3d& points, double cell) : points_(points), cell_(cell) {
  if (!(cell > 0.0) || !std::isfinite(cell)) {
    throw InvalidInput("grid cell must be positive, PointGrid; pass a positive cell size");
  }
  const int n = static_cast<int>(points.rows());
  if (n == 0) {
    origin_.setZero();
    nx_ = ny_ = nz_ = 1;
    cell_start_.assign(2, 0);
    return;
  }
  Eigen::Vector3d lo = points.colwise().minCoeff().transpose();
  Eigen::Vector3d hi = points.colwise().maxCoeff().transpose();
  // Keep the grid at most ~2^21 cells per axis product by growing the cell if needed.
  Eigen::Vector3d ext = hi - lo;
  double vol_cells = 1.0;
  for (int k = 0; k < 3; ++k) vol_cells *= std::floor(ext[k] / cell_) + 1.0;
  const double max_cells = 8.0 * n + 1024.0;
  if (vol_cells > max_cells) cell_ *= std::cbrt(vol_cells / max_cells) * 1.01;
  origin_ = lo;
  nx_ = static_cast<long long>(std::floor(ext[0] / cell_)) + 1;
  ny_ = static_cast<long long>(std::floor(ext[1] / cell_)) + 1;
  nz_ = static_cast<long long>(std::floor(ext[2] / cell_)) + 1;
  const long long ncell = nx_ * ny_ * nz_;
  std::vector<int> key(n);
  std::vector<int> count(ncell + 1, 0);
  for (int i = 0; i < n; ++i) {
    long long ix = static_cast<long long>((points(i, 0) - lo[0]) / cell_);
    long long iy = static_cast<long long>((points(i, 1) - lo[1]) / cell_);
    long long iz = static_cast<long long>((points(i, 2) - lo[2]) / cell_);
    ix = std::clamp(ix, 0LL, nx_ - 1);
    iy = std::clamp(iy, 0LL, ny_ - 1);
    iz = std::clamp(iz, 0LL, nz_ - 1);
    key[i] = static_cast<int>(Key(ix, iy, iz));
    ++count[key[i] + 1];
  }
  for (long long c = 0; c < ncell; ++c) count[c + 1] += count[c];
  cell_start_ = count;
  order_.resize(n);
  std::vector<int> fill(count.begin(), count.end() - 1);
  for (int i = 0; i < n; ++i) order_[fill[key[i]]++] = i;
}

long long PointGrid::Key(long long ix, long long iy, long long iz) const {
  return (iz * ny_ + iy) * nx_ + ix;
}

void PointGrid::Radius(const Eigen::Vector3d& q, double radius, std::vector<int>* out) const {
  out->clear();
  if (order_.empty()) return;
  const double r2 = radius * radius;
  auto lo_idx = [&](int k, long long n) {
    return std::clamp(static_cast<long long>(std::floor((q[k] - radius - origin_[k]) / cell_)),
                      0LL, n - 1);
  };
  auto hi_idx = [&](int k, long long n) {
    return std::clamp(static_cast<long long>(std::floor((q[k] + radius - origin_[k]) / cell_)),
                      0LL, n - 1);
  };
  if (q[0] + radius < origin_[0] || q[1] + radius < origin_[1] || q[2] + radius < origin_[2])
    return;
  const long long x0 = lo_idx(0, nx_), x1 = hi_idx(0, nx_);
  const long long y0 = lo_idx(1, ny_), y1 = hi_idx(1, ny_);
  const long long z0 = lo_idx(2, nz_), z1 = hi_idx(2, nz_);
  for (long long iz = z0; iz <= z1; ++iz)
    for (long long iy = y0; iy <= y1; ++iy)
      for (long long ix = x0; ix <= x1; ++ix) {
        const long long c = Key(ix, iy, iz);
        for (int s = cell_start_[c]; s < cell_start_[c + 1]; ++s) {
          const int i = order_[s];
          const double dx = points_(i, 0) - q[0], dy = points_(i, 1) - q[1],
                       dz = points_(i, 2) - q[2];
          if (dx * dx + dy * dy + dz * dz <= r2) out->push_back(i);
        }
      }
}

int PointGrid::Nearest(const Eigen::Vector3d& q, double max_radius, double* dist) const {
  std::vector<int> cand;
  // Grow the search radius geometrically so typical queries stay local.
  double r = std::min(max_radius, cell_);
  while (true) {
    Radius(q, r, &cand);
    if (!cand.empty() || r >= max_radius) break;
    r = std::min(max_radius, r * 2.0);
  }
  int best = -1;
  double best_d2 = std::numeric_limits<double>::infinity();
  for (int i : cand) {
    const double d2 = (points_.row(i).transpose() - q).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = i;
    }
  }
  if (dist) *dist = best >= 0 ? std::sqrt(best_d2) : std::numeric_limits<double>::infinity();
  return best;
}

}  // namespace facerig
