// Tests of the capture stage: organised meshing, surface distance, stereo, structured light,
// COLMAP IO, point cloud meshing and multi-view, against the synthetic face's ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <tuple>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/structured_light.hpp>

#include "tests/test_dir.h"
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

std::string TempDir(const std::string& name) { return FreshTestDir("capture_" + name).string(); }

// The reference synthetic face, generated once.
const Mesh& Face() {
  static const Mesh face = MakeFace(Identity{});
  return face;
}

void Print(const char* what, const SurfaceDistanceReport& r) {
  std::printf(
      "[accuracy] %-16s median %.3f mm  p95 %.3f mm  mean %.3f  coverage %.1f%%  (%d pts)\n", what,
      r.median_mm, r.p95_mm, r.mean_mm, 100 * r.coverage, r.num_points);
}

// A sphere cap as an H x W grid seen from the origin (looking along +z), radius r at depth z0.
cv::Mat SphereGrid(int w, int h, double f, double r, double z0, cv::Mat* depth_jump = nullptr) {
  cv::Mat pts(h, w, CV_64FC3);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d d =
          Eigen::Vector3d((x - w / 2.0) / f, (y - h / 2.0) / f, 1).normalized();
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
  EXPECT_LT((ClosestPointOnTriangle({0.2, 0.2, 3}, a, b, c) - Eigen::Vector3d(0.2, 0.2, 0)).norm(),
            1e-12);
  EXPECT_LT((ClosestPointOnTriangle({2, -1, 0}, a, b, c) - b).norm(), 1e-12);
  EXPECT_LT((ClosestPointOnTriangle({1, 1, 0}, a, b, c) - Eigen::Vector3d(0.5, 0.5, 0)).norm(),
            1e-12);
  // Degenerate triangles (collinear or coincident corners): a finite point on them.
  for (const auto& [p, q, r] : {std::make_tuple(a, b, Eigen::Vector3d(2, 0, 0)), std::make_tuple(a, a, a)}) {
    const Eigen::Vector3d x = ClosestPointOnTriangle({0.5, 0.3, 0.2}, p, q, r);
    EXPECT_TRUE(x.allFinite());
    EXPECT_LT(std::abs(x.y()) + std::abs(x.z()), 1e-12);
  }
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
  // Every step keeps most of the face: SGBM matches every column (full-width search), the
  // discontinuity erosion and the mesh keep the sides of the face seen at grazing angles.
  const StereoPoints sp = ComputeStereoPoints(cv::imread(dir + "/left.png"),
                                              cv::imread(dir + "/right.png"), rig.left, rig.right);
  std::printf("  valid pixels: SGBM %d, inside %d, textured %d, after erosion %d\n",
              sp.valid_sgbm, sp.valid_inside, sp.valid_textured, sp.num_valid);
  EXPECT_GT(sp.num_valid, 0.98 * sp.valid_textured);
  // The faces seen within 70 degrees of their normal are all covered; beyond that (the sides
  // of the mask toward the ears) most are.
  const auto frontal = FacesVisibleFrom(Face(), {rig.left, rig.right}, 2, 1, 70.0);
  const double frontal_coverage = MeasureSurfaceDistance(scan, Face(), frontal).coverage;
  std::printf("  coverage of the faces seen within 70 deg: %.1f%%\n", 100 * frontal_coverage);
  EXPECT_LE(r.median_mm, 0.4);
  EXPECT_LE(r.p95_mm, 1.2);
  EXPECT_GE(r.coverage, 0.90);
  EXPECT_GE(frontal_coverage, 0.99);
}

// The stereo settings are not tuned to one face: other identities and head poses (turned,
// tilted) meet the same targets.
TEST(Capture, StereoOtherFacesAndPosesMeetAccuracyTargets) {
  struct Case {
    int identity;
    double yaw_deg, pitch_deg;
  };
  for (const Case& c : {Case{3, 0, 0}, Case{6, 20, 0}, Case{8, -15, 10}}) {
    Mesh face = MakeFace(BuiltinIdentity(c.identity));
    const Eigen::Matrix3d rot =
        (Eigen::AngleAxisd(c.yaw_deg * M_PI / 180, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(c.pitch_deg * M_PI / 180, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
    face.V = (face.V * rot.transpose()).eval();
    if (face.N.rows() == face.V.rows()) face.N = (face.N * rot.transpose()).eval();
    const std::string dir = TempDir("stereo_pose");
    const StereoRig rig = WriteStereoCapture(face, dir);
    const Mesh scan = CaptureStereo(dir);
    const auto region = FacesVisibleFrom(face, {rig.left, rig.right}, 2);
    const SurfaceDistanceReport r = MeasureSurfaceDistance(scan, face, region);
    const std::string what = "stereo id " + std::to_string(c.identity) + " yaw " +
                             std::to_string(static_cast<int>(c.yaw_deg));
    Print(what.c_str(), r);
    EXPECT_LE(r.median_mm, 0.4) << what;
    EXPECT_LE(r.p95_mm, 1.2) << what;
    EXPECT_GE(r.coverage, 0.90) << what;
  }
}

// ximgproc's DisparityWLSFilter with left-right confidence (StereoCaptureOptions::wls_filter)
// runs, but on this face it smooths the steep sides away: it is off by default
// (docs/accuracy/capture.md).
TEST(Capture, StereoWlsFilterIsMeasuredAndOffByDefault) {
  EXPECT_FALSE(StereoCaptureOptions().wls_filter);
  const std::string dir = TempDir("stereo_wls");
  const StereoRig rig = WriteStereoCapture(Face(), dir);
  StereoCaptureOptions o;
  o.wls_filter = true;
  const Mesh scan = CaptureStereo(dir, o);
  ASSERT_GT(scan.num_faces(), 10000);
  const auto region = FacesVisibleFrom(Face(), {rig.left, rig.right}, 2);
  const SurfaceDistanceReport wls = MeasureSurfaceDistance(scan, Face(), region);
  const SurfaceDistanceReport plain = MeasureSurfaceDistance(CaptureStereo(dir), Face(), region);
  Print("stereo + WLS", wls);
  EXPECT_LE(wls.median_mm, 0.4);
  EXPECT_LT(wls.coverage, plain.coverage);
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

TEST(Capture, StereoBadInputThrowsInvalidInput) {
  const std::string dir = TempDir("stereo_bad");
  StereoRigOptions o;
  o.imaging.width = 320;
  o.imaging.height = 240;
  o.imaging.focal_px = 450;
  o.imaging.supersample = 1;
  WriteStereoCapture(Face(), dir, o);
  // Images of mismatched sizes.
  const std::string sized = TempDir("stereo_sized");
  for (const char* f : {"left.png", "calibration.yml"})
    fs::copy_file(fs::path(dir) / f, fs::path(sized) / f);
  cv::Mat right = cv::imread(dir + "/right.png");
  cv::resize(right, right, cv::Size(300, 240));
  cv::imwrite(sized + "/right.png", right);
  EXPECT_THROW(CaptureStereo(sized), InvalidInput);
  // A calibration without the right camera's intrinsics.
  const std::string missing = TempDir("stereo_missing");
  for (const char* f : {"left.png", "right.png"})
    fs::copy_file(fs::path(dir) / f, fs::path(missing) / f);
  {
    std::ifstream in(dir + "/calibration.yml");
    std::ofstream out(missing + "/calibration.yml");
    std::string line;
    bool skip = false;
    while (std::getline(in, line)) {
      if (line.rfind("K2:", 0) == 0)
        skip = true;
      else if (skip && !line.empty() && line[0] != ' ')
        skip = false;
      if (!skip) out << line << "\n";
    }
  }
  EXPECT_THROW(CaptureStereo(missing), InvalidInput);
  // Textureless images: an empty disparity map.
  const std::string blank = TempDir("stereo_blank");
  fs::copy_file(fs::path(dir) / "calibration.yml", fs::path(blank) / "calibration.yml");
  const cv::Mat grey(240, 320, CV_8UC3, cv::Scalar(90, 90, 90));
  cv::imwrite(blank + "/left.png", grey);
  cv::imwrite(blank + "/right.png", grey);
  EXPECT_THROW(CaptureStereo(blank), InvalidInput);
  EXPECT_THROW(CaptureStereo(dir + "/nonexistent"), IoError);
}

TEST(Capture, GrayCodeDecodingAgreesWithOpenCV) {
  // The projector's own patterns seen by a camera that is the projector: every pixel decodes
  // to itself, as OpenCV's getProjPixel says.
  const int w = 200, h = 120;
  const std::vector<cv::Mat> pat = GenerateGrayCodePatterns(w, h);
  const cv::Mat white(h, w, CV_8U, cv::Scalar(230)), black(h, w, CV_8U, cv::Scalar(10));
  const DecodedCodes d = DecodeGrayCode(pat, white, black, w, h);
  EXPECT_EQ(d.num_decoded, w * h);
  cv::structured_light::GrayCodePattern::Params params;
  params.width = w;
  params.height = h;
  auto gray = cv::structured_light::GrayCodePattern::create(params);
  int mismatches = 0;
  for (int y = 0; y < h; y += 7)
    for (int x = 0; x < w; x += 3) {
      cv::Point p;
      ASSERT_FALSE(gray->getProjPixel(pat, x, y, p));
      const cv::Vec2i c = d.codes.at<cv::Vec2i>(y, x);
      if (c[0] != p.x || c[1] != p.y || c[0] != x || c[1] != y) ++mismatches;
    }
  EXPECT_EQ(mismatches, 0);
  std::vector<cv::Mat> fewer(pat.begin(), pat.end() - 2);
  EXPECT_THROW(DecodeGrayCode(fewer, white, black, w, h), InvalidInput);
}

// A random-ish COLMAP model with non-contiguous ids.
ColmapModel SampleModel() {
  ColmapModel m;
  PinholeCamera c = PinholeCamera::FromFocal(640, 480, 700);
  m.cameras[3] = c;
  c.dist << -0.1, 0.01, 0.001, -0.002, 0;
  m.cameras[17] = c;
  for (int i = 0; i < 3; ++i) {
    ColmapImage im;
    im.image_id = 5 + 10 * i;
    im.camera_id = i == 1 ? 17 : 3;
    im.name = "cam_" + std::to_string(i) + ".png";
    im.cam_from_world = LookAt(Eigen::Vector3d(100.0 * (i - 1), 10, 500), Eigen::Vector3d(0, 0, 0),
                               Eigen::Vector3d(0, 1, 0));
    m.images.push_back(im);
  }
  for (int k = 0; k < 50; ++k) {
    ColmapPoint3D p;
    p.id = 1000 + 7 * k;
    p.xyz = Eigen::Vector3d(std::sin(k) * 50, std::cos(k * 1.3) * 40, 10.0 * k / 50);
    p.rgb = {static_cast<std::uint8_t>(k), 100, 200};
    p.error = 0.5;
    p.image_ids = {5, 25};
    m.points.push_back(p);
  }
  return m;
}

void ExpectSameModel(const ColmapModel& a, const ColmapModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, c] : a.cameras) {
    ASSERT_TRUE(b.cameras.count(id));
    EXPECT_LT((c.K - b.cameras.at(id).K).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((c.dist - b.cameras.at(id).dist).cwiseAbs().maxCoeff(), 1e-12);
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (size_t i = 0; i < a.images.size(); ++i) {
    EXPECT_EQ(a.images[i].image_id, b.images[i].image_id);
    EXPECT_EQ(a.images[i].camera_id, b.images[i].camera_id);
    EXPECT_EQ(a.images[i].name, b.images[i].name);
    EXPECT_LT((a.images[i].cam_from_world.matrix() - b.images[i].cam_from_world.matrix())
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
  }
  ASSERT_EQ(a.points.size(), b.points.size());
  for (size_t i = 0; i < a.points.size(); ++i) {
    EXPECT_EQ(a.points[i].id, b.points[i].id);
    EXPECT_LT((a.points[i].xyz - b.points[i].xyz).norm(), 1e-9);
    EXPECT_EQ(a.points[i].rgb, b.points[i].rgb);
    EXPECT_EQ(a.points[i].image_ids, b.points[i].image_ids);
  }
}

TEST(Capture, ColmapModelTextAndBinaryRoundTrip) {
  const ColmapModel m = SampleModel();
  const std::string text = TempDir("colmap_text"), bin = TempDir("colmap_bin");
  WriteColmapModelTextFiles(text, m);
  WriteColmapModelBinary(bin, m);
  ExpectSameModel(m, ReadColmapModel(text));
  ExpectSameModel(m, ReadColmapModel(bin));
  EXPECT_EQ(ReadColmapModel(bin).PosedCameras()[1].camera.dist(0), -0.1);
  // Bad lines and truncated records.
  { std::ofstream(text + "/points3D.txt", std::ios::app) << "12 1.0 2.0 abc 1 2 3 0.5\n"; }
  EXPECT_THROW(ReadColmapModel(text), InvalidInput);
  WriteColmapModelTextFiles(text, m);
  { std::ofstream(text + "/cameras.txt", std::ios::app) << "9 PINHOLE 640 480 700 700\n"; }
  EXPECT_THROW(ReadColmapModel(text), InvalidInput);
  WriteColmapModelTextFiles(text, m);
  { std::ofstream(text + "/images.txt", std::ios::app) << "99 1 0 0 0 0 0 0 42 x.png\n\n"; }
  EXPECT_THROW(ReadColmapModel(text), InvalidInput);  // unknown camera id 42
  const std::string data = ReadFileToString(bin + "/images.bin");
  WriteTextFileAtomically(bin + "/images.bin", data.substr(0, data.size() - 20));
  EXPECT_THROW(ReadColmapModel(bin), InvalidInput);
  EXPECT_THROW(ReadColmapModel(TempDir("colmap_empty")), IoError);
}

// Points on a sphere cap of radius 80 (normals optional), seen from +z.
Mesh CapCloud(bool normals) {
  Mesh cloud;
  const int n = 20000;
  cloud.V.resize(n, 3);
  cloud.C.resize(n, 3);
  if (normals) cloud.N.resize(n, 3);
  cv::RNG rng(3);
  for (int i = 0; i < n; ++i) {
    const double th = std::acos(1 - rng.uniform(0.0, 0.3)), ph = rng.uniform(0.0, 2 * M_PI);
    const Eigen::Vector3d d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
    cloud.V.row(i) = 80 * d.transpose();
    cloud.C.row(i) << 200, 100, 50;
    if (normals) cloud.N.row(i) = d.transpose();
  }
  return cloud;
}

double MedianSphereError(const Mesh& m, double r) {
  std::vector<double> e;
  for (int i = 0; i < m.num_vertices(); ++i) e.push_back(std::abs(m.V.row(i).norm() - r));
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  return e[e.size() / 2];
}

TEST(Capture, PointCloudPoissonFollowsTheSurfaceAndFacesOut) {
  for (bool normals : {false, true}) {
    const Mesh m = MeshPointCloud(CapCloud(normals), {});
    ASSERT_GT(m.num_faces(), 1000);
    EXPECT_LT(MedianSphereError(m, 80.0), 0.1);
    EXPECT_TRUE(m.has_colors());
    // Trimmed to the cap: nothing below its rim (z = 80 * 0.7 = 56).
    EXPECT_GT(m.V.col(2).minCoeff(), 50.0);
    const RowMatrixX3d fn = ComputeFaceNormals(m);
    int out = 0;
    for (int f = 0; f < m.num_faces(); ++f)
      if (fn.row(f).dot(m.V.row(m.F(f, 0))) > 0) ++out;
    EXPECT_GT(out, 0.99 * m.num_faces());
  }
  // --points: a PLY cloud without normals, read from disk.
  const std::string dir = TempDir("points");
  WriteMesh(dir + "/cloud.ply", CapCloud(false));
  const Mesh from_file = CapturePoints(dir + "/cloud.ply");
  EXPECT_LT(MedianSphereError(from_file, 80.0), 0.1);
  EXPECT_THROW(CapturePoints(dir + "/missing.ply"), IoError);
  Mesh few;
  few.V.resize(5, 3);
  few.V.setZero();
  EXPECT_THROW(MeshPointCloud(few, {}), InvalidInput);
}

TEST(Capture, ColmapWorkspaceFusedAndMeshed) {
  const std::string ws = TempDir("colmap_ws");
  fs::create_directories(ws + "/sparse/0");
  fs::create_directories(ws + "/dense");
  ColmapModel m = SampleModel();
  WriteColmapModelBinary(ws + "/sparse/0", m);
  // fused.ply with normals and its visibility file; centre of the sample cameras is +z.
  Mesh fused = CapCloud(true);
  WriteMeshOptions wo;
  wo.normals = true;
  WriteMesh(ws + "/dense/fused.ply", fused, wo);
  WriteColmapVisibility(ws + "/dense/fused.ply.vis",
                        std::vector<std::vector<int>>(fused.num_vertices(), {0, 2}));
  const ColmapFused read = ReadColmapFused(ws + "/dense/fused.ply");
  EXPECT_EQ(read.visibility.size(), static_cast<size_t>(fused.num_vertices()));
  EXPECT_TRUE(read.cloud.has_normals());
  ColmapCaptureOptions o;
  o.scale = 2.0;  // e.g. a model in half-millimetres
  const Mesh scan = CaptureColmap(ws, o);
  EXPECT_LT(MedianSphereError(scan, 160.0), 0.2);
  // A COLMAP mesh takes precedence.
  Mesh tri;
  tri.V.resize(3, 3);
  tri.V << 0, 0, 0, 1, 0, 0, 0, 1, 0;
  tri.F.resize(1, 3);
  tri.F << 0, 1, 2;
  WriteMesh(ws + "/dense/meshed-poisson.ply", tri);
  EXPECT_EQ(CaptureColmap(ws).num_faces(), 1);
  // A .vis that does not match the cloud.
  WriteColmapVisibility(ws + "/dense/fused.ply.vis", {{0}});
  EXPECT_THROW(ReadColmapFused(ws + "/dense/fused.ply"), InvalidInput);
}

// A small ring (640x480, half the default focal length) keeps COLMAP on 2 cores in seconds;
// the full-size 10-camera ring is measured by bench/bench_capture (BM_MultiviewCapture).
MultiviewRigOptions SmallRing(std::vector<double> yaw) {
  MultiviewRigOptions o;
  o.imaging.width = 640;
  o.imaging.height = 480;
  o.imaging.focal_px = 900;
  o.imaging.supersample = 1;
  o.yaw_deg = std::move(yaw);
  o.pitch_deg = {0};
  return o;
}

TEST(Capture, MultiviewWithGivenPosesRunsColmapAndMeetsAccuracy) {
  const std::string dir = TempDir("multiview");
  const auto cams = WriteMultiviewCapture(Face(), dir, SmallRing({-20, 0, 20}));
  MultiviewCaptureOptions o;
  o.mesh.poisson_depth = 8;
  const MultiviewResult r = ReconstructMultiview(dir, o);
  std::printf("[multiview] given poses: %d sparse points, %d pairs, %d fused points\n",
              r.num_sparse_points, r.num_pairs, r.num_fused_points);
  EXPECT_GT(r.num_sparse_points, 200);
  EXPECT_GE(r.num_pairs, 2);
  ASSERT_EQ(r.colmap_cameras.size(), cams.size());
  EXPECT_LT(r.centre_max_mm, 1e-3);  // point_triangulator keeps the given poses
  std::vector<PinholeCamera> pc;
  for (const auto& c : cams) pc.push_back(c.camera);
  const SurfaceDistanceReport acc =
      MeasureSurfaceDistance(r.mesh, Face(), FacesVisibleFrom(Face(), pc, 2));
  Print("multiview 640px", acc);
  EXPECT_LE(acc.median_mm, 0.5);
  EXPECT_GE(acc.coverage, 0.85);
}

TEST(Capture, MultiviewMapperRecoversCameraCentres) {
  const std::string dir = TempDir("multiview_mapper");
  WriteMultiviewCapture(Face(), dir, SmallRing({-30, -15, 0, 15, 30}));
  MultiviewCaptureOptions o;
  o.use_given_poses = false;
  o.mesh.poisson_depth = 8;
  const MultiviewResult r = ReconstructMultiview(dir, o);
  std::printf(
      "[multiview] mapper: %zu cameras registered, centres rms %.3f max %.3f mm, scale %.3f\n",
      r.colmap_cameras.size(), r.centre_rms_mm, r.centre_max_mm, r.alignment.scale);
  EXPECT_EQ(r.colmap_cameras.size(), 5u);
  EXPECT_LE(r.centre_max_mm, 1.0);
  EXPECT_GT(r.mesh.num_faces(), 1000);
}

TEST(Capture, MultiviewBadInput) {
  const std::string dir = TempDir("multiview_bad");
  WriteMultiviewCapture(Face(), dir, SmallRing({-20, 20}));
  cv::Mat img = cv::imread(dir + "/images/cam_00.png");
  cv::resize(img, img, cv::Size(320, 240));
  cv::imwrite(dir + "/images/cam_00.png", img);
  MultiviewCaptureOptions o;
  o.run_colmap = false;
  EXPECT_THROW(ReconstructMultiview(dir, o), InvalidInput);
  EXPECT_THROW(ReconstructMultiview(dir + "/none", o), IoError);
  MultiviewCaptureOptions bad;
  bad.voxel_mm = 0;
  EXPECT_THROW(ReconstructMultiview(dir, bad), InvalidInput);
  // An image name in the calibration that leaves images/ is refused before anything is read.
  const std::string yml = dir + "/calibration.yml";
  std::ifstream in(yml);
  std::string text((std::istreambuf_iterator<char>(in)), {});
  const size_t at = text.find("cam_00.png");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, 10, "../../cam_00.png");
  std::ofstream(yml) << text;
  try {
    ReconstructMultiview(dir, o);
    ADD_FAILURE() << "an image outside images/ was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("leaves the images folder"), std::string::npos) << e.what();
  }
}

// Sizes read from calibrations are bounded before they become allocations.
TEST(Capture, CalibratedSizesAreBoundedBeforeAllocation) {
  EXPECT_THROW(GenerateGrayCodePatterns(kMaxProjectorSide + 1, 64), InvalidInput);
  EXPECT_THROW(GenerateGrayCodePatterns(64, 1000000000), InvalidInput);
  EXPECT_EQ(GenerateGrayCodePatterns(64, 32).size(), 2u * (6 + 5));
  const std::string dir = TempDir("colmap_huge_camera");
  std::ofstream(dir + "/cameras.txt") << "1 PINHOLE 2000000 480 500 500 320 240\n";
  EXPECT_THROW(ReadColmapCamerasText(dir + "/cameras.txt"), InvalidInput);
}

}  // namespace
}  // namespace facerig
