// `fit --train DIR` / `eval --train DIR` (and the pipeline's "fit": {"train": DIR}): reading a
// folder of training shapes in a rig's topology, with the checks of docs/pipeline.md.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"
#include "rig/rig.h"
#include "rig/train_rig.h"

namespace facerig {

/// The meshes of `dir` (sorted, names = file stems) as #V by 3 positions (mm). Throws
/// InvalidInput (naming `option` or the file) on fewer than 2 meshes, another vertex count,
/// non-finite coordinates, or a bounding box over 5x larger or smaller than the rest mesh's
/// (other units).
std::vector<RowMatrixX3d> ReadTrainingShapes(const Rig& rig, const std::string& dir,
                                             const std::string& option,
                                             std::vector<std::string>* names);

/// ReadTrainingShapes, TrainRig, ApplyTraining; logs the cross-validated error.
TrainResult TrainRigOnFolder(const std::string& dir, const std::string& option, Rig* rig);

}  // namespace facerig
