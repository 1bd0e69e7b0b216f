// The `correspond --preview` image: the target alone, the registered actor over the target
// (actor light blue, target grey: grey shows where the target has surface the actor does not
// cover), and the actor's registration residual as a heatmap (0 .. max_mm, grey = rejected).
#pragma once

#include <opencv2/core.hpp>

#include "core/mesh.h"
#include "retarget/correspond.h"

namespace facerig {

/// BGR image of three panels, seen from the actor's front mapped into the target's frame.
cv::Mat CorrespondPreview(const Mesh& actor, const Mesh& target, const Correspondence& c,
                          double max_mm = 2.0);

}  // namespace facerig
