// Stage `reconstruct`: a rig applied to feature motion, one mesh per frame (eq. 6).
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"
#include "rig/rig.h"

namespace facerig {

/// Feature motion: per frame, the #F by 3 positions (mm) of the rig's features, in the order
/// of Rig::feature_ids.
struct Motion {
  std::vector<std::string> names;
  std::vector<RowMatrixX3d> frames;
};

/// Motion from meshes on the rig's rest topology (only the feature vertices are read).
/// Throws InvalidInput when a mesh has fewer vertices than the rig needs.
Motion MotionFromMeshes(const Rig& rig, const std::vector<Mesh>& meshes,
                        const std::vector<std::string>& names);

/// One mesh per frame: the rest mesh (faces, UVs, colours) with positions from eq. (6).
/// Throws InvalidInput when a frame's shape differs from #F by 3 or holds non-finite values.
std::vector<Mesh> Reconstruct(const Rig& rig, const Motion& motion);

}  // namespace facerig
