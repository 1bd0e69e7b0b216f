// PickGltfFace (landmarks/gltf_face.h).
#include "landmarks/gltf_face.h"

#include <Eigen/Geometry>

#include "core/errors.h"
#include "core/gltf_io.h"
#include "landmarks/face_frame.h"

namespace facerig {

bool GltfFaceOptions::Check() const { return margin_mm >= 0 && margin_mm < 1e6; }

namespace {

// The instances' meshes in one (mm, world).
Mesh JoinInstances(const std::vector<GltfInstance>& instances) {
  Mesh all;
  long long nv = 0, nf = 0;
  for (const auto& g : instances) nv += g.mesh.num_vertices(), nf += g.mesh.num_faces();
  all.V.resize(nv, 3);
  all.F.resize(nf, 3);
  int v = 0, f = 0;
  for (const auto& g : instances) {
    all.V.middleRows(v, g.mesh.num_vertices()) = g.mesh.V;
    all.F.middleRows(f, g.mesh.num_faces()) = g.mesh.F.array() + v;
    v += g.mesh.num_vertices();
    f += g.mesh.num_faces();
  }
  return all;
}

bool Larger(const GltfInstance& a, const GltfInstance& b) {
  return a.mesh.num_vertices() > b.mesh.num_vertices() ||
         (a.mesh.num_vertices() == b.mesh.num_vertices() && a.node_name < b.node_name);
}

}  // namespace

GltfFacePick PickGltfFace(const std::string& path, const ReadMeshOptions& options,
                          const GltfFaceOptions& face) {
  if (!face.Check()) throw InvalidInput("invalid glTF face options (margin >= 0 mm)");
  const std::vector<GltfInstance> instances = ReadGltfInstances(path, options);
  GltfFacePick pick;
  pick.instances = static_cast<int>(instances.size());
  const GltfInstance* largest = &instances[0];
  for (const auto& g : instances)
    if (Larger(g, *largest)) largest = &g;
  const GltfInstance* chosen = largest;
  if (instances.size() > 1) {
    try {
      FaceFrameOptions fo;
      fo.mm_per_unit = 1.0;  // the instances are in mm
      const FaceFrame frame = EstimateFaceFrame(JoinInstances(instances), fo);
      const GltfInstance* around = nullptr;
      for (const auto& g : instances) {
        const Eigen::RowVector3d lo = g.mesh.V.colwise().minCoeff().array() - face.margin_mm;
        const Eigen::RowVector3d hi = g.mesh.V.colwise().maxCoeff().array() + face.margin_mm;
        const Eigen::RowVector3d tip = frame.origin.transpose();
        if ((tip.array() >= lo.array()).all() && (tip.array() <= hi.array()).all() &&
            (!around || Larger(g, *around)))
          around = &g;
      }
      if (around) {
        chosen = around;
        pick.detected = true;
        pick.nose_tip_mm = frame.origin;
      }
    } catch (const InvalidInput&) {
      // no face-like protrusion among the meshes: the largest
    }
  }
  pick.node = chosen->node;
  pick.node_name = chosen->node_name;
  return pick;
}

int PickGltfFaceNode(const std::string& path, const ReadMeshOptions& options) {
  return PickGltfFace(path, options).node;
}

}  // namespace facerig
