#include "landmarks/preview.h"

#include <opencv2/imgproc.hpp>

#include "core/atomic_file.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/render.h"

namespace facerig {

cv::Mat RenderLandmarkPreview(const Mesh& mesh_in, const FaceFrame& frame,
                              const std::vector<Landmark>& landmarks,
                              const LandmarkPreviewOptions& options) {
  if (!options.Check()) {
    throw InvalidInput("invalid preview options, RenderLandmarkPreview; image_size 200..4000");
  }
  const double s = frame.mm_per_unit;
  Mesh mesh;
  mesh.V = mesh_in.V * s;
  mesh.F = mesh_in.F;
  mesh.C = mesh_in.C;
  mesh.UV = mesh_in.UV;
  mesh.FUV = mesh_in.FUV;
  mesh.texture = mesh_in.texture;
  mesh.N = mesh_in.N;
  const int W = options.image_size;
  const Eigen::Vector3d centre = frame.origin * s - 25.0 * frame.forward - 5.0 * frame.up;
  const double dist = 650.0;
  PinholeCamera cam = PinholeCamera::FromFocal(W, W, 0.7 * W * dist / 220.0);
  const Eigen::Vector3d eye = centre + dist * frame.forward;
  cam.cam_from_world = LookAt(eye, centre, frame.up);
  RenderOptions ro;
  ro.ambient = 0.35;
  ro.diffuse = 0.65;
  ro.light_direction = (frame.forward + 0.25 * frame.up).normalized();
  ro.background = cv::Vec3b(40, 40, 40);
  RenderResult r = Render(mesh, cam, ro);
  cv::Mat img = r.color.clone();
  const double font = W / 1400.0;
  for (const auto& lm : landmarks) {
    if (!lm.found()) continue;
    Eigen::Vector2d px;
    double depth;
    if (!cam.Project(lm.position, &px, &depth)) continue;
    cv::Point p;
    if (!NearestPixel(px, W, W, &p.x, &p.y)) continue;
    const float zbuf = r.depth.at<float>(p.y, p.x);
    const bool visible = zbuf <= 0.0f || depth <= zbuf + 2.0;
    const bool is_dlib = lm.name.rfind("dlib68_", 0) == 0;
    if (lm.cue == "truth") {
      // Reference positions (e.g. ground truth in tests): a green ring, no label.
      cv::circle(img, p, std::max(4, W / 160), cv::Scalar(0, 220, 0), 2, cv::LINE_AA);
    } else if (is_dlib) {
      cv::circle(img, p, std::max(2, W / 400), cv::Scalar(255, 200, 0), visible ? -1 : 1,
                 cv::LINE_AA);
      if (options.label_dlib)
        cv::putText(img, lm.name.substr(7), p + cv::Point(3, -3), cv::FONT_HERSHEY_PLAIN,
                    0.6 * font, cv::Scalar(255, 230, 120), 1, cv::LINE_AA);
    } else {
      const cv::Scalar col = lm.cue == "dlib" ? cv::Scalar(0, 200, 255) : cv::Scalar(0, 0, 255);
      cv::circle(img, p, std::max(3, W / 220), col, visible ? -1 : 2, cv::LINE_AA);
      cv::putText(img, lm.name, p + cv::Point(6, 4), cv::FONT_HERSHEY_SIMPLEX, 0.45 * font,
                  cv::Scalar(0, 0, 0), 3, cv::LINE_AA);
      cv::putText(img, lm.name, p + cv::Point(6, 4), cv::FONT_HERSHEY_SIMPLEX, 0.45 * font,
                  cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    }
  }
  return img;
}

void WriteLandmarkPreview(const std::string& path, const Mesh& mesh, const FaceFrame& frame,
                          const std::vector<Landmark>& landmarks,
                          const LandmarkPreviewOptions& options) {
  WriteImageAtomically(path, RenderLandmarkPreview(mesh, frame, landmarks, options));
}

}  // namespace facerig
