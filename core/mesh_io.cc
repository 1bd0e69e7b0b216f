// ReadMesh / WriteMesh: format dispatch and the checks common to every format.
// The format parsers live in ply_io.cc, obj_io.cc and stl_off_io.cc.
#include "core/mesh_io.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/gltf_io.h"
#include "core/io_detail.h"

namespace facerig {

namespace {

constexpr const char* kSupported = "supported formats: .ply, .obj, .stl, .off, .glb, .gltf (read only)";

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

MeshFormat ResolveFormat(const std::string& path, MeshFormat format, const char* verb) {
  if (format != MeshFormat::kAuto) return format;
  const MeshFormat f = FormatFromPath(path);
  if (f == MeshFormat::kAuto) {
    const std::string ext = LowerExtension(path);
    throw InvalidInput(std::string("cannot ") + verb + " mesh " + path + ", unknown format '" +
                       (ext.empty() ? std::string("(no extension)") : ext) + "'; " + kSupported);
  }
  return f;
}

}  // namespace

bool ReadMeshOptions::Check() const {
  return std::isfinite(scale) && scale > 0.0 && max_bytes > 0 && std::isfinite(gltf_mm_per_unit) &&
         gltf_mm_per_unit > 0.0 && gltf_node >= -1;
}

MeshFormat FormatFromPath(const std::string& path) {
  const std::string ext = LowerExtension(path);
  if (ext == ".ply") return MeshFormat::kPly;
  if (ext == ".obj") return MeshFormat::kObj;
  if (ext == ".stl") return MeshFormat::kStl;
  if (ext == ".off") return MeshFormat::kOff;
  if (ext == ".glb" || ext == ".gltf") return MeshFormat::kGltf;
  return MeshFormat::kAuto;
}

Mesh ReadMesh(const std::string& path, const ReadMeshOptions& options, MeshFormat format) {
  if (!options.Check()) {
    throw InvalidInput("invalid mesh read options for " + path +
                       " (scale must be finite and > 0, max_bytes > 0); fix the options");
  }
  format = ResolveFormat(path, format, "read");
  if (format == MeshFormat::kGltf) return ReadGltfScene(path, options).mesh;
  const io_detail::FileBytes file(path, options.max_bytes);
  const std::string_view data = file.view();
  Mesh mesh;
  switch (format) {
    case MeshFormat::kPly:
      mesh = io_detail::ReadPly(data, path, options);
      break;
    case MeshFormat::kObj:
      mesh = io_detail::ReadObj(data, path, options);
      break;
    case MeshFormat::kStl:
      mesh = io_detail::ReadStl(data, path, options);
      break;
    case MeshFormat::kOff:
      mesh = io_detail::ReadOff(data, path, options);
      break;
    case MeshFormat::kGltf:
    case MeshFormat::kAuto:
      break;
  }
  if (mesh.V.rows() == 0) {
    io_detail::Fail("mesh has no vertices", path, "give a file that contains a mesh");
  }
  if (options.scale != 1.0) mesh.V *= options.scale;
  ValidateMesh(mesh, path);
  return mesh;
}

void WriteMesh(const std::string& path, const Mesh& mesh, const WriteMeshOptions& options,
               MeshFormat format) {
  format = ResolveFormat(path, format, "write");
  if (!options.Check()) throw InvalidInput("invalid mesh write options for " + path);
  ValidateMesh(mesh, "mesh to write to " + path);
  switch (format) {
    case MeshFormat::kPly:
      io_detail::WritePly(path, mesh, options);
      break;
    case MeshFormat::kObj:
      io_detail::WriteObj(path, mesh, options);
      break;
    case MeshFormat::kStl:
      io_detail::WriteStl(path, mesh, options);
      break;
    case MeshFormat::kOff:
      io_detail::WriteOff(path, mesh, options);
      break;
    case MeshFormat::kGltf:
      throw InvalidInput("cannot write mesh " + path + " as glTF (facerig reads glTF meshes; "
                         "facerig retarget writes glTF animations); write .ply, .obj, .stl or .off");
    case MeshFormat::kAuto:
      break;
  }
}

namespace io_detail {

std::string DirName(const std::string& path) {
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  return parent.empty() ? std::string(".") : parent.string();
}

std::string StemName(const std::string& path) {
  return std::filesystem::path(path).stem().string();
}

}  // namespace io_detail
}  // namespace facerig
