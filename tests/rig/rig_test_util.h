// Synthetic surfaces for the rig tests.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <vector>

#include "core/mesh.h"
#include "landmarks/features_io.h"
#include "landmarks/sample_features.h"

namespace facerig::testing {

/// nx by ny grid (cell h mm) over the xy-plane with height z = height(x, y), each cell split
/// into two triangles (alternating diagonals), counter-clockwise seen from +z. With `slit`,
/// the faces of a horizontal strip through the middle are left out (an "opening").
inline Mesh HeightField(int nx, int ny, double h,
                        const std::function<double(double, double)>& height, bool slit = false) {
  Mesh m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) m.V.row(j * (nx + 1) + i) << i * h, j * h, height(i * h, j * h);
  std::vector<Eigen::Vector3i> f;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (slit && j == ny / 2 && i >= nx / 4 && i < 3 * nx / 4) continue;
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      if ((i + j) % 2 == 0) {
        f.emplace_back(a, b, d);
        f.emplace_back(a, d, c);
      } else {
        f.emplace_back(a, b, c);
        f.emplace_back(b, d, c);
      }
    }
  }
  m.F.resize(f.size(), 3);
  for (size_t k = 0; k < f.size(); ++k) m.F.row(k) = f[k].transpose();
  return m;
}

/// A spherical-cap-like bump of radius R over a 60 x 60 mm patch.
inline Mesh Bump(int n = 60, bool slit = false) {
  const double h = 60.0 / n;
  return HeightField(
      n, n, h,
      [](double x, double y) {
        const double R = 80.0;
        const double r2 = (x - 30.0) * (x - 30.0) + (y - 30.0) * (y - 30.0);
        return std::sqrt(R * R - r2) - R;
      },
      slit);
}

inline Features SampledFeatures(const Mesh& m, int count) {
  SampleFeaturesOptions o;
  o.count = count;
  return SampleFeatures(m, {}, {}, {}, o);
}

}  // namespace facerig::testing
