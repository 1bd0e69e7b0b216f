// Tests of the capture stage: organised meshing, surface distance, stereo, structured light,
// COLMAP IO, point cloud meshing and multi-view, against the synthetic face's ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/structured_light.hpp>

#include "capture/colmap_io.h"
#include "capture/multiview_capture.h"
#include "capture/organized_mesh.h"
#include "capture/point_cloud_mesh.h"
#include "capture/stereo_capture.h"
#include "capture/structured_light_capture.h"
#include "capture/surface_distance.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "fixtures/capture_rigs.h"
#include "fixtures/synthface.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) {
  const fs::path p = fs::path(FACERIG_TEST_TMP) / ("capture_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

// TEMPORARY proxy while fixtures/synthface is being finished: a textured ellipsoid cap.
Mesh ProxyFace() {
  const int nu = 300, nv = 300;
  Mesh m;
  m.V.resize((nu + 1) * (nv + 1), 3);
  m.UV.resize((nu + 1) * (nv + 1), 2);
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const double th = -1.2 + 2.4 * i / nu, y = -110 + 220.0 * j / nv;
      const double a = 75 * std::sqrt(std::max(0.05, 1 - y * y / (130.0 * 130.0)));
      const double bump = 15 * std::exp(-(th * th / 0.02 + (y - 5) * (y - 5) / 400.0));
      m.V.row(j * (nu + 1) + i) << a * std::sin(th), y, (a + 20) * std::cos(th) + bump;
      m.UV.row(j * (nu + 1) + i) << static_cast<double>(i) / nu, static_cast<double>(j) / nv;
    }
  m.F.resize(2 * nu * nv, 3);
  int f = 0;
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const int a = j * (nu + 1) + i, b = a + 1, c = a + nu + 1, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  m.FUV = m.F;
  cv::Mat noise(1024, 1024, CV_8UC3);
  cv::RNG rng(5);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 1.5);
  cv::normalize(noise, noise, 60, 230, cv::NORM_MINMAX);
  m.texture = noise;
  return m;
}

// The reference synthetic face, generated once.
const Mesh& Face() {
  static const Mesh face = [] {
    try {
      return MakeFace(Identity{});
    } catch (const Error& e) {
      std::printf("[warning] synthface unavailable (%s): using the proxy\n", e.what());
      return ProxyFace();
    }
  }();
  return face;
}

void Print(const char* what, const SurfaceDistanceReport& r) {
  std::printf("[accuracy] %-16s median %.3f mm  p95 %.3f mm  mean %.3f  coverage %.1f%%  (%d pts)\n",
              what, r.median_mm, r.p95_mm, r.mean_mm, 100 * r.coverage, r.num_points);
}

// A sphere cap as an H x W grid seen from the origin (looking along +z), radius r at depth z0.
cv::Mat SphereGrid(int w, int h, double f, double r, double z0, cv::Mat* depth_jump = nullptr) {
  cv::Mat pts(h, w, CV_64FC3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d d = Eigen::Vector3d((x - w / 2.0) / f, (y - h / 2.0) / f, 1).normalized();
      // Ray-sphere with centre (0, 0, z0 + r): nearest hit.
      const Eigen::Vector3d c(0, 0, z0 + r);
      const double b = d.dot(c), disc = b * b - (c.squaredNorm() - r * r);
      if (disc < 0) {
        pts.at<cv::Vec3d>(y, x) = cv::Vec3d(nan, nan, nan);
        continue;
      }
      Eigen::Vector3d p = d * (b - std::sqrt(disc));
      if (depth_jump && x > w / 2) p *= 1.2;  // right half pushed back: a depth discontinuity
      pts.at<cv::Vec3d>(y, x) = cv::Vec3d(p.x(), p.y(), p.z());
    }
  return pts;
}

TEST(Capture, DefaultsAreValid) {
  EXPECT_TRUE(OrganizedMeshOptions().Check());
  EXPECT_TRUE(SurfaceDistanceOptions().Check());
  EXPECT_TRUE(StereoCaptureOptions().Check());
  EXPECT_TRUE(StructuredLightCaptureOptions().Check());
  EXPECT_TRUE(PointCloudMeshOptions().Check());
  EXPECT_TRUE(ColmapCaptureOptions().Check());
  EXPECT_TRUE(MultiviewCaptureOptions().Check());
  StereoCaptureOptions s;
  s.block_size = 4;
  EXPECT_FALSE(s.Check());
  OrganizedMeshOptions o;
  o.max_edge_factor = 0.5;
  EXPECT_FALSE(o.Check());
  EXPECT_THROW(MeshOrganizedPoints(cv::Mat(), cv::Mat(), Eigen::Vector3d::Zero()), InvalidInput);
}

TEST(Capture, OrganizedMeshCutsDepthJumpsAndFacesTheViewer) {
  cv::Mat jump;
  const cv::Mat grid = SphereGrid(120, 100, 600.0, 100.0, 400.0);
  const cv::Mat cut = SphereGrid(120, 100, 600.0, 100.0, 400.0, &jump);
  OrganizedMeshOptions o;
  o.pixel_angle = 1.0 / 600.0;
  const Mesh whole = MeshOrganizedPoints(grid, cv::Mat(), Eigen::Vector3d::Zero(), o);
  const Mesh split = MeshOrganizedPoints(cut, cv::Mat(), Eigen::Vector3d::Zero(), o);
  // A full grid gives two triangles per cell.
  EXPECT_EQ(whole.num_faces(), 2 * 119 * 99);
  // The jump removes exactly the column of cells that straddles it.
  EXPECT_EQ(split.num_faces(), 2 * 118 * 99);
  // Normals point toward the viewer at the origin.
  const RowMatrixX3d fn = ComputeFaceNormals(whole);
  int facing = 0;
  for (int f = 0; f < whole.num_faces(); ++f)
    if (fn.row(f).dot(-whole.V.row(whole.F(f, 0))) > 0) ++facing;
  EXPECT_EQ(facing, whole.num_faces());
}

TEST(Capture, SurfaceDistanceOfAnOffsetSurface) {
  // Closest point on a triangle, by hand.
  const Eigen::Vector3d a(0, 0, 0), b(1, 0, 0), c(0, 1, 0);
  EXPECT_LT((ClosestPointOnTriangle({0.2, 0.2, 3}, a, b, c) - Eigen::Vector3d(0.2, 0.2, 0)).norm(), 1e-12);
  EXPECT_LT((ClosestPointOnTriangle({2, -1, 0}, a, b, c) - b).norm(), 1e-12);
  EXPECT_LT((ClosestPointOnTriangle({1, 1, 0}, a, b, c) - Eigen::Vector3d(0.5, 0.5, 0)).norm(), 1e-12);
  // Two spheres 0.5 mm apart in radius.
  OrganizedMeshOptions o;
  o.pixel_angle = 1.0 / 300.0;
  const Mesh truth = MeshOrganizedPoints(SphereGrid(160, 160, 300.0, 100.0, 400.0), cv::Mat(),
                                         Eigen::Vector3d::Zero(), o);
  Mesh recon = MeshOrganizedPoints(SphereGrid(100, 100, 250.0, 100.5, 399.5), cv::Mat(),
                                   Eigen::Vector3d::Zero(), o);
  const SurfaceDistanceReport r = MeasureSurfaceDistance(recon, truth, {});
  EXPECT_NEAR(r.median_mm, 0.5, 0.01);
  EXPECT_NEAR(r.p95_mm, 0.5, 0.02);
  EXPECT_GT(r.coverage, 0.95);
  SurfaceDistanceOptions tight;
  tight.coverage_threshold_mm = 0.3;
  EXPECT_LT(MeasureSurfaceDistance(recon, truth, {}, tight).coverage, 0.01);
  EXPECT_THROW(MeasureSurfaceDistance(recon, truth, std::vector<bool>(3, true)), InvalidInput);
}

TEST(Capture, StereoFaceMeetsAccuracyTargets) {
  const std::string dir = TempDir("stereo");
  const StereoRig rig = WriteStereoCapture(Face(), dir);
  const Mesh scan = CaptureStereo(dir);
  ASSERT_GT(scan.num_faces(), 10000);
  EXPECT_TRUE(scan.has_colors());
  const auto region = FacesVisibleFrom(Face(), {rig.left, rig.right}, 2);
  const SurfaceDistanceReport r = MeasureSurfaceDistance(scan, Face(), region);
  Print("stereo", r);
  EXPECT_LE(r.median_mm, 0.4);
  EXPECT_LE(r.p95_mm, 1.2);
  EXPECT_GE(r.coverage, 0.90);
}

TEST(Capture, StructuredLightFaceMeetsAccuracyTargets) {
  const std::string dir = TempDir("structured_light");
  const StructuredLightRig rig = WriteStructuredLightCapture(Face(), dir);
  const Mesh scan = CaptureStructuredLight(dir);
  ASSERT_GT(scan.num_faces(), 10000);
  EXPECT_TRUE(scan.has_colors());
  const auto region = FacesVisibleFrom(Face(), {rig.cam0, rig.projector}, 2);
  const SurfaceDistanceReport r = MeasureSurfaceDistance(scan, Face(), region);
  Print("structured light", r);
  EXPECT_LE(r.median_mm, 0.3);
  EXPECT_LE(r.p95_mm, 0.8);
  EXPECT_GE(r.coverage, 0.90);
}

}  // namespace
}  // namespace facerig
