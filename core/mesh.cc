#include "core/mesh.h"

#include <opencv2/core.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "core/errors.h"
#include "core/sha256.h"

namespace facerig {

void ValidateMesh(const Mesh& mesh, const std::string& what) {
  const int nv = mesh.num_vertices();
  if (nv == 0) {
    throw InvalidInput("mesh has no vertices, " + what + "; check the file is a mesh");
  }
  for (int i = 0; i < nv; ++i) {
    if (!mesh.V.row(i).allFinite()) {
      throw InvalidInput("vertex " + std::to_string(i) + " has a non-finite coordinate, " + what +
                         "; remove NaN/Inf values");
    }
  }
  for (int f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k);
      if (v < 0 || v >= nv) {
        throw InvalidInput("face " + std::to_string(f) + " uses vertex " + std::to_string(v) +
                           " of " + std::to_string(nv) + ", " + what +
                           "; the face index is out of range");
      }
    }
  }
  if (mesh.C.rows() != 0 && mesh.C.rows() != nv) {
    throw InvalidInput("colour count " + std::to_string(mesh.C.rows()) + " differs from vertex count " +
                       std::to_string(nv) + ", " + what);
  }
  if (mesh.N.rows() != 0 && mesh.N.rows() != nv) {
    throw InvalidInput("normal count differs from vertex count, " + what);
  }
  if (mesh.FUV.rows() != 0) {
    if (mesh.FUV.rows() != mesh.F.rows()) {
      throw InvalidInput("UV face count differs from face count, " + what);
    }
    for (int f = 0; f < mesh.FUV.rows(); ++f) {
      for (int k = 0; k < 3; ++k) {
        const int t = mesh.FUV(f, k);
        if (t < 0 || t >= mesh.UV.rows()) {
          throw InvalidInput("face " + std::to_string(f) + " uses texture coordinate " +
                             std::to_string(t) + " of " + std::to_string(mesh.UV.rows()) + ", " +
                             what + "; the UV index is out of range");
        }
      }
    }
    if (!mesh.UV.allFinite()) {
      throw InvalidInput("a texture coordinate is not finite, " + what);
    }
  }
}

RowMatrixX3d ComputeFaceNormals(const Mesh& mesh) {
  RowMatrixX3d fn(mesh.num_faces(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0));
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1));
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2));
    Eigen::Vector3d n = (b - a).cross(c - a);
    const double len = n.norm();
    fn.row(f) = len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }
  return fn;
}

RowMatrixX3d ComputeVertexNormals(const Mesh& mesh) {
  RowMatrixX3d vn = RowMatrixX3d::Zero(mesh.num_vertices(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0));
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1));
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2));
    // Area weighting: the cross product's length is twice the area.
    const Eigen::Vector3d n = (b - a).cross(c - a);
    for (int k = 0; k < 3; ++k) vn.row(mesh.F(f, k)) += n.transpose();
  }
  for (int v = 0; v < vn.rows(); ++v) {
    const double len = vn.row(v).norm();
    if (len > 0) vn.row(v) /= len;
  }
  return vn;
}

void UpdateNormals(Mesh& mesh) { mesh.N = ComputeVertexNormals(mesh); }

std::pair<Eigen::Vector3d, Eigen::Vector3d> BoundingBox(const Mesh& mesh) {
  if (mesh.num_vertices() == 0) {
    throw InvalidInput("bounding box of an empty mesh; the mesh has no vertices");
  }
  return {mesh.V.colwise().minCoeff().transpose(), mesh.V.colwise().maxCoeff().transpose()};
}

Mesh SubMesh(const Mesh& mesh, const std::vector<bool>& keep_face, std::vector<int>* old_from_new) {
  if (static_cast<int>(keep_face.size()) != mesh.num_faces()) {
    throw InvalidInput("SubMesh: face mask has " + std::to_string(keep_face.size()) +
                       " entries for " + std::to_string(mesh.num_faces()) + " faces");
  }
  std::vector<int> new_from_old(mesh.num_vertices(), -1);
  std::vector<int> kept_vertices;
  int kept_faces = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (!keep_face[f]) continue;
    ++kept_faces;
    for (int k = 0; k < 3; ++k) {
      const int v = mesh.F(f, k);
      if (new_from_old[v] < 0) {
        new_from_old[v] = static_cast<int>(kept_vertices.size());
        kept_vertices.push_back(v);
      }
    }
  }
  // Keep the original vertex order among the kept vertices (stable indices).
  std::vector<int> sorted = kept_vertices;
  std::sort(sorted.begin(), sorted.end());
  for (size_t i = 0; i < sorted.size(); ++i) new_from_old[sorted[i]] = static_cast<int>(i);

  Mesh out;
  const int nv = static_cast<int>(sorted.size());
  out.V.resize(nv, 3);
  if (mesh.has_colors()) out.C.resize(nv, 3);
  if (mesh.has_normals()) out.N.resize(nv, 3);
  for (int i = 0; i < nv; ++i) {
    out.V.row(i) = mesh.V.row(sorted[i]);
    if (mesh.has_colors()) out.C.row(i) = mesh.C.row(sorted[i]);
    if (mesh.has_normals()) out.N.row(i) = mesh.N.row(sorted[i]);
  }
  out.F.resize(kept_faces, 3);
  const bool uvs = mesh.has_uvs();
  if (uvs) {
    out.UV = mesh.UV;
    out.FUV.resize(kept_faces, 3);
    out.texture = mesh.texture;
    out.texture_path = mesh.texture_path;
  }
  int j = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    if (!keep_face[f]) continue;
    for (int k = 0; k < 3; ++k) out.F(j, k) = new_from_old[mesh.F(f, k)];
    if (uvs) out.FUV.row(j) = mesh.FUV.row(f);
    ++j;
  }
  if (old_from_new) *old_from_new = sorted;
  return out;
}

std::string MeshChecksum(const Mesh& mesh) {
  Sha256 h;
  const int64_t counts[2] = {mesh.V.rows(), mesh.F.rows()};
  h.Update(counts, sizeof(counts));
  h.Update(mesh.V.data(), sizeof(double) * mesh.V.size());
  h.Update(mesh.F.data(), sizeof(int) * mesh.F.size());
  return h.HexDigest();
}

}  // namespace facerig
