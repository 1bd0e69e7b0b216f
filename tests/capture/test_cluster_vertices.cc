// Vertex clustering (capture/cluster_vertices.h): a fine sheet and a scan-like dome reduce to
// one watertight-inside surface of about the same area, colours averaged, bad input refused.
#include <gtest/gtest.h>

#include <cmath>

#include "capture/cluster_vertices.h"
#include "core/errors.h"
#include "core/topology.h"

namespace facerig {
namespace {

// An n x n grid of `step` mm, lifted onto a dome of radius `radius` (0 = flat), coloured by x.
Mesh Grid(int n, double step, double radius) {
  Mesh m;
  m.V.resize(n * n, 3);
  m.C.resize(n * n, 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const double x = (i - n / 2) * step, y = (j - n / 2) * step;
      const double z = radius > 0 ? std::sqrt(std::max(0.0, radius * radius - x * x - y * y)) : 0.0;
      m.V.row(j * n + i) << x, y, z;
      m.C.row(j * n + i) << static_cast<std::uint8_t>(i * 255 / (n - 1)), 100, 50;
    }
  m.F.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < n; ++j)
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i, b = a + 1, c = a + n, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

double Area(const Mesh& m) {
  double area = 0;
  for (int f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    area += 0.5 * (b - a).cross(c - a).norm();
  }
  return area;
}

TEST(ClusterVertices, SheetAndDomeKeepTheirSurface) {
  for (const double radius : {0.0, 90.0}) {
    const Mesh in = Grid(121, 0.8, radius);
    ClusterVerticesOptions o;
    o.cell_mm = 3.0;
    const ClusterVerticesResult r = ClusterVertices(in, o);
    EXPECT_EQ(r.cells, r.mesh.num_vertices());
    EXPECT_LT(r.mesh.num_vertices(), in.num_vertices() / 8) << radius;  // 0.8 mm edges, 3 mm cells
    EXPECT_GT(r.mesh.num_faces(), r.mesh.num_vertices()) << radius;
    // The surface's area within a few per cent (the border loses up to half a cell), and one
    // boundary loop: the outside, no holes inside.
    EXPECT_NEAR(Area(r.mesh) / Area(in), 1.0, 0.06) << radius;
    EXPECT_EQ(BoundaryLoops(r.mesh).size(), 1u) << radius;
    // Colours are the cells' means: red follows x.
    ASSERT_EQ(r.mesh.C.rows(), r.mesh.num_vertices());
    for (int v = 0; v < r.mesh.num_vertices(); ++v) {
      const double expect = (r.mesh.V(v, 0) / 0.8 + 60) * 255.0 / 120.0;
      EXPECT_NEAR(r.mesh.C(v, 0), expect, 12.0) << v;
    }
  }
}

TEST(ClusterVertices, BadInputIsRefused) {
  Mesh m = Grid(5, 1.0, 0.0);
  ClusterVerticesOptions o;
  o.cell_mm = 0;
  EXPECT_THROW(ClusterVertices(m, o), InvalidInput);
  m.V(3, 1) = std::nan("");
  EXPECT_THROW(ClusterVertices(m), InvalidInput);
  EXPECT_EQ(ClusterVertices(Mesh()).mesh.num_vertices(), 0);
}

}  // namespace
}  // namespace facerig
