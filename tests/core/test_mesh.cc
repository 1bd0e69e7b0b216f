// Tests of the mesh type, topology statistics and the OpenMesh adapter.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>

#include "core/errors.h"
#include "core/mesh.h"
#include "core/mesh_io.h"
#include "core/openmesh_adapter.h"
#include "core/topology.h"

namespace facerig {
namespace {

// A 2x2-quad grid (9 vertices, 8 triangles) in the z=0 plane, 10 mm spacing.
Mesh Grid(int n = 3) {
  Mesh m;
  m.V.resize(n * n, 3);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) m.V.row(j * n + i) << 10.0 * i, 10.0 * j, 0.0;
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

Mesh Append(const Mesh& a, const Mesh& b, const Eigen::Vector3d& offset) {
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, (b.V.rowwise() + offset.transpose());
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return m;
}

TEST(Topology, GridIsOneDiskWithOneBoundaryLoop) {
  const TopologyStats s = ComputeTopologyStats(Grid());
  EXPECT_EQ(s.vertices, 9);
  EXPECT_EQ(s.faces, 8);
  EXPECT_EQ(s.edges, 16);
  EXPECT_EQ(s.components, 1);
  EXPECT_EQ(s.boundary_loops, 1);
  EXPECT_EQ(s.boundary_edges, 8);
  EXPECT_EQ(s.nonmanifold_edges, 0);
  EXPECT_EQ(s.nonmanifold_vertices, 0);
  EXPECT_EQ(s.degenerate_faces, 0);
  EXPECT_EQ(s.duplicate_faces, 0);
  EXPECT_DOUBLE_EQ(s.bbox_max.x(), 20.0);
  const auto loops = BoundaryLoops(Grid());
  ASSERT_EQ(loops.size(), 1u);
  EXPECT_EQ(loops[0].size(), 8u);
}

TEST(Topology, CountsDefects) {
  Mesh m = Append(Grid(), Grid(), Eigen::Vector3d(100, 0, 0));
  EXPECT_EQ(ComputeTopologyStats(m).components, 2);
  // A fin: a third face on the interior edge (0, 4) of the first grid.
  const int apex = m.num_vertices();
  m.V.conservativeResize(apex + 2, 3);
  m.V.row(apex) << 5, 5, 10;
  m.V.row(apex + 1) << 5, 5, 20;  // isolated vertex
  m.F.conservativeResize(m.F.rows() + 3, 3);
  m.F.row(m.F.rows() - 3) << 0, 4, apex;
  m.F.row(m.F.rows() - 2) << 1, 4, 0;  // a repeat of face (0, 1, 4)
  m.F.row(m.F.rows() - 1) << 2, 2, 5;  // degenerate: repeated index
  const TopologyStats s = ComputeTopologyStats(m);
  EXPECT_EQ(s.nonmanifold_edges, 2);  // (0,4) has 3 faces and (0,1) / (1,4) share the duplicate
  EXPECT_EQ(s.duplicate_faces, 1);
  EXPECT_EQ(s.degenerate_faces, 1);
  EXPECT_EQ(s.isolated_vertices, 1);
}

TEST(Topology, BowTieVertexIsNonManifold) {
  Mesh m;
  m.V.resize(5, 3);
  m.V << 0, 0, 0, 1, 0, 0, 0, 1, 0, -1, 0, 0, 0, -1, 0;
  m.F.resize(2, 3);
  m.F << 0, 1, 2, 0, 3, 4;
  const TopologyStats s = ComputeTopologyStats(m);
  EXPECT_EQ(s.nonmanifold_vertices, 1);
  EXPECT_EQ(s.components, 1);
  EXPECT_EQ(s.boundary_loops, 1);  // both triangles' boundaries meet at vertex 0
}

TEST(Mesh, ValidateRejectsBadIndicesAndNaN) {
  Mesh m = Grid();
  EXPECT_NO_THROW(ValidateMesh(m, "grid"));
  m.F(3, 1) = 99;
  EXPECT_THROW(ValidateMesh(m, "grid"), InvalidInput);
  m = Grid();
  m.V(2, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ValidateMesh(m, "grid"), InvalidInput);
  EXPECT_THROW(ValidateMesh(Mesh{}, "empty"), InvalidInput);
}

TEST(Mesh, NormalsOfAPlanePointUp) {
  const RowMatrixX3d n = ComputeVertexNormals(Grid());
  for (int v = 0; v < n.rows(); ++v) EXPECT_NEAR(n(v, 2), 1.0, 1e-12);
}

TEST(Mesh, SubMeshKeepsOrderAndMapsIndices) {
  const Mesh m = Append(Grid(), Grid(), Eigen::Vector3d(100, 0, 0));
  std::vector<bool> keep(m.num_faces(), false);
  for (int f = 8; f < 16; ++f) keep[f] = true;
  std::vector<int> old_from_new;
  const Mesh sub = SubMesh(m, keep, &old_from_new);
  EXPECT_EQ(sub.num_vertices(), 9);
  EXPECT_EQ(sub.num_faces(), 8);
  EXPECT_EQ(old_from_new.front(), 9);
  EXPECT_DOUBLE_EQ(sub.V(0, 0), 100.0);
}

TEST(Mesh, ChecksumChangesWithGeometry) {
  Mesh a = Grid();
  const std::string h = MeshChecksum(a);
  EXPECT_EQ(h.size(), 64u);
  EXPECT_EQ(h, MeshChecksum(Grid()));
  a.V(4, 2) += 1e-9;
  EXPECT_NE(h, MeshChecksum(a));
}

TEST(OpenMeshAdapter, KeepsVertexIndicesAndRejectsNonManifold) {
  Mesh m = Grid();
  TriMesh tri = ToTriMesh(m);
  EXPECT_EQ(tri.n_vertices(), 9u);
  EXPECT_EQ(tri.n_faces(), 8u);
  EXPECT_DOUBLE_EQ(tri.point(TriMesh::VertexHandle(5))[0], m.V(5, 0));
  const Mesh back = FromTriMesh(tri, false);
  EXPECT_EQ((back.V - m.V).norm(), 0.0);
  EXPECT_EQ((back.F - m.F).norm(), 0);
  m.F.conservativeResize(m.F.rows() + 1, 3);
  m.F.row(m.F.rows() - 1) << 0, 4, 1;  // third face on edge (0, 4) with a flipped orientation
  EXPECT_THROW(ToTriMesh(m), InvalidInput);
}

// The ICT-FaceKit neutral: component count agrees with an independent count made here by
// parsing the OBJ's face lines directly and flood-filling the vertex graph.
TEST(RealData, IctNeutralComponentsMatchIndependentCount) {
  const std::string path = std::string(FACERIG_SHARED_DATA) + "/ict-facekit/generic_neutral_mesh.obj";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "ICT-FaceKit not found at " << path;
  const Mesh mesh = ReadMesh(path);
  ASSERT_EQ(mesh.num_vertices(), 26719);
  const TopologyStats s = ComputeTopologyStats(mesh);

  std::ifstream in(path);
  std::string line;
  int nv = 0;
  std::vector<std::vector<int>> adj;
  std::vector<std::vector<int>> faces;
  while (std::getline(in, line)) {
    if (line.rfind("v ", 0) == 0) ++nv;
    if (line.rfind("f ", 0) != 0) continue;
    std::istringstream ss(line.substr(2));
    std::string tok;
    std::vector<int> f;
    while (ss >> tok) f.push_back(std::stoi(tok.substr(0, tok.find('/'))) - 1);
    faces.push_back(f);
  }
  adj.resize(nv);
  std::vector<char> used(nv, 0);
  for (const auto& f : faces)
    for (size_t k = 0; k < f.size(); ++k) {
      adj[f[k]].push_back(f[(k + 1) % f.size()]);
      adj[f[(k + 1) % f.size()]].push_back(f[k]);
      used[f[k]] = 1;
    }
  std::vector<char> seen(nv, 0);
  int components = 0;
  for (int v = 0; v < nv; ++v) {
    if (seen[v] || !used[v]) continue;
    ++components;
    std::vector<int> stack{v};
    seen[v] = 1;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      for (int w : adj[u])
        if (!seen[w]) seen[w] = 1, stack.push_back(w);
    }
  }
  EXPECT_EQ(s.components, components);
  EXPECT_GT(components, 10);  // face, head, sockets, teeth, eyes, lashes...
  EXPECT_EQ(s.nonmanifold_edges, 0);
}

}  // namespace
}  // namespace facerig
