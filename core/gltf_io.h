// glTF 2.0 reader (.glb binary or .gltf JSON, through tinygltf): the face mesh of a character.
//
// Which mesh: `ReadMeshOptions::gltf_mesh` names a node or a mesh (or `gltf_node` gives its
// index); without either, the node `gltf_face_picker` picks when the scene has more than one
// mesh instance (the facerig commands: the mesh that holds the detected face,
// landmarks/gltf_face.h), else the mesh instance (a node with a mesh, in the default scene)
// with the most vertices, ties broken by node name then node index. Its triangle primitives
// are joined in primitive order, each primitive's vertices in accessor order (a primitive that
// shares its POSITION accessor with an earlier one reuses those vertices); then vertices at
// exactly the same position are welded when they lie in different primitives or have
// different UVs (`gltf_weld`, first occurrences in order), so a head split into primitives by
// material or into UV islands is one surface, while a slit's coincident copies stay apart. GltfFaceMesh records which mesh vertex
// each primitive vertex is: the write-back (retarget --onto) relies on this.
//
// Frame and units: positions are the node's world transform (its ancestors' and its own
// matrix or TRS) applied to POSITION, times `gltf_mm_per_unit` (1000: glTF is in metres).
// A skinned mesh is read as its node places it (the bind pose, as exporters write skins).
// UVs (TEXCOORD_0, v flipped to the v-up convention of Mesh) when every primitive has them;
// the base-colour texture of the first primitive whose material has one: a bufferView or data
// URI image, or an external file looked up with FileNamedIn (the file's folder).
//
// External buffers must lie inside the .gltf's folder (PathInside); every accessor, view and
// index is bounds-checked before it is read. Errors: InvalidInput naming the file.
#pragma once

#include <Eigen/Core>
#include <string>
#include <utility>
#include <vector>

#include "core/mesh.h"
#include "core/mesh_io.h"

namespace facerig {

/// Where a primitive's vertices are among the joined primitives' (before welding: see
/// GltfFaceMesh::VertexRow).
struct GltfPrimitiveRange {
  int primitive = 0;      ///< index in the glTF mesh's primitives
  int first_vertex = 0;   ///< row of its vertex 0 in Mesh::V
  int num_vertices = 0;   ///< its POSITION count
  bool shared = false;    ///< reuses the vertices of an earlier primitive (same POSITION)
};

/// The mesh instance read as the face.
struct GltfFaceMesh {
  int node = -1;
  int mesh = -1;
  std::string node_name, mesh_name;
  std::vector<GltfPrimitiveRange> primitives;
  /// The node's world matrix (glTF units): mesh row = world * POSITION * mm_per_unit.
  Eigen::Matrix4d world = Eigen::Matrix4d::Identity();
  /// Millimetres per glTF unit used (ReadMeshOptions::gltf_mm_per_unit times scale).
  double mm_per_unit = 1000.0;
  /// Morph targets the mesh has already (same count on every primitive).
  int existing_targets = 0;
  /// Vertices of the joined primitives before welding (GltfPrimitiveRange counts these).
  int joined_vertices = 0;
  /// Welded (ReadMeshOptions::gltf_weld): the Mesh row of each joined vertex; empty when not
  /// welded (row = joined index). VertexRow() reads either.
  std::vector<int> vertex_of;
  int VertexRow(int joined) const { return vertex_of.empty() ? joined : vertex_of[joined]; }
};

/// A character read from glTF: its face mesh and the scene facts the write-back needs.
struct GltfScene {
  Mesh mesh;
  GltfFaceMesh face;
  /// "node 'name' mesh 'name' (N vertices)" for every mesh instance, scene order.
  std::vector<std::string> candidates;
  /// Per node: world matrix (identity for nodes outside the scene), parent (-1: a root of the
  /// scene, -2: not in the scene), name.
  std::vector<Eigen::Matrix4d, Eigen::aligned_allocator<Eigen::Matrix4d>> node_world;
  std::vector<int> node_parent;
  std::vector<std::string> node_names;
  /// Nodes that are joints of some skin (each once, in skin order).
  std::vector<int> skin_joints;
};

/// One mesh instance of the scene (ReadGltfInstances).
struct GltfInstance {
  int node = -1;
  std::string node_name, mesh_name;
  /// Its primitives joined, world transform and units applied (no texture).
  Mesh mesh;
};

/// True for a .glb or .gltf path (case-insensitive).
bool IsGltfPath(const std::string& path);

/// Reads the face mesh and scene of a glTF file (ReadMesh calls this for .glb/.gltf).
GltfScene ReadGltfScene(const std::string& path, const ReadMeshOptions& options = {});

/// Scalar accessor `index` of a glTF file as numbers (FLOAT, or normalized UNSIGNED_BYTE/SHORT),
/// bounds-checked like the mesh's: the write-back extends existing morph-weight animations.
std::vector<double> ReadGltfScalars(const std::string& path, const ReadMeshOptions& options,
                                    int index);

/// Every mesh instance of the default scene, node order (landmarks/gltf_face.h picks the face
/// among them). Throws as ReadGltfScene.
std::vector<GltfInstance> ReadGltfInstances(const std::string& path,
                                            const ReadMeshOptions& options = {});

/// Accessors of a glTF file by (index, components: 1, 2, 3, 4 or 16), each flattened, FLOAT or
/// UNSIGNED_BYTE/SHORT (normalized or not), bounds-checked like the mesh's: the skin write-back
/// reads a face mesh's JOINTS_n, WEIGHTS_n and its skin's inverse bind matrices.
std::vector<std::vector<double>> ReadGltfAccessors(const std::string& path,
                                                   const ReadMeshOptions& options,
                                                   const std::vector<std::pair<int, int>>& wanted);

/// Bounds on what a glTF file may ask for (docs/hardening.md).
inline constexpr long long kGltfMaxVertices = 1LL << 24;
inline constexpr long long kGltfMaxTriangles = 1LL << 25;
inline constexpr int kGltfMaxPrimitives = 4096;

}  // namespace facerig
