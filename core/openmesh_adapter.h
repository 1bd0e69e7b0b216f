// Conversion between facerig::Mesh and an OpenMesh TriMesh for algorithms that need
// halfedge adjacency (cleaning, curvature, geodesics, paths).
#pragma once

// OpenMesh's VectorT default constructor leaves its storage uninitialised by design, and
// PropertyT::push_back copies such a value; GCC 12 then warns deep inside <new_allocator.h>
// in every file that adds elements. The warning is about OpenMesh's headers, not our code.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "core/mesh.h"

namespace facerig {

struct OmTraits : public OpenMesh::DefaultTraits {
  using Point = OpenMesh::Vec3d;
  using Normal = OpenMesh::Vec3d;
  using Color = OpenMesh::Vec3uc;
  using TexCoord2D = OpenMesh::Vec2d;
  VertexAttributes(OpenMesh::Attributes::Normal | OpenMesh::Attributes::Color |
                   OpenMesh::Attributes::Status);
  HalfedgeAttributes(OpenMesh::Attributes::PrevHalfedge | OpenMesh::Attributes::TexCoord2D |
                     OpenMesh::Attributes::Status);
  FaceAttributes(OpenMesh::Attributes::Normal | OpenMesh::Attributes::Status);
  EdgeAttributes(OpenMesh::Attributes::Status);
};

/// OpenMesh triangle mesh, double precision, mm. Vertex i of the TriMesh is vertex i of
/// the facerig::Mesh it came from; UVs live on halfedges (corner of the face they point into).
using TriMesh = OpenMesh::TriMesh_ArrayKernelT<OmTraits>;

/// Builds a TriMesh with the same vertex indices. Throws InvalidInput naming the first
/// face that cannot be added (non-manifold edge/vertex or inconsistent orientation);
/// run `facerig clean` (capture/clean_mesh.h) first on such meshes.
TriMesh ToTriMesh(const Mesh& mesh);

/// Back to an indexed mesh (garbage-collects deleted elements first if any are marked).
/// Vertex colours are copied when `with_colors`.
Mesh FromTriMesh(TriMesh& tri, bool with_colors = true);

}  // namespace facerig
