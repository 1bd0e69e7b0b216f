// Mesh file readers and writers: PLY (ASCII, binary little/big endian; vertex colour,
// normals, per-face texcoords), OBJ (+MTL + texture; quads and n-gons fan-triangulated;
// UV seams kept on corners), STL (ASCII and binary), OFF; glTF 2.0 (.glb/.gltf, read only:
// the face mesh of a character, core/gltf_io.h).
//
// Readers keep vertex count and order exactly as in the file. Every malformed input
// (truncated file, bad header, NaN/Inf, index out of range, zero vertices, unknown
// format) throws InvalidInput naming the file and line; a missing file throws IoError.
// Writers write to a temporary file beside the target and rename it.
#pragma once

#include <string>

#include "core/mesh.h"

namespace facerig {

enum class MeshFormat { kAuto, kPly, kObj, kStl, kOff, kGltf };

struct ReadMeshOptions {
  /// Load the OBJ's MTL texture image (map_Kd) when present.
  bool load_texture = true;
  /// Scale applied to positions after reading (e.g. 10 for a file in cm).
  double scale = 1.0;
  /// Refuse files larger than this many bytes (guards against loading a 2 GB file blindly).
  long long max_bytes = 1LL << 30;
  /// glTF: the node or mesh to read ("" = gltf_face_picker's, else the largest, core/gltf_io.h).
  std::string gltf_mesh;
  /// glTF: the node index to read (>= 0 overrides gltf_mesh).
  int gltf_node = -1;
  /// glTF without gltf_mesh or gltf_node: picks the face's node (e.g. PickGltfFaceNode,
  /// landmarks/gltf_face.h, which the facerig commands set); null = the largest mesh instance.
  int (*gltf_face_picker)(const std::string& path, const ReadMeshOptions& options) = nullptr;
  /// glTF: merge vertices at exactly the same position that lie in different primitives or
  /// have different UVs (the copies exporters write where primitives or UV islands meet), so
  /// the face is one surface; same-UV copies in one primitive (a slit) stay apart. UVs stay
  /// per corner.
  bool gltf_weld = true;
  /// glTF: millimetres per file unit (1000: glTF is in metres), applied before `scale`.
  double gltf_mm_per_unit = 1000.0;
  bool Check() const;
};

/// Reads a mesh; the format comes from the extension unless given.
Mesh ReadMesh(const std::string& path, const ReadMeshOptions& options = {},
              MeshFormat format = MeshFormat::kAuto);

struct WriteMeshOptions {
  /// PLY: binary little endian (default) or ASCII.
  bool binary = true;
  /// Write vertex colours when the mesh has them.
  bool colors = true;
  /// Write vertex normals when the mesh has them.
  bool normals = false;
  bool Check() const { return true; }
};

/// Writes atomically (temporary file + rename). OBJ writes an MTL and the texture PNG
/// beside it when the mesh has a texture.
void WriteMesh(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options = {},
               MeshFormat format = MeshFormat::kAuto);

/// Format from a path's extension (.ply/.obj/.stl/.off/.glb/.gltf, case-insensitive); kAuto if
/// unknown.
MeshFormat FormatFromPath(const std::string& path);

}  // namespace facerig
