// Tests of core/camera.h and core/render.h: projection against OpenCV, rasterized depth and
// surface points against analytic geometry, shading sources, projector shadows, calibration
// file round trips and their errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/calib3d.hpp>
#include <random>
#include <string>

#include "tests/test_dir.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/render.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;

std::string TempDir(const std::string& name) { return FreshTestDir("render_" + name).string(); }

// A (nx+1) x (ny+1) vertex grid over [x0, x0+sx] x [y0, y0+sy], z = height(x, y), faces CCW
// seen from +z, UVs spanning [0,1]^2.
template <typename Height>
Mesh MakeGrid(int nx, int ny, double x0, double y0, double sx, double sy, Height height) {
  Mesh m;
  m.V.resize((nx + 1) * (ny + 1), 3);
  m.UV.resize((nx + 1) * (ny + 1), 2);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      const double x = x0 + sx * i / nx, y = y0 + sy * j / ny;
      m.V.row(j * (nx + 1) + i) << x, y, height(x, y);
      m.UV.row(j * (nx + 1) + i) << static_cast<double>(i) / nx, static_cast<double>(j) / ny;
    }
  m.F.resize(2 * nx * ny, 3);
  int f = 0;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  m.FUV = m.F;
  return m;
}

Mesh FlatGrid(int n, double size, double z) {
  return MakeGrid(n, n, -size / 2, -size / 2, size, size, [z](double, double) { return z; });
}

Mesh Append(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, b.V;
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return m;
}

PinholeCamera FrontCamera(double distance, int w = 640, int h = 480, double f = 800) {
  PinholeCamera cam = PinholeCamera::FromFocal(w, h, f);
  cam.cam_from_world =
      LookAt(Eigen::Vector3d(0, 0, distance), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  return cam;
}

cv::Mat CvK(const PinholeCamera& c) {
  cv::Mat K(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) K.at<double>(r, k) = c.K(r, k);
  return K;
}

Eigen::Vector2d CvProject(const PinholeCamera& c, const Eigen::Vector3d& X) {
  cv::Mat R(3, 3, CV_64F), t(3, 1, CV_64F), D(1, 5, CV_64F), rvec;
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) R.at<double>(r, k) = c.cam_from_world.linear()(r, k);
    t.at<double>(r) = c.cam_from_world.translation()(r);
  }
  for (int i = 0; i < 5; ++i) D.at<double>(i) = c.dist(i);
  cv::Rodrigues(R, rvec);
  std::vector<cv::Point3d> in{cv::Point3d(X.x(), X.y(), X.z())};
  std::vector<cv::Point2d> out;
  cv::projectPoints(in, rvec, t, CvK(c), D, out);
  return {out[0].x, out[0].y};
}

// Möller–Trumbore: distance along the ray, or NaN.
double RayTriangle(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                   const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-14) return NAN;
  const Eigen::Vector3d s = o - a;
  const double u = s.dot(p) / det;
  const Eigen::Vector3d q = s.cross(e1);
  const double v = d.dot(q) / det;
  if (u < -1e-9 || v < -1e-9 || u + v > 1 + 1e-9) return NAN;
  return e2.dot(q) / det;
}

TEST(Render, DefaultsAreValid) {
  EXPECT_TRUE(RenderOptions().Check());
  EXPECT_TRUE(ProjectorOptions().Check());
  RenderOptions o;
  o.supersample = 2;
  EXPECT_FALSE(o.Check());
  o = RenderOptions();
  o.ambient = -0.1;
  EXPECT_FALSE(o.Check());
}

TEST(Camera, LookAtFollowsOpenCvAxes) {
  const PinholeCamera cam = FrontCamera(500);
  EXPECT_NEAR((cam.center() - Eigen::Vector3d(0, 0, 500)).norm(), 0, 1e-12);
  EXPECT_NEAR((cam.forward() - Eigen::Vector3d(0, 0, -1)).norm(), 0, 1e-12);
  Eigen::Vector2d c, right, up;
  double depth = 0;
  ASSERT_TRUE(cam.Project(Eigen::Vector3d::Zero(), &c, &depth));
  EXPECT_NEAR(depth, 500, 1e-9);
  EXPECT_NEAR(c.x(), 319.5, 1e-9);
  EXPECT_NEAR(c.y(), 239.5, 1e-9);
  ASSERT_TRUE(cam.Project(Eigen::Vector3d(10, 0, 0), &right));
  ASSERT_TRUE(cam.Project(Eigen::Vector3d(0, 10, 0), &up));
  EXPECT_NEAR(right.x() - c.x(), 16.0, 1e-9);                 // world +x appears to the right
  EXPECT_NEAR(up.y() - c.y(), -16.0, 1e-9);                   // world +y (up) appears upward
  EXPECT_FALSE(cam.Project(Eigen::Vector3d(0, 0, 600), &c));  // behind the camera
  EXPECT_THROW(LookAt(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 1)),
               InvalidInput);
}

TEST(Camera, NearestPixelRefusesWhatLiesOutsideWithoutOverflow) {
  int u = -7, v = -7;
  EXPECT_TRUE(NearestPixel(Eigen::Vector2d(3.4, 5.6), 10, 8, &u, &v));
  EXPECT_EQ(u, 3);
  EXPECT_EQ(v, 6);
  EXPECT_TRUE(NearestPixel(Eigen::Vector2d(-0.49, 7.49), 10, 8, &u, &v));
  EXPECT_EQ(u, 0);
  EXPECT_EQ(v, 7);
  const double inf = std::numeric_limits<double>::infinity(),
               nan = std::numeric_limits<double>::quiet_NaN();
  // 2^32 + 3 would wrap to column 3 through a plain cast to int.
  for (const Eigen::Vector2d& px :
       {Eigen::Vector2d(-0.5, 0), Eigen::Vector2d(9.5, 0), Eigen::Vector2d(0, 7.5),
        Eigen::Vector2d(4294967299.0, 2), Eigen::Vector2d(1e300, -1e300), Eigen::Vector2d(inf, 1),
        Eigen::Vector2d(1, nan)}) {
    EXPECT_FALSE(NearestPixel(px, 10, 8, &u, &v)) << px.transpose();
  }
}

TEST(Camera, ProjectMatchesOpenCvWithDistortionAndUnprojectInverts) {
  PinholeCamera cam = PinholeCamera::FromFocal(1280, 960, 1500);
  cam.K(0, 2) = 650.25;
  cam.K(1, 2) = 470.75;
  cam.K(1, 1) = 1510;
  cam.dist << -0.12, 0.08, 0.0015, -0.001, -0.02;
  cam.cam_from_world =
      LookAt(Eigen::Vector3d(60, -40, 480), Eigen::Vector3d(0, 5, 40), Eigen::Vector3d(0.1, 1, 0));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-150, 150);
  double max_err = 0, max_back = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d X(u(rng), u(rng), u(rng) * 0.5 + 40);
    Eigen::Vector2d p;
    double depth = 0;
    ASSERT_TRUE(cam.Project(X, &p, &depth));
    max_err = std::max(max_err, (p - CvProject(cam, X)).norm());
    max_back = std::max(max_back, (cam.Unproject(p, depth) - X).norm());
    const Eigen::Vector3d ray = cam.RayDirection(p);
    EXPECT_NEAR(ray.dot((X - cam.center()).normalized()), 1.0, 1e-12);
  }
  EXPECT_LT(max_err, 1e-6);
  EXPECT_LT(max_back, 1e-6);
}

TEST(Render, FrontoParallelPlaneRendersItsDepth) {
  const Mesh plane = FlatGrid(20, 400, 100);  // camera at z=500 -> depth 400
  const PinholeCamera cam = FrontCamera(500);
  const RenderResult r = Render(plane, cam);
  ASSERT_EQ(r.depth.type(), CV_32F);
  ASSERT_EQ(r.color.type(), CV_8UC3);
  int covered = 0;
  double max_err = 0;
  for (int y = 0; y < r.depth.rows; ++y)
    for (int x = 0; x < r.depth.cols; ++x)
      if (r.triangle_id.at<int>(y, x) >= 0) {
        ++covered;
        max_err = std::max(max_err, std::abs(r.depth.at<float>(y, x) - 400.0));
      } else {
        EXPECT_EQ(r.depth.at<float>(y, x), 0.0f);
      }
  // 400 mm at 400 mm depth and f=800 spans 800 px > image: all covered.
  EXPECT_EQ(covered, 640 * 480);
  EXPECT_LT(max_err, 1e-3);
}

TEST(Render, TiltedSurfaceDepthAndBackProjectionAreExact) {
  // A bumpy height field seen obliquely: per pixel, the rendered triangle and barycentrics must
  // give the exact ray/triangle intersection, and the depth its camera z.
  const Mesh bumpy = MakeGrid(30, 30, -100, -100, 200, 200, [](double x, double y) {
    return 20 * std::sin(x / 30) * std::cos(y / 25);
  });
  PinholeCamera cam = PinholeCamera::FromFocal(320, 240, 400);
  cam.cam_from_world =
      LookAt(Eigen::Vector3d(150, 80, 350), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitY());
  RenderOptions o;
  o.compute_color = false;
  const RenderResult r = Render(bumpy, cam, o);
  const Eigen::Vector3d C = cam.center();
  double max_point = 0, max_depth = 0;
  int checked = 0, nearest_ok = 0, nearest_checked = 0;
  for (int y = 0; y < 240; y += 3)
    for (int x = 0; x < 320; x += 3) {
      Eigen::Vector3d X;
      if (!SurfacePointAtPixel(bumpy, r, x, y, &X)) continue;
      const int t = r.triangle_id.at<int>(y, x);
      const Eigen::Vector3d d = cam.RayDirection(Eigen::Vector2d(x, y));
      const double s = RayTriangle(C, d, bumpy.V.row(bumpy.F(t, 0)), bumpy.V.row(bumpy.F(t, 1)),
                                   bumpy.V.row(bumpy.F(t, 2)));
      ASSERT_TRUE(std::isfinite(s)) << "pixel ray misses its own triangle at " << x << "," << y;
      max_point = std::max(max_point, (C + s * d - X).norm());
      const double z = (cam.cam_from_world * X).z();
      max_depth = std::max(max_depth, std::abs(z - r.depth.at<float>(y, x)));
      ++checked;
      if ((x + y) % 21 == 0) {  // brute force: the nearest hit over all triangles
        ++nearest_checked;
        double best = INFINITY;
        for (int f = 0; f < bumpy.num_faces(); ++f) {
          const double sf = RayTriangle(C, d, bumpy.V.row(bumpy.F(f, 0)),
                                        bumpy.V.row(bumpy.F(f, 1)), bumpy.V.row(bumpy.F(f, 2)));
          if (std::isfinite(sf) && sf > 0) best = std::min(best, sf);
        }
        if (std::abs(best - s) < 1e-3) ++nearest_ok;
      }
    }
  EXPECT_GT(checked, 3000);
  EXPECT_LT(max_point, 0.1);
  EXPECT_LT(max_depth, 1e-3);
  EXPECT_GT(nearest_checked, 50);
  EXPECT_EQ(nearest_ok, nearest_checked);
  // SurfacePoints agrees with SurfacePointAtPixel.
  const cv::Mat pts = SurfacePoints(bumpy, r);
  Eigen::Vector3d X;
  ASSERT_TRUE(SurfacePointAtPixel(bumpy, r, 160, 120, &X));
  EXPECT_NEAR(pts.at<cv::Vec3d>(120, 160)[2], X.z(), 1e-12);
}

TEST(Render, RenderedPositionsAgreeWithProjectPointsUnderDistortion) {
  // Every rendered pixel's surface point, projected by cv::projectPoints, lands on that pixel.
  const Mesh plane = MakeGrid(100, 75, -200, -150, 400, 300,
                              [](double x, double y) { return 15 * std::cos(x / 40) + 0.05 * y; });
  PinholeCamera cam = PinholeCamera::FromFocal(1280, 960, 1400);
  cam.dist << -0.15, 0.1, 0.002, -0.0015, 0.0;
  cam.cam_from_world =
      LookAt(Eigen::Vector3d(30, 20, 520), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitY());
  RenderOptions o;
  o.compute_color = false;
  const RenderResult r = Render(plane, cam, o);
  double max_err = 0;
  int n = 0;
  for (int y = 0; y < 960; y += 7)
    for (int x = 0; x < 1280; x += 7) {
      Eigen::Vector3d X;
      if (!SurfacePointAtPixel(plane, r, x, y, &X)) continue;
      max_err = std::max(max_err, (CvProject(cam, X) - Eigen::Vector2d(x, y)).norm());
      ++n;
    }
  EXPECT_GT(n, 15000);
  EXPECT_LT(max_err, 0.5);
  // And vertices: where a vertex projects inside the image, the rendered depth there matches.
  double max_vertex_depth = 0;
  for (int v = 0; v < plane.num_vertices(); v += 13) {
    if (v % 101 == 0 || v % 101 == 100 || v / 101 == 0 || v / 101 == 75) continue;  // border
    const Eigen::Vector3d X = plane.V.row(v);
    const Eigen::Vector2d p = CvProject(cam, X);
    const int px = static_cast<int>(std::lround(p.x())), py = static_cast<int>(std::lround(p.y()));
    if (px < 0 || py < 0 || px >= 1280 || py >= 960) continue;
    Eigen::Vector3d S;
    ASSERT_TRUE(SurfacePointAtPixel(plane, r, px, py, &S));
    max_vertex_depth = std::max(max_vertex_depth, (S - X).norm());
  }
  EXPECT_LT(max_vertex_depth, 0.5);  // a pixel is ~0.35 mm here
}

TEST(Render, TextureVertexColourAndGrey) {
  Mesh plane = FlatGrid(4, 200, 0);
  const PinholeCamera cam = FrontCamera(300, 200, 200, 200);
  RenderOptions o;
  o.shade = false;
  // Grey default.
  RenderResult r = Render(plane, cam, o);
  EXPECT_EQ(r.color.at<cv::Vec3b>(100, 100), o.default_color);
  // Vertex colours (RGB in the mesh -> BGR image).
  plane.C = RowMatrixX3u8::Zero(plane.num_vertices(), 3);
  plane.C.col(0).setConstant(250);
  plane.C.col(2).setConstant(10);
  r = Render(plane, cam, o);
  EXPECT_EQ(r.color.at<cv::Vec3b>(100, 100), cv::Vec3b(10, 0, 250));
  // Texture wins over vertex colour: left half (u < 0.5) blue, right half green (BGR).
  plane.texture = cv::Mat(64, 64, CV_8UC3, cv::Scalar(255, 0, 0));
  plane.texture(cv::Rect(32, 0, 32, 64)).setTo(cv::Scalar(0, 255, 0));
  ASSERT_TRUE(plane.has_texture());
  r = Render(plane, cam, o);
  // World +x (u grows with x) is image right; the plane spans 200 mm at 300 mm -> 133 px.
  EXPECT_EQ(r.color.at<cv::Vec3b>(100, 60), cv::Vec3b(255, 0, 0));
  EXPECT_EQ(r.color.at<cv::Vec3b>(100, 140), cv::Vec3b(0, 255, 0));
  EXPECT_EQ(r.color.at<cv::Vec3b>(2, 2), o.background);
  // v up: put a red band in the top rows of the texture (v near 1) -> top of the image.
  plane.texture(cv::Rect(0, 0, 64, 8)).setTo(cv::Scalar(0, 0, 255));
  r = Render(plane, cam, o);
  EXPECT_EQ(r.color.at<cv::Vec3b>(38, 100), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(r.color.at<cv::Vec3b>(160, 140), cv::Vec3b(0, 255, 0));
}

TEST(Render, LambertShadingFollowsLightDirection) {
  const Mesh plane = FlatGrid(4, 200, 0);
  const PinholeCamera cam = FrontCamera(300, 101, 101, 200);
  RenderOptions o;  // headlight: facing the camera at the centre -> full albedo
  o.ambient = 0.2;
  o.diffuse = 0.6;
  RenderResult r = Render(plane, cam, o);
  EXPECT_NEAR(r.color.at<cv::Vec3b>(50, 50)[0], 180 * 0.8, 1.0);
  o.light_direction = Eigen::Vector3d(std::sqrt(3.0), 0, 1);  // 60 degrees from the normal
  r = Render(plane, cam, o);
  EXPECT_NEAR(r.color.at<cv::Vec3b>(50, 50)[1], 180 * (0.2 + 0.6 * 0.5), 1.0);
  o.light_direction = Eigen::Vector3d(0, 0, -1);  // from behind: ambient only
  r = Render(plane, cam, o);
  EXPECT_NEAR(r.color.at<cv::Vec3b>(50, 50)[2], 180 * 0.2, 1.0);
}

TEST(Render, BackFaceCullingAndOcclusion) {
  // A near small square in front of a far plane: the near one wins where they overlap.
  Mesh scene = Append(FlatGrid(2, 400, 0), FlatGrid(2, 40, 100));
  const PinholeCamera cam = FrontCamera(500, 200, 200, 300);
  RenderResult r = Render(scene, cam);
  EXPECT_NEAR(r.depth.at<float>(100, 100), 400.0, 1e-3);
  EXPECT_NEAR(r.depth.at<float>(100, 10), 500.0, 1e-3);
  // Seen from behind (z < 0), culling removes both (their fronts face +z).
  PinholeCamera back = cam;
  back.cam_from_world =
      LookAt(Eigen::Vector3d(0, 0, -500), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  RenderOptions o;
  r = Render(scene, back, o);
  EXPECT_GT(cv::countNonZero(r.triangle_id >= 0), 0);
  o.cull_back_faces = true;
  r = Render(scene, back, o);
  EXPECT_EQ(cv::countNonZero(r.triangle_id >= 0), 0);
}

TEST(Render, SupersamplingKeepsGeometryAndNoiseIsSeeded) {
  const Mesh plane =
      MakeGrid(20, 20, -100, -100, 200, 200, [](double x, double) { return 0.2 * x; });
  const PinholeCamera cam = FrontCamera(300, 160, 120, 150);
  RenderOptions o;
  const RenderResult a = Render(plane, cam, o);
  o.supersample = 3;
  const RenderResult b = Render(plane, cam, o);
  EXPECT_EQ(cv::norm(a.depth, b.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::countNonZero(a.triangle_id != b.triangle_id), 0);
  o.noise_sigma = 3;
  o.noise_seed = 7;
  const RenderResult c = Render(plane, cam, o), d = Render(plane, cam, o);
  EXPECT_EQ(cv::norm(c.color, d.color, cv::NORM_INF), 0.0);
  const double diff = cv::norm(c.color, b.color, cv::NORM_L2) / std::sqrt(160.0 * 120 * 3);
  EXPECT_NEAR(diff, 3.0, 0.5);
}

TEST(Projector, OccluderCastsShadowAndPatternIsProjected) {
  // Wall at z = 0, a 40 mm square occluder at z = 150 in front of it; projector at +x,
  // camera at -x, both 600 mm out.
  Mesh scene = Append(FlatGrid(40, 600, 0), FlatGrid(4, 40, 150));
  scene.C = RowMatrixX3u8::Constant(scene.num_vertices(), 3, 200);
  PinholeCamera cam = PinholeCamera::FromFocal(320, 240, 300);
  cam.cam_from_world =
      LookAt(Eigen::Vector3d(-150, 0, 600), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  PinholeCamera proj = PinholeCamera::FromFocal(256, 192, 250);
  proj.cam_from_world =
      LookAt(Eigen::Vector3d(150, 0, 600), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitY());
  ProjectorOptions po;
  po.ambient = 0.1;
  po.gain = 0.8;
  const ProjectorLitRenderer renderer(scene, cam, proj, po);
  const cv::Mat white(192, 256, CV_8UC1, cv::Scalar(255));
  const cv::Mat lit = renderer.Render(white);
  // Shadow centre on the wall: the projector ray through the occluder's centre.
  const Eigen::Vector3d P = proj.center(), O(0, 0, 150);
  const Eigen::Vector3d S = P + (O - P) * (P.z() / (P.z() - O.z()));
  Eigen::Vector2d s_px, o_px, free_px;
  ASSERT_TRUE(cam.Project(S, &s_px));
  ASSERT_TRUE(cam.Project(O, &o_px));
  ASSERT_TRUE(cam.Project(Eigen::Vector3d(0, 100, 0), &free_px));
  auto at = [&](const Eigen::Vector2d& p) {
    return lit.at<cv::Vec3b>(static_cast<int>(std::lround(p.y())),
                             static_cast<int>(std::lround(p.x())))[0];
  };
  EXPECT_NEAR(at(s_px), 200 * 0.1, 2.0);  // ambient only
  EXPECT_GT(at(free_px), 200 * 0.6);
  EXPECT_GT(at(o_px), 200 * 0.6);  // the occluder itself is lit
  EXPECT_EQ(renderer.lit_mask().at<uchar>(static_cast<int>(std::lround(s_px.y())),
                                          static_cast<int>(std::lround(s_px.x()))),
            0);
  // The shadow's area on the camera image is about the occluder's shadow size: the shadow is
  // a (40 * 600/450)^2 mm^2 square on the wall; count dark wall pixels.
  const int dark =
      cv::countNonZero((renderer.lit_mask() == 0) & (renderer.camera_view().triangle_id >= 0));
  EXPECT_GT(dark, 100);
  // Half pattern: projector columns < 128 white. A wall point that projects to column 100 is
  // bright, to column 160 is dark.
  cv::Mat half(192, 256, CV_8UC1, cv::Scalar(0));
  half(cv::Rect(0, 0, 128, 192)).setTo(255);
  const cv::Mat h = RenderLitByProjector(scene, cam, proj, half, po);
  for (double col : {100.0, 160.0}) {
    const Eigen::Vector3d ray = proj.RayDirection(Eigen::Vector2d(col, 40));
    const Eigen::Vector3d W = P + ray * (-P.z() / ray.z());
    Eigen::Vector2d px;
    ASSERT_TRUE(cam.Project(W, &px));
    if (col < 128)
      EXPECT_GT(h.at<cv::Vec3b>(std::lround(px.y()), std::lround(px.x()))[1], 120);
    else
      EXPECT_NEAR(h.at<cv::Vec3b>(std::lround(px.y()), std::lround(px.x()))[1], 20, 2.0);
  }
  EXPECT_THROW(renderer.Render(cv::Mat(10, 10, CV_8UC1)), InvalidInput);
}

void ExpectSameCamera(const PinholeCamera& a, const PinholeCamera& b, double tol = 1e-9) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  EXPECT_LT((a.K - b.K).cwiseAbs().maxCoeff(), tol);
  EXPECT_LT((a.dist - b.dist).cwiseAbs().maxCoeff(), tol);
  EXPECT_LT((a.cam_from_world.matrix() - b.cam_from_world.matrix()).cwiseAbs().maxCoeff(), tol);
}

PinholeCamera SampleCamera(double yaw, bool distorted) {
  PinholeCamera c = PinholeCamera::FromFocal(1280, 960, 1800.5);
  c.K(1, 1) = 1801.25;
  c.K(0, 2) = 641.3;
  if (distorted) c.dist << -0.05, 0.01, 0.0002, -0.0003, 0.001;
  c.cam_from_world = LookAt(Eigen::Vector3d(500 * std::sin(yaw), 30, 500 * std::cos(yaw)),
                            Eigen::Vector3d(0, 0, 50), Eigen::Vector3d::UnitY());
  return c;
}

TEST(CameraFiles, YamlRoundTrips) {
  const std::string dir = TempDir("yaml");
  const PinholeCamera a = SampleCamera(0.3, true), b = SampleCamera(-0.2, false);
  WriteCameraYaml(dir + "/cam.yml", a);
  ExpectSameCamera(ReadCameraYaml(dir + "/cam.yml"), a);

  const StereoCalibration st = MakeStereoCalibration(a, b);
  WriteStereoCalibrationYaml(dir + "/stereo.yml", st);
  const StereoCalibration st2 = ReadStereoCalibrationYaml(dir + "/stereo.yml");
  ExpectSameCamera(st2.left, a);
  ExpectSameCamera(st2.right, b);
  // R, T agree with cv conventions: x_right = R x_left + T.
  const Eigen::Vector3d X(10, -20, 60);
  const Eigen::Vector3d xl = a.cam_from_world * X, xr = b.cam_from_world * X;
  EXPECT_LT((st2.R * xl + st2.T - xr).norm(), 1e-9);

  StructuredLightCalibration sl{a, b, PinholeCamera::FromFocal(1024, 768, 1300)};
  sl.projector.cam_from_world =
      LookAt(Eigen::Vector3d(0, 0, 500), Eigen::Vector3d(0, 0, 50), Eigen::Vector3d::UnitY());
  WriteStructuredLightCalibrationYaml(dir + "/sl.yml", sl);
  const StructuredLightCalibration sl2 = ReadStructuredLightCalibrationYaml(dir + "/sl.yml");
  ExpectSameCamera(sl2.cam0, a);
  ExpectSameCamera(sl2.cam1, b);
  ExpectSameCamera(sl2.projector, sl.projector);

  std::vector<NamedCamera> ring;
  for (int i = 0; i < 10; ++i)
    ring.push_back({"cam_0" + std::to_string(i) + ".png", SampleCamera(-1 + 0.2 * i, i % 2)});
  WriteMultiviewCalibrationYaml(dir + "/mv.yml", ring);
  const auto ring2 = ReadMultiviewCalibrationYaml(dir + "/mv.yml");
  ASSERT_EQ(ring2.size(), ring.size());
  for (size_t i = 0; i < ring.size(); ++i) {
    EXPECT_EQ(ring2[i].name, ring[i].name);
    ExpectSameCamera(ring2[i].camera, ring[i].camera);
  }
}

void WriteText(const std::string& path, const std::string& text) { std::ofstream(path) << text; }

TEST(CameraFiles, YamlErrorsNameFileAndKey) {
  const std::string dir = TempDir("yaml_bad");
  WriteCameraYaml(dir + "/cam.yml", SampleCamera(0, false));
  const std::string good = [&] {
    std::ifstream in(dir + "/cam.yml");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  // Drop the K matrix: rename its key.
  std::string missing = good;
  missing.replace(missing.find("\nK:"), 3, "\nQ:");
  WriteText(dir + "/missing.yml", missing);
  try {
    ReadCameraYaml(dir + "/missing.yml");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("'K'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("missing.yml"), std::string::npos) << e.what();
  }
  // Wrong size: t as a 2x1 matrix.
  {
    cv::FileStorage fs(dir + "/wrong.yml", cv::FileStorage::WRITE);
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
    fs << "width" << 10 << "height" << 10 << "K" << K << "D" << cv::Mat::zeros(1, 5, CV_64F) << "R"
       << K << "t" << cv::Mat::zeros(2, 1, CV_64F);
  }
  try {
    ReadCameraYaml(dir + "/wrong.yml");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("'t'"), std::string::npos) << e.what();
  }
  // Non-finite K.
  {
    cv::FileStorage fs(dir + "/nan.yml", cv::FileStorage::WRITE);
    cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
    cv::Mat Kn = K.clone();
    Kn.at<double>(0, 0) = std::numeric_limits<double>::quiet_NaN();
    fs << "width" << 10 << "height" << 10 << "K" << Kn << "D" << cv::Mat::zeros(1, 5, CV_64F) << "R"
       << K << "t" << cv::Mat::zeros(3, 1, CV_64F);
  }
  EXPECT_THROW(ReadCameraYaml(dir + "/nan.yml"), InvalidInput);
  // A single-camera file is not a stereo file.
  WriteText(dir + "/stereo.yml", good);
  try {
    ReadStereoCalibrationYaml(dir + "/stereo.yml");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("image_width"), std::string::npos) << e.what();
  }
  // A distortion vector whose declared shape is not a small number of elements is refused
  // before OpenCV allocates it (a fuzzer's `cols: u` made it allocate gigabytes).
  for (const char* cols : {"u", "100000000", "0", "-5"}) {
    std::string bad = good;
    const size_t d = bad.find("\nD:");
    ASSERT_NE(d, std::string::npos);
    const size_t c = bad.find("cols: 5", d);
    ASSERT_NE(c, std::string::npos);
    bad.replace(c, 7, std::string("cols: ") + cols);
    WriteText(dir + "/dist.yml", bad);
    try {
      ReadCameraYaml(dir + "/dist.yml");
      FAIL() << "expected InvalidInput for cols: " << cols;
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("'D'"), std::string::npos) << e.what();
    }
  }
  // A NUL byte made OpenCV's FileStorage::open loop forever (found by the fuzzer): control
  // characters are refused before OpenCV parses the file, naming the line.
  {
    std::string bad = good;
    bad.insert(bad.find("\nK:") + 1, std::string("wid\0th: 3\n", 10));
    WriteText(dir + "/nul.yml", bad);
    try {
      ReadStereoCalibrationYaml(dir + "/nul.yml");
      FAIL() << "expected InvalidInput";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("control character 0"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("nul.yml:"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ReadCameraYaml(dir + "/absent.yml"), IoError);
  WriteText(dir + "/garbage.yml", "%YAML:1.0\nK: [1, 2\n  : ::\n");
  EXPECT_THROW(ReadCameraYaml(dir + "/garbage.yml"), InvalidInput);
}

TEST(CameraFiles, ColmapTextRoundTripAndErrors) {
  const std::string dir = TempDir("colmap");
  std::vector<NamedCamera> cams;
  cams.push_back({"a.png", SampleCamera(0.4, false)});
  cams.push_back({"b.png", SampleCamera(-0.4, true)});  // k3 != 0 -> FULL_OPENCV
  PinholeCamera c = SampleCamera(0.1, true);
  c.dist(4) = 0;  // -> OPENCV
  cams.push_back({"c.png", c});
  WriteColmapModelText(dir, cams);
  const auto back = ReadColmapModelText(dir);
  ASSERT_EQ(back.size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].name, cams[i].name);
    ExpectSameCamera(back[i].camera, cams[i].camera, 1e-9);
  }
  EXPECT_TRUE(fs::exists(dir + "/points3D.txt"));
  // COLMAP's principal point is ours + 0.5.
  const auto cm = ReadColmapCamerasText(dir + "/cameras.txt");
  EXPECT_EQ(cm.size(), 3u);
  {
    std::ifstream in(dir + "/cameras.txt");
    std::string all((std::istreambuf_iterator<char>(in)), {});
    EXPECT_NE(all.find("1 PINHOLE 1280 960 1800.5 1801.25 641.79999999999995 480"),
              std::string::npos)
        << all;
    EXPECT_NE(all.find("2 FULL_OPENCV"), std::string::npos);
    EXPECT_NE(all.find("3 OPENCV"), std::string::npos);
  }
  // Non-contiguous ids and hand-written files.
  WriteText(dir + "/cameras.txt", "# c\n7 SIMPLE_RADIAL 100 80 90 50 40 0.01\n");
  WriteText(dir + "/images.txt", "# i\n42 1 0 0 0 1 2 3 7 x.png\n1 2 3 4 5 6\n");
  const auto hand = ReadColmapModelText(dir);
  ASSERT_EQ(hand.size(), 1u);
  // Points lines left out entirely still read every image.
  WriteText(dir + "/images.txt", "5 1 0 0 0 1 2 3 7 a.png\n6 1 0 0 0 4 5 6 7 b.png\n");
  const auto no_points = ReadColmapImagesText(dir + "/images.txt");
  ASSERT_EQ(no_points.size(), 2u);
  EXPECT_EQ(no_points[1].image_id, 6);
  EXPECT_EQ(no_points[1].name, "b.png");
  WriteText(dir + "/images.txt", "# i\n42 1 0 0 0 1 2 3 7 x.png\n1 2 3 4 5 6\n");
  EXPECT_NEAR(hand[0].camera.K(0, 2), 49.5, 1e-12);
  EXPECT_NEAR(hand[0].camera.dist(0), 0.01, 1e-12);
  EXPECT_NEAR(hand[0].camera.center().x(), -1, 1e-12);
  // Errors.
  WriteText(dir + "/cameras.txt", "1 PINHOLE 100 80 90 90 50\n");
  EXPECT_THROW(ReadColmapCamerasText(dir + "/cameras.txt"), InvalidInput);
  WriteText(dir + "/cameras.txt", "1 FISHEYE 100 80 90 90 50 40\n");
  EXPECT_THROW(ReadColmapCamerasText(dir + "/cameras.txt"), InvalidInput);
  WriteText(dir + "/cameras.txt", "1 PINHOLE 100 80 nan 90 50 40\n");
  EXPECT_THROW(ReadColmapCamerasText(dir + "/cameras.txt"), InvalidInput);
  WriteText(dir + "/cameras.txt", "1 PINHOLE 100 80 90 90 50 40\n");
  WriteText(dir + "/images.txt", "1 1 0 0 0 1 2 3 9 x.png\n\n");
  EXPECT_THROW(ReadColmapModelText(dir), InvalidInput);  // unknown camera id
  WriteText(dir + "/images.txt", "1 1 0 0\n\n");
  try {
    ReadColmapImagesText(dir + "/images.txt");
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("images.txt:1"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace facerig
