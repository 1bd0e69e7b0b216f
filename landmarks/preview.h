// --preview for `facerig landmarks`: the mesh rendered frontally (face frame) with every found
// landmark marked and labelled; dlib68 points as small dots labelled with their number.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/face_frame.h"

namespace facerig {

struct LandmarkPreviewOptions {
  /// Image size (pixels, square), 200..4000.
  int image_size = 1000;
  /// Label the dlib68 points with their number (they are always drawn).
  bool label_dlib = true;
  bool Check() const { return image_size >= 200 && image_size <= 4000; }
};

/// BGR image of the frontal render with the landmarks (positions in mm in the mesh frame, as
/// DetectLandmarks returns them). Landmarks hidden behind the surface are drawn hollow; those
/// with cue "truth" (reference positions, e.g. ground truth) as unlabelled green rings.
cv::Mat RenderLandmarkPreview(const Mesh& mesh, const FaceFrame& frame,
                              const std::vector<Landmark>& landmarks,
                              const LandmarkPreviewOptions& options = {});

/// Renders and writes the preview PNG atomically.
void WriteLandmarkPreview(const std::string& path, const Mesh& mesh, const FaceFrame& frame,
                          const std::vector<Landmark>& landmarks,
                          const LandmarkPreviewOptions& options = {});

}  // namespace facerig
