// The facerig mesh: an indexed triangle set that holds exactly what a file holds.
//
// Why not only OpenMesh: readers must keep the vertex count and order of the file
// (other files index its vertices) and must be able to *report* non-manifold input,
// which a halfedge kernel cannot represent without duplicating vertices. Algorithms that
// need adjacency convert with ToTriMesh() (core/openmesh_adapter.h), which preserves
// vertex indices on manifold meshes.
//
// Units: millimetres. Frame: whatever frame the file is in (the fixtures use the head
// frame: +x subject's left, +y up, +z forward out of the face, origin between the ears).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

namespace facerig {

using RowMatrixX3d = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixX3i = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
using RowMatrixX2d = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;
using RowMatrixX3u8 = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, 3, Eigen::RowMajor>;

struct Mesh {
  /// #V by 3 vertex positions (mm).
  RowMatrixX3d V;
  /// #F by 3 vertex indices, counter-clockwise seen from outside.
  RowMatrixX3i F;
  /// #V by 3 RGB vertex colours, or empty (0 rows).
  RowMatrixX3u8 C;
  /// #V by 3 unit vertex normals, or empty.
  RowMatrixX3d N;
  /// #T by 2 texture coordinates (u right, v up, OpenGL/OBJ convention), or empty.
  RowMatrixX2d UV;
  /// #F by 3 indices into UV per face corner (UVs live on corners, seams keep
  /// vertex indices intact), or empty.
  RowMatrixX3i FUV;
  /// Texture image (CV_8UC3, BGR as OpenCV loads it), or empty.
  cv::Mat texture;
  /// Path of the texture file as named by the MTL (absolute), or empty.
  std::string texture_path;

  int num_vertices() const { return static_cast<int>(V.rows()); }
  int num_faces() const { return static_cast<int>(F.rows()); }
  bool has_colors() const { return C.rows() == V.rows() && V.rows() > 0; }
  bool has_normals() const { return N.rows() == V.rows() && V.rows() > 0; }
  bool has_uvs() const { return FUV.rows() == F.rows() && F.rows() > 0 && UV.rows() > 0; }
  bool has_texture() const { return !texture.empty() && has_uvs(); }
};

/// Throws InvalidInput if sizes disagree, a face index is out of range, or a coordinate
/// is not finite. `what` names the mesh in the message.
void ValidateMesh(const Mesh& mesh, const std::string& what);

/// #V by 3 area-weighted vertex normals (unit; zero rows for isolated vertices).
RowMatrixX3d ComputeVertexNormals(const Mesh& mesh);

/// #F by 3 unit face normals (zero for degenerate faces).
RowMatrixX3d ComputeFaceNormals(const Mesh& mesh);

/// Fills mesh.N with ComputeVertexNormals(mesh).
void UpdateNormals(Mesh& mesh);

/// Axis-aligned bounding box (min, max) of the vertices; throws on an empty mesh.
std::pair<Eigen::Vector3d, Eigen::Vector3d> BoundingBox(const Mesh& mesh);

/// Copies only the faces whose flag is true and the vertices they use;
/// `old_from_new` (optional) receives the original index of each kept vertex.
Mesh SubMesh(const Mesh& mesh, const std::vector<bool>& keep_face,
             std::vector<int>* old_from_new = nullptr);

/// SHA-256 (hex) of the vertex positions and faces, used to tie files to a mesh.
std::string MeshChecksum(const Mesh& mesh);

}  // namespace facerig
