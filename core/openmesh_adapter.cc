#include "core/openmesh_adapter.h"

#include <string>

#include "core/errors.h"

namespace facerig {

TriMesh ToTriMesh(const Mesh& mesh) {
  ValidateMesh(mesh, "conversion to a halfedge mesh");
  TriMesh tri;
  tri.reserve(mesh.num_vertices(), 3 * mesh.num_faces(), mesh.num_faces());
  const bool colors = mesh.has_colors();
  for (int v = 0; v < mesh.num_vertices(); ++v) {
    auto vh = tri.add_vertex(TriMesh::Point(mesh.V(v, 0), mesh.V(v, 1), mesh.V(v, 2)));
    if (colors) tri.set_color(vh, TriMesh::Color(mesh.C(v, 0), mesh.C(v, 1), mesh.C(v, 2)));
  }
  const bool uvs = mesh.has_uvs();
  // OpenMesh prints complex-edge warnings to its log; we report the first failure ourselves.
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const TriMesh::VertexHandle a(mesh.F(f, 0)), b(mesh.F(f, 1)), c(mesh.F(f, 2));
    if (a == b || b == c || a == c) {
      throw InvalidInput("face " + std::to_string(f) +
                         " repeats a vertex, halfedge conversion; run facerig clean first");
    }
    auto fh = tri.add_face(a, b, c);
    if (!fh.is_valid()) {
      throw InvalidInput("face " + std::to_string(f) +
                         " makes a non-manifold edge or vertex, halfedge conversion; run facerig "
                         "clean first");
    }
    if (uvs) {
      int k = 0;
      for (auto fh_it = tri.fh_iter(fh); fh_it.is_valid(); ++fh_it) {
        // The halfedge pointing into corner vertex to_vertex carries that corner's UV.
        const int to = tri.to_vertex_handle(*fh_it).idx();
        for (k = 0; k < 3; ++k)
          if (mesh.F(f, k) == to) break;
        const int t = mesh.FUV(f, k);
        tri.set_texcoord2D(*fh_it, TriMesh::TexCoord2D(mesh.UV(t, 0), mesh.UV(t, 1)));
      }
    }
  }
  tri.update_normals();
  return tri;
}

Mesh FromTriMesh(TriMesh& tri, bool with_colors) {
  if (tri.has_vertex_status()) tri.garbage_collection();
  Mesh mesh;
  mesh.V.resize(tri.n_vertices(), 3);
  if (with_colors) mesh.C.resize(tri.n_vertices(), 3);
  for (auto vh : tri.vertices()) {
    const auto p = tri.point(vh);
    mesh.V.row(vh.idx()) << p[0], p[1], p[2];
    if (with_colors) {
      const auto c = tri.color(vh);
      mesh.C.row(vh.idx()) << c[0], c[1], c[2];
    }
  }
  mesh.F.resize(tri.n_faces(), 3);
  for (auto fh : tri.faces()) {
    int k = 0;
    for (auto v : tri.fv_range(fh)) mesh.F(fh.idx(), k++) = v.idx();
  }
  return mesh;
}

}  // namespace facerig
