#include "landmarks/dlib_landmarks.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <memory>
#include <mutex>
#include <opencv2/imgproc.hpp>

#include "core/camera.h"
#include "core/errors.h"
#include "core/render.h"
#include "landmarks/curvature.h"

namespace facerig {
namespace {

struct DlibModels {
  std::string path;
  dlib::shape_predictor predictor;
  dlib::frontal_face_detector detector;
};

std::mutex& ModelMutex() {
  static std::mutex m;
  return m;
}

std::shared_ptr<DlibModels>& ModelSlot() {
  static std::shared_ptr<DlibModels> slot;
  return slot;
}

std::shared_ptr<const DlibModels> GetModels(const std::string& path) {
  std::lock_guard<std::mutex> lock(ModelMutex());
  auto& slot = ModelSlot();
  if (slot && slot->path == path) return slot;
  std::ifstream probe(path, std::ios::binary);
  if (!probe) {
    throw IoError("cannot read the dlib shape predictor, " + path +
                  "; install libdlib-data or pass the model path");
  }
  auto m = std::make_shared<DlibModels>();
  m->path = path;
  try {
    dlib::deserialize(path) >> m->predictor;
  } catch (const std::exception& e) {
    throw IoError("cannot load the dlib shape predictor, " + path + " (" + e.what() +
                  "); pass a valid shape_predictor_68_face_landmarks.dat");
  }
  m->detector = dlib::get_frontal_face_detector();
  slot = m;
  return slot;
}

}  // namespace

bool DlibLandmarksOptions::Check() const {
  if (image_size < 200 || image_size > 4000) return false;
  if (yaw_deg.empty() && pitch_deg.empty()) return false;
  for (double a : yaw_deg)
    if (!std::isfinite(a) || std::abs(a) > 80.0) return false;
  for (double a : pitch_deg)
    if (!std::isfinite(a) || std::abs(a) > 80.0) return false;
  return ambient >= 0.0 && ambient <= 1.0 && max_snap_px >= 0.0 && max_snap_px <= 100.0 &&
         !model_path.empty();
}

void PreloadDlibModel(const std::string& model_path) { GetModels(model_path); }

Dlib68Result DetectDlib68(const Mesh& mesh_in, const FaceFrame& frame,
                          const DlibLandmarksOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid dlib options, DetectDlib68; image_size 200..4000, angles within +-80 deg, "
        "ambient 0..1, at least one view");
  }
  if (mesh_in.num_faces() == 0) {
    throw InvalidInput("mesh has no faces, DetectDlib68; pass a triangle face mesh");
  }
  const auto models = GetModels(options.model_path);
  // The detector's operator() is not const (scratch buffers): one copy per call.
  dlib::frontal_face_detector detector = models->detector;
  const double s = frame.mm_per_unit;
  // Work in millimetres (camera distances and the renderer's near plane are in mm).
  Mesh mesh;
  mesh.V = mesh_in.V * s;
  mesh.F = mesh_in.F;
  mesh.C = mesh_in.C;
  mesh.UV = mesh_in.UV;
  mesh.FUV = mesh_in.FUV;
  mesh.texture = mesh_in.texture;
  mesh.N = mesh_in.has_normals() ? mesh_in.N : ComputeVertexNormals(mesh);
  RowMatrixX3d FN = ComputeFaceNormals(mesh);
  const Eigen::Vector3d origin = frame.origin * s;
  {
    // Orientation: faces near the nose tip must face forward; flip all normals otherwise.
    double vote = 0.0;
    for (int f = 0; f < mesh.num_faces(); ++f) {
      const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 0)).transpose();
      if ((c - origin).norm() < 25.0) vote += FN.row(f).dot(frame.forward);
    }
    if (vote < 0) FN = -FN;
  }
  const Eigen::Vector3d centre = origin - 25.0 * frame.forward - 5.0 * frame.up;
  const int W = options.image_size;
  const double dist = 650.0;
  const double focal = 0.62 * W * dist / 210.0;  // a 210 mm tall face fills 62% of the frame

  struct View {
    double yaw, pitch;
  };
  std::vector<View> views;
  for (double y : options.yaw_deg) views.push_back({y, 0.0});
  for (double p : options.pitch_deg) views.push_back({0.0, p});

  Dlib68Result res;
  res.points.assign(68, Eigen::Vector3d::Zero());
  res.vertex.assign(68, -1);
  res.spread_mm.assign(68, 0.0);
  std::vector<std::vector<Eigen::Vector3d>> samples(68);

  for (const View& view : views) {
    const double yaw = view.yaw * M_PI / 180.0, pitch = view.pitch * M_PI / 180.0;
    const Eigen::Vector3d dir_head(std::sin(yaw) * std::cos(pitch), std::sin(pitch),
                                   std::cos(yaw) * std::cos(pitch));
    const Eigen::Vector3d dir = frame.DirFromHead(dir_head);
    PinholeCamera cam = PinholeCamera::FromFocal(W, W, focal);
    const Eigen::Vector3d eye = centre + dist * dir;
    cam.cam_from_world = LookAt(eye, centre, frame.up);
    RenderOptions ro;
    ro.ambient = options.ambient;
    ro.diffuse = 1.0 - options.ambient;
    ro.light_direction = (dir + 0.25 * frame.up).normalized();
    ro.background = cv::Vec3b(25, 20, 90);  // dark red (BGR): the mouth interior
    ro.near_mm = 1.0;
    RenderResult r = Render(mesh, cam, ro);
    ++res.views;
    // Front-facing mask; paint back faces (inside of the mouth, behind the lips) dark red.
    cv::Mat front(W, W, CV_8U, cv::Scalar(0));
    for (int y = 0; y < W; ++y) {
      for (int x = 0; x < W; ++x) {
        const int t = r.triangle_id.at<int>(y, x);
        if (t < 0) continue;
        Eigen::Vector3d p;
        SurfacePointAtPixel(mesh, r, x, y, &p);
        if (FN.row(t).dot(eye - p) > 0.0) {
          front.at<uchar>(y, x) = 255;
        } else {
          r.color.at<cv::Vec3b>(y, x) = cv::Vec3b(25, 20, 90);
        }
      }
    }
    // Detect on a half-size image (faster; the face is ~250 px there), predict at full size.
    cv::Mat small;
    const double ds = W >= 600 ? 0.5 : 1.0;
    cv::resize(r.color, small, cv::Size(), ds, ds, cv::INTER_AREA);
    dlib::cv_image<dlib::bgr_pixel> dimg_small(small);
    std::vector<dlib::rect_detection> dets;
    detector(dimg_small, dets, 0.0);
    if (dets.empty()) continue;
    const auto best = std::max_element(dets.begin(), dets.end(),
                                       [](const dlib::rect_detection& a,
                                          const dlib::rect_detection& b) {
                                         return a.detection_confidence < b.detection_confidence;
                                       });
    const dlib::rectangle box(
        static_cast<long>(best->rect.left() / ds), static_cast<long>(best->rect.top() / ds),
        static_cast<long>(best->rect.right() / ds), static_cast<long>(best->rect.bottom() / ds));
    dlib::cv_image<dlib::bgr_pixel> dimg(r.color);
    const dlib::full_object_detection shape = models->predictor(dimg, box);
    if (shape.num_parts() != 68) continue;
    ++res.views_with_face;
    std::vector<Eigen::Vector2d> pts2d;
    const int snap = static_cast<int>(std::ceil(options.max_snap_px));
    for (int k = 0; k < 68; ++k) {
      const double u = shape.part(k).x(), v = shape.part(k).y();
      pts2d.emplace_back(u, v);
      const int xi = static_cast<int>(std::lround(u)), yi = static_cast<int>(std::lround(v));
      int bx = -1, by = -1;
      double bd = 1e30;
      for (int dy = -snap; dy <= snap; ++dy) {
        for (int dx = -snap; dx <= snap; ++dx) {
          const int x = xi + dx, y = yi + dy;
          if (x < 0 || y < 0 || x >= W || y >= W) continue;
          if (!front.at<uchar>(y, x)) continue;
          const double d = dx * dx + dy * dy;
          if (d < bd && d <= options.max_snap_px * options.max_snap_px) {
            bd = d;
            bx = x;
            by = y;
          }
        }
      }
      if (bx < 0) continue;
      Eigen::Vector3d p;
      if (SurfacePointAtPixel(mesh, r, bx, by, &p)) samples[k].push_back(p);
    }
    res.view_points.push_back(std::move(pts2d));
  }
  if (res.views_with_face == 0) return res;

  PointGrid grid(mesh.V, 3.0);
  for (int k = 0; k < 68; ++k) {
    auto& S = samples[k];
    if (S.empty()) continue;
    Eigen::Vector3d med;
    for (int c = 0; c < 3; ++c) {
      std::vector<double> v;
      for (const auto& p : S) v.push_back(p[c]);
      std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
      med[c] = v[v.size() / 2];
    }
    std::vector<double> d;
    for (const auto& p : S) d.push_back((p - med).norm());
    std::vector<double> ds = d;
    std::nth_element(ds.begin(), ds.begin() + ds.size() / 2, ds.end());
    const double spread = ds[ds.size() / 2];
    const double cut = std::max(4.0, 3.0 * spread);
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int n = 0;
    for (size_t i = 0; i < S.size(); ++i)
      if (d[i] <= cut) mean += S[i], ++n;
    mean /= n;
    double dd;
    const int v = grid.Nearest(mean, 15.0, &dd);
    if (v < 0) continue;
    res.vertex[k] = v;
    res.points[k] = mean / s;
    res.spread_mm[k] = spread;
  }
  return res;
}

}  // namespace facerig
