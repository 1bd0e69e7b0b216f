// OpenMesh's property containers default-construct VectorT (deliberately uninitialised),
// which GCC 12 reports as maybe-uninitialized inside the standard library; not our code.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include "capture/decimate.h"

#include <OpenMesh/Tools/Decimater/McDecimaterT.hh>
#include <OpenMesh/Tools/Decimater/ModNormalFlippingT.hh>
#include <OpenMesh/Tools/Decimater/ModQuadricT.hh>
#include <cmath>

#include "core/errors.h"
#include "core/openmesh_adapter.h"

namespace facerig {

bool DecimateOptions::Check() const {
  return target_vertices >= 0 && std::isfinite(max_normal_deviation_deg) &&
         max_normal_deviation_deg > 0 && max_normal_deviation_deg <= 180;
}

DecimateResult Decimate(Mesh& mesh, const DecimateOptions& options,
                        std::vector<int>* new_from_old) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid DecimateOptions, decimation; use target_vertices >= 0 and "
        "max_normal_deviation_deg in (0, 180]");
  }
  DecimateResult result;
  const int nv = mesh.num_vertices();
  if (new_from_old) {
    new_from_old->resize(nv);
    for (int v = 0; v < nv; ++v) (*new_from_old)[v] = v;
  }
  if (options.target_vertices == 0 || nv <= options.target_vertices) return result;

  TriMesh tri = ToTriMesh(mesh);
  if (options.keep_boundary)
    for (auto vh : tri.vertices())
      if (tri.is_boundary(vh)) tri.status(vh).set_locked(true);
  // Multiple-choice decimation (Wu and Kobbelt 2002): the best of a few random candidate
  // collapses each step; several times faster than a global heap at nearly the same quality.
  using Decimater = OpenMesh::Decimater::McDecimaterT<TriMesh>;
  using ModQuadric = OpenMesh::Decimater::ModQuadricT<TriMesh>::Handle;
  using ModNormalFlipping = OpenMesh::Decimater::ModNormalFlippingT<TriMesh>::Handle;
  Decimater decimater(tri);
  ModQuadric quadric;
  ModNormalFlipping flipping;
  decimater.add(quadric);
  decimater.add(flipping);
  decimater.module(quadric).unset_max_err();
  decimater.module(flipping).set_max_normal_deviation(options.max_normal_deviation_deg);
  if (!decimater.initialize()) {
    throw SolverError("OpenMesh decimater failed to initialise, decimation; report this mesh");
  }
  decimater.set_samples(8);
  decimater.decimate_to(static_cast<size_t>(options.target_vertices));

  // Rebuild without garbage_collection() so surviving vertices keep their order.
  const bool colors = mesh.has_colors(), uvs = mesh.has_uvs(), normals = mesh.has_normals();
  std::vector<int> index(nv, -1);
  int out = 0;
  for (int v = 0; v < nv; ++v) {
    if (tri.status(TriMesh::VertexHandle(v)).deleted()) continue;
    index[v] = out;
    mesh.V.row(out) = mesh.V.row(v);
    if (colors) mesh.C.row(out) = mesh.C.row(v);
    ++out;
  }
  mesh.V.conservativeResize(out, 3);
  if (colors) mesh.C.conservativeResize(out, 3);
  int nf = 0;
  for (auto fh : tri.all_faces())
    if (!tri.status(fh).deleted()) ++nf;
  RowMatrixX3i F(nf, 3), FUV;
  RowMatrixX2d UV;
  if (uvs) {
    FUV.resize(nf, 3);
    UV.resize(3 * nf, 2);
  }
  int f = 0;
  for (auto fh : tri.all_faces()) {
    if (tri.status(fh).deleted()) continue;
    int k = 0;
    for (auto heh : tri.fh_range(fh)) {
      F(f, k) = index[tri.to_vertex_handle(heh).idx()];
      if (uvs) {
        const auto t = tri.texcoord2D(heh);
        UV.row(3 * f + k) << t[0], t[1];
        FUV(f, k) = 3 * f + k;
      }
      ++k;
    }
    ++f;
  }
  result.vertices_removed = nv - out;
  result.faces_removed = mesh.num_faces() - nf;
  mesh.F = F;
  if (uvs) {
    mesh.UV = UV;
    mesh.FUV = FUV;
  }
  if (normals) UpdateNormals(mesh);
  if (new_from_old) *new_from_old = index;
  return result;
}

}  // namespace facerig
