#include "core/preview.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "core/render.h"

namespace facerig {

bool PreviewOptions::Check() const {
  return width > 0 && height > 0 && width <= 16384 && height <= 16384 && fov_deg > 1 &&
         fov_deg < 170 && fill > 0 && fill <= 1 && view_direction.allFinite() &&
         view_direction.norm() > 0 && up.allFinite() &&
         view_direction.normalized().cross(up).norm() > 1e-6;
}

PinholeCamera FramingCamera(const Mesh& mesh, const PreviewOptions& options) {
  if (!options.Check()) throw InvalidInput("invalid preview options; check size, fov and view");
  const auto [lo, hi] = BoundingBox(mesh);
  const Eigen::Vector3d center = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * (hi - lo).norm(), 1e-6);
  const double half_fov = 0.5 * options.fov_deg * M_PI / 180.0;
  const double focal = 0.5 * options.height / std::tan(half_fov);
  // Distance at which the bounding sphere fills `fill` of the shorter image side.
  const double half_side = 0.5 * std::min(options.width, options.height) * options.fill;
  const double distance = radius * std::sqrt(1.0 + (focal / half_side) * (focal / half_side));
  PinholeCamera cam = PinholeCamera::FromFocal(options.width, options.height, focal);
  const Eigen::Vector3d eye = center + distance * options.view_direction.normalized();
  cam.cam_from_world = LookAt(eye, center, options.up);
  return cam;
}

cv::Mat RenderPreview(const Mesh& mesh, const PreviewOptions& options,
                      const PinholeCamera* camera) {
  const PinholeCamera cam = camera ? *camera : FramingCamera(mesh, options);
  RenderOptions ro;
  ro.background = cv::Vec3b(40, 40, 40);
  ro.ambient = 0.35;
  ro.diffuse = 0.65;
  if (options.grey) {
    Mesh grey = mesh;
    grey.C.resize(0, 3);
    grey.texture = cv::Mat();
    return Render(grey, cam, ro).color;
  }
  return Render(mesh, cam, ro).color;
}

cv::Mat SideBySide(const std::vector<cv::Mat>& images, const std::vector<std::string>& captions) {
  if (images.empty()) throw InvalidInput("SideBySide needs at least one image");
  const int h = images.front().rows;
  std::vector<cv::Mat> parts;
  for (size_t i = 0; i < images.size(); ++i) {
    cv::Mat img;
    const double s = static_cast<double>(h) / images[i].rows;
    cv::resize(images[i], img, cv::Size(std::max(1, static_cast<int>(images[i].cols * s)), h));
    if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
    if (i < captions.size() && !captions[i].empty()) {
      cv::putText(img, captions[i], cv::Point(10, 28), cv::FONT_HERSHEY_SIMPLEX, 0.8,
                  cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    }
    parts.push_back(img);
  }
  cv::Mat out;
  cv::hconcat(parts, out);
  return out;
}

cv::Mat RenderPointsPreview(const Mesh& mesh, const std::vector<int>& vertices,
                            const std::vector<cv::Scalar>& colors, const PreviewOptions& options) {
  const PinholeCamera cam = FramingCamera(mesh, options);
  RenderOptions ro;
  ro.background = cv::Vec3b(40, 40, 40);
  ro.ambient = 0.35;
  ro.diffuse = 0.65;
  const RenderResult r = Render(mesh, cam, ro);
  cv::Mat image = r.color.clone();
  for (size_t i = 0; i < vertices.size(); ++i) {
    const int v = vertices[i];
    if (v < 0 || v >= mesh.num_vertices()) continue;
    Eigen::Vector2d px;
    double depth = 0;
    if (!cam.Project(mesh.V.row(v).transpose(), &px, &depth)) continue;
    int x, y;
    if (!NearestPixel(px, image.cols, image.rows, &x, &y)) continue;
    const float zbuf = r.depth.at<float>(y, x);
    // Visible when the z-buffer holds this surface (1 mm tolerance for the vertex's own faces).
    if (zbuf > 0 && depth > zbuf + 1.0) continue;
    DrawMarker(image, px, i < colors.size() ? colors[i] : cv::Scalar(0, 230, 255), "", 2);
  }
  return image;
}

RowMatrixX3u8 LabelColors(const std::vector<int>& labels) {
  RowMatrixX3u8 c(static_cast<int>(labels.size()), 3);
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] < 0) {
      c.row(i) << 90, 90, 90;
      continue;
    }
    // Golden-ratio hue steps keep neighbouring labels apart.
    const double h = std::fmod(labels[i] * 0.618033988749895, 1.0) * 6.0;
    const int k = static_cast<int>(h);
    const double f = h - k, p = 0.35, q = 1.0 - 0.65 * f, t = 0.35 + 0.65 * f;
    double rgb[3];
    switch (k % 6) {
      case 0: rgb[0] = 1, rgb[1] = t, rgb[2] = p; break;
      case 1: rgb[0] = q, rgb[1] = 1, rgb[2] = p; break;
      case 2: rgb[0] = p, rgb[1] = 1, rgb[2] = t; break;
      case 3: rgb[0] = p, rgb[1] = q, rgb[2] = 1; break;
      case 4: rgb[0] = t, rgb[1] = p, rgb[2] = 1; break;
      default: rgb[0] = 1, rgb[1] = p, rgb[2] = q; break;
    }
    for (int j = 0; j < 3; ++j) c(i, j) = static_cast<std::uint8_t>(std::lround(230 * rgb[j]));
  }
  return c;
}

void DrawMarker(cv::Mat& image, const Eigen::Vector2d& pixel, const cv::Scalar& color,
                const std::string& label, int radius) {
  // Far outside the image (or not finite) draws nothing; this also keeps the int cast defined.
  if (!(std::abs(pixel.x()) < 1e6 && std::abs(pixel.y()) < 1e6)) return;
  const cv::Point p(static_cast<int>(std::lround(pixel.x())),
                    static_cast<int>(std::lround(pixel.y())));
  cv::circle(image, p, radius + 1, cv::Scalar(0, 0, 0), cv::FILLED, cv::LINE_AA);
  cv::circle(image, p, radius, color, cv::FILLED, cv::LINE_AA);
  if (!label.empty()) {
    cv::putText(image, label, p + cv::Point(radius + 2, -radius - 2), cv::FONT_HERSHEY_SIMPLEX,
                0.35, color, 1, cv::LINE_AA);
  }
}

}  // namespace facerig
