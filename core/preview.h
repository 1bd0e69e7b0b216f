// PNG previews: frame a mesh with a virtual camera, render it (texture, vertex colour or grey,
// Lambert + ambient), and put several views side by side with captions.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/camera.h"
#include "core/mesh.h"

namespace facerig {

struct PreviewOptions {
  /// Image size in pixels.
  int width = 640;
  int height = 640;
  /// Direction from the mesh centre toward the camera (world frame); default +z (frontal
  /// for the head frame: +z out of the face).
  Eigen::Vector3d view_direction = Eigen::Vector3d::UnitZ();
  /// World direction that appears upward in the image.
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  /// Vertical field of view in degrees.
  double fov_deg = 30.0;
  /// Share of the image the mesh's bounding sphere fills (0..1].
  double fill = 0.9;
  /// Ignore colours and texture (shaded grey).
  bool grey = false;
  bool Check() const;
};

/// A camera that sees the whole mesh (its bounding sphere) from `view_direction`.
PinholeCamera FramingCamera(const Mesh& mesh, const PreviewOptions& options);

/// Renders `mesh` (BGR, CV_8UC3) through FramingCamera, or through `camera` when given.
cv::Mat RenderPreview(const Mesh& mesh, const PreviewOptions& options = {},
                      const PinholeCamera* camera = nullptr);

/// Concatenates images horizontally (resized to the first one's height), each with a caption.
cv::Mat SideBySide(const std::vector<cv::Mat>& images, const std::vector<std::string>& captions);

/// Renders `mesh` and marks the given vertices (frontal framing as RenderPreview); markers of
/// vertices hidden behind the surface are skipped. `colors` (optional, one per marker) default
/// to yellow.
cv::Mat RenderPointsPreview(const Mesh& mesh, const std::vector<int>& vertices,
                            const std::vector<cv::Scalar>& colors = {},
                            const PreviewOptions& options = {});

/// #V by 3 colours that tell labels apart (label < 0: grey), for segment previews.
RowMatrixX3u8 LabelColors(const std::vector<int>& labels);

/// Draws a filled marker and label at a pixel (used by the stages' previews).
void DrawMarker(cv::Mat& image, const Eigen::Vector2d& pixel, const cv::Scalar& color,
                const std::string& label = "", int radius = 3);

}  // namespace facerig
