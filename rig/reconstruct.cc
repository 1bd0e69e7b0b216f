#include "rig/reconstruct.h"

#include "core/errors.h"

namespace facerig {

Motion MotionFromMeshes(const Rig& rig, const std::vector<Mesh>& meshes,
                        const std::vector<std::string>& names) {
  Motion motion;
  for (size_t i = 0; i < meshes.size(); ++i) {
    const std::string name = i < names.size() ? names[i] : "frame" + std::to_string(i);
    RowMatrixX3d p(rig.num_features(), 3);
    for (int f = 0; f < rig.num_features(); ++f) {
      const int v = rig.feature_vertices[f];
      if (v >= meshes[i].num_vertices()) {
        throw InvalidInput("motion mesh " + name + " has " +
                           std::to_string(meshes[i].num_vertices()) + " vertices, feature " +
                           std::to_string(rig.feature_ids[f]) + " needs vertex " +
                           std::to_string(v) + ", reconstruct; use meshes on the rig's topology");
      }
      p.row(f) = meshes[i].V.row(v);
    }
    motion.names.push_back(name);
    motion.frames.push_back(p);
  }
  return motion;
}

std::vector<Mesh> Reconstruct(const Rig& rig, const Motion& motion) {
  const RowMatrixX3d rest = rig.FeatureRestPositions();
  // Packed once, applied per frame: the same product as Rig::Apply in the faster layout
  // (bench/bench_rig.cc measures both).
  const RigEvaluator eval(rig);
  std::vector<Mesh> out;
  out.reserve(motion.frames.size());
  for (size_t i = 0; i < motion.frames.size(); ++i) {
    const RowMatrixX3d& p = motion.frames[i];
    const std::string name = i < motion.names.size() ? motion.names[i] : std::to_string(i);
    if (p.rows() != rig.num_features() || !p.allFinite()) {
      throw InvalidInput("motion frame " + name + " has " + std::to_string(p.rows()) +
                         " feature positions (or non-finite ones), the rig " +
                         std::to_string(rig.num_features()) +
                         ", reconstruct; give one finite position per rig feature");
    }
    Mesh m = rig.rest;
    const RowMatrixX3d disp = p - rest;
    eval.ApplyInto(disp.data(), m.V.data());
    m.N.resize(0, 3);
    out.push_back(std::move(m));
  }
  return out;
}

}  // namespace facerig
