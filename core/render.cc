#include "core/render.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "core/errors.h"

namespace facerig {
namespace {

int NumThreads(int requested) {
  if (requested > 0) return std::min(requested, 64);
  const unsigned hw = std::thread::hardware_concurrency();
  return std::max(1, std::min(8, static_cast<int>(hw == 0 ? 1 : hw)));
}

// Runs fn(row_begin, row_end) over [0, rows) split in bands, one band per thread.
void ParallelRows(int rows, int threads, const std::function<void(int, int)>& fn) {
  threads = std::max(1, std::min(threads, rows / 16 + 1));
  if (threads == 1) {
    fn(0, rows);
    return;
  }
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i) {
    const int a = static_cast<int>(static_cast<long long>(rows) * i / threads);
    const int b = static_cast<int>(static_cast<long long>(rows) * (i + 1) / threads);
    pool.emplace_back(fn, a, b);
  }
  for (std::thread& t : pool) t.join();
}

void CheckRenderMesh(const Mesh& mesh) {
  const int nv = mesh.num_vertices();
  if (mesh.V.cols() != 3 || mesh.F.cols() != 3)
    throw InvalidInput("render: mesh V and F must be #V by 3 and #F by 3; fix the mesh");
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (mesh.F(f, k) < 0 || mesh.F(f, k) >= nv)
        throw InvalidInput("render: face " + std::to_string(f) + " indexes vertex " +
                           std::to_string(mesh.F(f, k)) + " out of range [0, " +
                           std::to_string(nv) + "); fix the mesh");
  if (mesh.has_texture()) {
    const int nt = static_cast<int>(mesh.UV.rows());
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k)
        if (mesh.FUV(f, k) < 0 || mesh.FUV(f, k) >= nt)
          throw InvalidInput("render: face " + std::to_string(f) + " indexes UV " +
                             std::to_string(mesh.FUV(f, k)) + " out of range; fix the mesh");
    if (mesh.texture.type() != CV_8UC3)
      throw InvalidInput("render: mesh texture must be CV_8UC3 (BGR); convert the texture");
  }
  if (mesh.N.rows() != 0 && mesh.N.rows() != nv)
    throw InvalidInput("render: mesh N must be empty or #V by 3; fix the mesh");
}

RowMatrixX3d VertexNormals(const Mesh& mesh) {
  if (mesh.has_normals()) return mesh.N;
  RowMatrixX3d N = RowMatrixX3d::Zero(mesh.num_vertices(), 3);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);  // |n| = 2 area: area weighting
    for (int k = 0; k < 3; ++k) N.row(mesh.F(f, k)) += n.transpose();
  }
  for (int v = 0; v < N.rows(); ++v) {
    const double len = N.row(v).norm();
    if (len > 0) N.row(v) /= len;
  }
  return N;
}

// The camera whose pixel grid is `s` times finer: sample j of pixel x sits at
// x + (j - (s - 1) / 2) / s, so the centre sample of every pixel is the pixel itself.
PinholeCamera Supersampled(const PinholeCamera& cam, int s) {
  if (s == 1) return cam;
  PinholeCamera out = cam;
  out.width = cam.width * s;
  out.height = cam.height * s;
  out.K.row(0) *= s;
  out.K.row(1) *= s;
  out.K(0, 2) += (s - 1) * 0.5;
  out.K(1, 2) += (s - 1) * 0.5;
  out.K(2, 2) = 1;
  return out;
}

// Vertices projected into the (sample-grid) camera, and the faces worth rasterizing.
struct ProjectedMesh {
  std::vector<double> px, py, pz;
  struct Box {
    float ymin, ymax;
  };
  std::vector<int> faces;  // drawable faces
  std::vector<Box> boxes;  // their y extent
};

ProjectedMesh ProjectMesh(const Mesh& mesh, const PinholeCamera& cam, bool cull, double near_mm) {
  ProjectedMesh pm;
  const int W = cam.width, H = cam.height;
  const int nv = mesh.num_vertices(), nf = mesh.num_faces();
  pm.px.resize(nv);
  pm.py.resize(nv);
  pm.pz.resize(nv);
  const Eigen::Matrix3d R = cam.cam_from_world.linear();
  const Eigen::Vector3d t = cam.cam_from_world.translation();
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d pc = R * mesh.V.row(v).transpose() + t;
    pm.pz[v] = pc.z();
    if (pc.z() >= near_mm) {
      const Eigen::Vector2d p = cam.ProjectCameraPoint(pc);
      pm.px[v] = p.x();
      pm.py[v] = p.y();
    } else {
      pm.px[v] = pm.py[v] = std::numeric_limits<double>::quiet_NaN();
    }
  }
  const Eigen::Vector3d C = cam.center();
  for (int f = 0; f < nf; ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    if (!(pm.pz[a] >= near_mm && pm.pz[b] >= near_mm && pm.pz[c] >= near_mm)) continue;
    const double xa = pm.px[a], xb = pm.px[b], xc = pm.px[c];
    const double ya = pm.py[a], yb = pm.py[b], yc = pm.py[c];
    if (!std::isfinite(xa + xb + xc + ya + yb + yc)) continue;
    if (cull) {
      const Eigen::Vector3d va = mesh.V.row(a), vb = mesh.V.row(b), vc = mesh.V.row(c);
      if ((vb - va).cross(vc - va).dot(va - C) >= 0) continue;
    }
    const double xmin = std::min({xa, xb, xc}), xmax = std::max({xa, xb, xc});
    const double ymin = std::min({ya, yb, yc}), ymax = std::max({ya, yb, yc});
    if (xmax < 0 || ymax < 0 || xmin > W - 1 || ymin > H - 1) continue;
    if (std::floor(xmax) < std::ceil(xmin) || std::floor(ymax) < std::ceil(ymin))
      continue;  // covers no sample
    pm.faces.push_back(f);
    pm.boxes.push_back({static_cast<float>(ymin), static_cast<float>(ymax)});
  }
  return pm;
}

// Sample rows [row0, row1) of a width-W grid; row r of the strip is grid row row0 + r.
struct Strip {
  cv::Mat depth;  // CV_32F, +inf where empty
  cv::Mat tri;    // CV_32S, -1 where empty
  cv::Mat bary;   // CV_32FC3
};

void RasterizeStrip(const Mesh& mesh, const ProjectedMesh& pm, int W, int row0, int row1,
                    Strip* st) {
  const int n = row1 - row0;
  if (st->depth.rows < n || st->depth.cols != W) {
    st->depth.create(n, W, CV_32F);
    st->tri.create(n, W, CV_32S);
    st->bary.create(n, W, CV_32FC3);
  }
  st->depth.rowRange(0, n).setTo(std::numeric_limits<float>::infinity());
  st->tri.rowRange(0, n).setTo(-1);
  const std::vector<double>&px = pm.px, &py = pm.py, &pz = pm.pz;
  for (size_t i = 0; i < pm.faces.size(); ++i) {
    const ProjectedMesh::Box& box = pm.boxes[i];
    if (box.ymax < row0 || box.ymin > row1 - 1) continue;
    const int f = pm.faces[i];
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    const double ax = px[a], ay = py[a], bx = px[b], by = py[b], cx = px[c], cy = py[c];
    const int y0 = std::max(row0, static_cast<int>(std::ceil(box.ymin)));
    const int y1 = std::min(row1 - 1, static_cast<int>(std::floor(box.ymax)));
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({ax, bx, cx}))));
    const int x1 = std::min(W - 1, static_cast<int>(std::floor(std::max({ax, bx, cx}))));
    if (y0 > y1 || x0 > x1) continue;
    const double area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay);
    if (!(std::abs(area) > 1e-12)) continue;
    const double inv_area = 1.0 / area;
    const double iza = 1.0 / pz[a], izb = 1.0 / pz[b], izc = 1.0 / pz[c];
    const double eps = -1e-7;  // tolerance so shared edges leave no cracks
    for (int y = y0; y <= y1; ++y) {
      float* drow = st->depth.ptr<float>(y - row0);
      int* trow = st->tri.ptr<int>(y - row0);
      cv::Vec3f* brow = st->bary.ptr<cv::Vec3f>(y - row0);
      // Screen-space barycentrics are affine in x along the row.
      const double l0_start = ((bx - x0) * (cy - y) - (cx - x0) * (by - y)) * inv_area;
      const double l1_start = ((cx - x0) * (ay - y) - (ax - x0) * (cy - y)) * inv_area;
      const double dl0 = -(cy - by) * inv_area, dl1 = -(ay - cy) * inv_area;
      for (int x = x0; x <= x1; ++x) {
        const double l0 = l0_start + dl0 * (x - x0), l1 = l1_start + dl1 * (x - x0);
        const double l2 = 1.0 - l0 - l1;
        if (l0 < eps || l1 < eps || l2 < eps) continue;
        // Perspective-correct: 1/z is affine in screen space.
        const double w0 = std::max(0.0, l0) * iza, w1 = std::max(0.0, l1) * izb,
                     w2 = std::max(0.0, l2) * izc;
        const double sw = w0 + w1 + w2;
        const float z = static_cast<float>(1.0 / sw);
        if (z < drow[x]) {
          drow[x] = z;
          trow[x] = f;
          const double is = 1.0 / sw;
          brow[x] = cv::Vec3f(static_cast<float>(w0 * is), static_cast<float>(w1 * is),
                              static_cast<float>(w2 * is));
        }
      }
    }
  }
}

// Rasterizes the s-times supersampled grid of `scam` (its size is s x the output size) in
// strips of whole output rows, in parallel bands; calls fn(strip, out_row0, out_row1) where
// strip row r is sample row out_row0 * s + r.
template <typename Fn>
void ForEachStrip(const Mesh& mesh, const ProjectedMesh& pm, const PinholeCamera& scam, int s,
                  int threads, Fn fn) {
  const int out_rows = scam.height / s;
  const int strip_out = std::max(1, 48 / s);
  ParallelRows(out_rows, threads, [&](int y0, int y1) {
    Strip strip;
    for (int ya = y0; ya < y1; ya += strip_out) {
      const int yb = std::min(y1, ya + strip_out);
      RasterizeStrip(mesh, pm, scam.width, ya * s, yb * s, &strip);
      fn(strip, ya, yb);
    }
  });
}

// Copies the centre sample of every output pixel of a strip into `res` (sized already).
void CopyCentres(const Strip& st, int s, int ya, int yb, RenderResult* res) {
  const int h = (s - 1) / 2;
  for (int y = ya; y < yb; ++y) {
    const int r = (y - ya) * s + h;
    const float* d = st.depth.ptr<float>(r);
    const int* t = st.tri.ptr<int>(r);
    const cv::Vec3f* b = st.bary.ptr<cv::Vec3f>(r);
    float* od = res->depth.ptr<float>(y);
    int* ot = res->triangle_id.ptr<int>(y);
    cv::Vec3f* ob = res->barycentric.ptr<cv::Vec3f>(y);
    for (int x = 0; x < res->depth.cols; ++x) {
      const int c = x * s + h;
      ot[x] = t[c];
      od[x] = t[c] >= 0 ? d[c] : 0.0f;
      ob[x] = t[c] >= 0 ? b[c] : cv::Vec3f(0, 0, 0);
    }
  }
}

RenderResult AllocateResult(int width, int height) {
  RenderResult res;
  res.depth.create(height, width, CV_32F);
  res.triangle_id.create(height, width, CV_32S);
  res.barycentric.create(height, width, CV_32FC3);
  return res;
}

// Per-sample surface attributes.
struct Shader {
  const Mesh& mesh;
  RowMatrixX3d N;
  cv::Vec3b default_color;
  bool textured, colored;

  Shader(const Mesh& m, const cv::Vec3b& def)
      : mesh(m),
        N(VertexNormals(m)),
        default_color(def),
        textured(m.has_texture()),
        colored(m.has_colors()) {}

  Eigen::Vector3d Point(int t, const cv::Vec3f& w) const {
    return w[0] * mesh.V.row(mesh.F(t, 0)).transpose() +
           w[1] * mesh.V.row(mesh.F(t, 1)).transpose() +
           w[2] * mesh.V.row(mesh.F(t, 2)).transpose();
  }

  Eigen::Vector3d Normal(int t, const cv::Vec3f& w) const {
    Eigen::Vector3d n = w[0] * N.row(mesh.F(t, 0)).transpose() +
                        w[1] * N.row(mesh.F(t, 1)).transpose() +
                        w[2] * N.row(mesh.F(t, 2)).transpose();
    if (!(n.norm() > 1e-12)) {  // no usable vertex normals: face normal
      const Eigen::Vector3d a = mesh.V.row(mesh.F(t, 0)), b = mesh.V.row(mesh.F(t, 1)),
                            c = mesh.V.row(mesh.F(t, 2));
      n = (b - a).cross(c - a);
    }
    const double len = n.norm();
    return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
  }

  // BGR albedo in 0..255.
  cv::Vec3f Albedo(int t, const cv::Vec3f& w) const {
    if (textured) {
      double u = 0, v = 0;
      for (int k = 0; k < 3; ++k) {
        u += w[k] * mesh.UV(mesh.FUV(t, k), 0);
        v += w[k] * mesh.UV(mesh.FUV(t, k), 1);
      }
      const cv::Mat& tex = mesh.texture;
      // Texel centres at ((i + 0.5) / W, 1 - (j + 0.5) / H); clamp to the edge.
      const double fx = std::clamp(u * tex.cols - 0.5, 0.0, tex.cols - 1.0);
      const double fy = std::clamp((1.0 - v) * tex.rows - 0.5, 0.0, tex.rows - 1.0);
      const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
      const int x1 = std::min(x0 + 1, tex.cols - 1), y1 = std::min(y0 + 1, tex.rows - 1);
      const float ax = static_cast<float>(fx - x0), ay = static_cast<float>(fy - y0);
      const cv::Vec3b* r0 = tex.ptr<cv::Vec3b>(y0);
      const cv::Vec3b* r1 = tex.ptr<cv::Vec3b>(y1);
      cv::Vec3f out;
      for (int ch = 0; ch < 3; ++ch)
        out[ch] = (1 - ay) * ((1 - ax) * r0[x0][ch] + ax * r0[x1][ch]) +
                  ay * ((1 - ax) * r1[x0][ch] + ax * r1[x1][ch]);
      return out;
    }
    if (colored) {
      cv::Vec3f out(0, 0, 0);
      for (int k = 0; k < 3; ++k) {
        const int vi = mesh.F(t, k);
        // mesh.C is RGB; images are BGR.
        out[0] += w[k] * mesh.C(vi, 2);
        out[1] += w[k] * mesh.C(vi, 1);
        out[2] += w[k] * mesh.C(vi, 0);
      }
      return out;
    }
    return cv::Vec3f(default_color[0], default_color[1], default_color[2]);
  }
};

// Blur, noise and conversion of a float BGR image (0..255) at camera resolution.
std::uint64_t RowSeed(std::uint64_t seed, int row) {
  // SplitMix64 of (seed, row): each row has its own stream, independent of the threading.
  std::uint64_t z = seed * 0x9E3779B97F4A7C15ULL + static_cast<std::uint64_t>(row) + 1;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return (z ^ (z >> 31)) | 1;  // cv::RNG treats 0 specially
}

// Adds seeded Gaussian noise to one row of float BGR (0..255) and converts it to 8-bit.
void FinishRow(const cv::Vec3f* in, cv::Vec3b* out, int n, double sigma, std::uint64_t seed,
               int row) {
  if (sigma > 0) {
    cv::RNG rng(RowSeed(seed, row));
    for (int x = 0; x < n; ++x)
      for (int ch = 0; ch < 3; ++ch)
        out[x][ch] = cv::saturate_cast<uchar>(in[x][ch] + rng.gaussian(sigma));
  } else {
    for (int x = 0; x < n; ++x)
      for (int ch = 0; ch < 3; ++ch) out[x][ch] = cv::saturate_cast<uchar>(in[x][ch]);
  }
}

// Blur, noise and conversion of a float BGR image (0..255) at camera resolution.
cv::Mat FinishColor(cv::Mat color_f, const RenderOptions& o, std::uint64_t seed) {
  if (o.blur_sigma > 0) cv::GaussianBlur(color_f, color_f, cv::Size(0, 0), o.blur_sigma);
  cv::Mat out(color_f.size(), CV_8UC3);
  ParallelRows(out.rows, NumThreads(o.num_threads), [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y)
      FinishRow(color_f.ptr<cv::Vec3f>(y), out.ptr<cv::Vec3b>(y), out.cols, o.noise_sigma, seed, y);
  });
  return out;
}

void CheckCameraAndOptions(const PinholeCamera& camera, const std::string& what) {
  camera.Validate(what);
  if (static_cast<long long>(camera.width) * camera.height > 100000000LL)
    throw InvalidInput(what + ": image larger than 100 Mpixel; render a smaller image");
}

}  // namespace

bool RenderOptions::Check() const {
  return light_direction.allFinite() && ambient >= 0 && ambient <= 1 && diffuse >= 0 &&
         diffuse <= 1 && supersample >= 1 && supersample <= 7 && supersample % 2 == 1 &&
         blur_sigma >= 0 && blur_sigma <= 100 && noise_sigma >= 0 && noise_sigma <= 255 &&
         near_mm > 0 && std::isfinite(near_mm) && num_threads >= 0;
}

bool ProjectorOptions::Check() const {
  return camera.Check() && ambient >= 0 && ambient <= 1 && gain >= 0 && gain <= 10 &&
         shadow_bias_mm >= 0 && std::isfinite(shadow_bias_mm);
}

RenderResult Render(const Mesh& mesh, const PinholeCamera& camera, const RenderOptions& o) {
  if (!o.Check())
    throw InvalidInput(
        "render: invalid RenderOptions (ambient/diffuse in [0,1], supersample odd in [1,7], "
        "sigmas >= 0, near_mm > 0); fix the options");
  CheckCameraAndOptions(camera, "render camera");
  CheckRenderMesh(mesh);
  const int s = o.compute_color ? o.supersample : 1;
  const PinholeCamera cam = Supersampled(camera, s);
  const int threads = NumThreads(o.num_threads);
  const ProjectedMesh pm = ProjectMesh(mesh, cam, o.cull_back_faces, o.near_mm);
  RenderResult res = AllocateResult(camera.width, camera.height);
  cv::Mat color_f;
  if (o.compute_color) color_f.create(camera.height, camera.width, CV_32FC3);
  const Shader shader(mesh, o.default_color);
  const Eigen::Vector3d C = cam.center();
  const bool headlight = !(o.light_direction.norm() > 0);
  const Eigen::Vector3d L = headlight ? Eigen::Vector3d::Zero() : o.light_direction.normalized();
  const cv::Vec3f bg(o.background[0], o.background[1], o.background[2]);
  const float inv_n = 1.0f / static_cast<float>(s * s);
  auto shade = [&](int t, const cv::Vec3f& w) -> cv::Vec3f {
    if (t < 0) return bg;
    const cv::Vec3f albedo = shader.Albedo(t, w);
    if (!o.shade) return albedo;
    const Eigen::Vector3d X = shader.Point(t, w);
    Eigen::Vector3d n = shader.Normal(t, w);
    const Eigen::Vector3d to_cam = C - X;
    if (n.dot(to_cam) < 0) n = -n;  // two-sided: light the side the camera sees
    const Eigen::Vector3d l = headlight ? Eigen::Vector3d(to_cam.normalized()) : L;
    const double k = std::min(1.0, o.ambient + o.diffuse * std::max(0.0, n.dot(l)));
    return albedo * static_cast<float>(k);
  };
  ForEachStrip(mesh, pm, cam, s, threads, [&](const Strip& st, int ya, int yb) {
    CopyCentres(st, s, ya, yb, &res);
    if (!o.compute_color) return;
    for (int y = ya; y < yb; ++y) {
      cv::Vec3f* out = color_f.ptr<cv::Vec3f>(y);
      for (int x = 0; x < camera.width; ++x) {
        cv::Vec3f acc(0, 0, 0);
        for (int sy = 0; sy < s; ++sy) {
          const int r = (y - ya) * s + sy;
          const int* t = st.tri.ptr<int>(r);
          const cv::Vec3f* b = st.bary.ptr<cv::Vec3f>(r);
          for (int sx = 0; sx < s; ++sx) acc += shade(t[x * s + sx], b[x * s + sx]);
        }
        out[x] = acc * inv_n;
      }
    }
  });
  if (o.compute_color) res.color = FinishColor(color_f, o, o.noise_seed);
  return res;
}

bool SurfacePointAtPixel(const Mesh& mesh, const RenderResult& render, int x, int y,
                         Eigen::Vector3d* point) {
  if (render.triangle_id.empty() || x < 0 || y < 0 || x >= render.triangle_id.cols ||
      y >= render.triangle_id.rows)
    return false;
  const int t = render.triangle_id.at<int>(y, x);
  if (t < 0 || t >= mesh.num_faces()) return false;
  const cv::Vec3f w = render.barycentric.at<cv::Vec3f>(y, x);
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) p += w[k] * mesh.V.row(mesh.F(t, k)).transpose();
  if (point) *point = p;
  return true;
}

cv::Mat SurfacePoints(const Mesh& mesh, const RenderResult& render) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  cv::Mat out(render.triangle_id.size(), CV_64FC3, cv::Scalar(nan, nan, nan));
  for (int y = 0; y < out.rows; ++y)
    for (int x = 0; x < out.cols; ++x) {
      Eigen::Vector3d p;
      if (SurfacePointAtPixel(mesh, render, x, y, &p))
        out.at<cv::Vec3d>(y, x) = cv::Vec3d(p.x(), p.y(), p.z());
    }
  return out;
}

// ------------------------------------------------------------------------------ projector

ProjectorLitRenderer::ProjectorLitRenderer(const Mesh& mesh, const PinholeCamera& camera,
                                           const PinholeCamera& projector,
                                           const ProjectorOptions& options)
    : camera_(camera), projector_(projector), options_(options) {
  if (!options.Check())
    throw InvalidInput(
        "projector render: invalid ProjectorOptions (ambient in [0,1], gain in [0,10], "
        "shadow_bias_mm >= 0, valid camera options); fix the options");
  CheckCameraAndOptions(camera, "projector render camera");
  CheckCameraAndOptions(projector, "projector render projector");
  CheckRenderMesh(mesh);
  const RenderOptions& co = options.camera;
  const int s = co.supersample;
  const int threads = NumThreads(co.num_threads);
  const PinholeCamera cam = Supersampled(camera, s);

  // The projector's depth map for the shadow test (no culling: any surface occludes).
  const int PW = projector.width, PH = projector.height;
  cv::Mat pdepth(PH, PW, CV_32F);
  {
    const ProjectedMesh ppm = ProjectMesh(mesh, projector, false, co.near_mm);
    ForEachStrip(mesh, ppm, projector, 1, threads, [&](const Strip& st, int ya, int yb) {
      st.depth.rowRange(0, yb - ya).copyTo(pdepth.rowRange(ya, yb));
    });
  }

  const Shader shader(mesh, co.default_color);
  const Eigen::Vector3d C = cam.center(), P = projector.center();
  const Eigen::Matrix3d PR = projector.cam_from_world.linear();
  const Eigen::Vector3d Pt = projector.cam_from_world.translation();
  proj_xy_.create(cam.height, cam.width, CV_32FC2);
  albedo_.create(cam.height, cam.width, CV_32FC3);
  cosine_.create(cam.height, cam.width, CV_32F);
  camera_view_ = AllocateResult(camera.width, camera.height);
  const float bias = static_cast<float>(options.shadow_bias_mm);
  const cv::Vec3f bg(co.background[0], co.background[1], co.background[2]);
  const ProjectedMesh pm = ProjectMesh(mesh, cam, co.cull_back_faces, co.near_mm);
  ForEachStrip(mesh, pm, cam, s, threads, [&](const Strip& st, int ya, int yb) {
    CopyCentres(st, s, ya, yb, &camera_view_);
    for (int r = 0; r < (yb - ya) * s; ++r) {
      const int y = ya * s + r;
      const int* trow = st.tri.ptr<int>(r);
      const cv::Vec3f* brow = st.bary.ptr<cv::Vec3f>(r);
      cv::Vec2f* pxy = proj_xy_.ptr<cv::Vec2f>(y);
      cv::Vec3f* alb = albedo_.ptr<cv::Vec3f>(y);
      float* cosr = cosine_.ptr<float>(y);
      for (int x = 0; x < cam.width; ++x) {
        const int t = trow[x];
        pxy[x] = cv::Vec2f(-1000.f, -1000.f);  // outside: remap gives 0
        cosr[x] = 0.f;
        if (t < 0) {
          alb[x] = bg;
          cosr[x] = -1.f;  // empty
          continue;
        }
        alb[x] = shader.Albedo(t, brow[x]);
        const Eigen::Vector3d X = shader.Point(t, brow[x]);
        Eigen::Vector3d n = shader.Normal(t, brow[x]);
        if (n.dot(C - X) < 0) n = -n;
        const Eigen::Vector3d pc = PR * X + Pt;
        if (!(pc.z() > co.near_mm)) continue;
        const Eigen::Vector2d uv = projector.ProjectCameraPoint(pc);
        if (!(uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() <= PW - 0.5 && uv.y() <= PH - 0.5))
          continue;
        // Shadow test against the 2x2 nearest projector depth samples.
        const int ux = static_cast<int>(std::floor(uv.x()));
        const int uy = static_cast<int>(std::floor(uv.y()));
        float dmax = -1.f;
        for (int dy = 0; dy <= 1; ++dy)
          for (int dx = 0; dx <= 1; ++dx) {
            const float d =
                pdepth.at<float>(std::clamp(uy + dy, 0, PH - 1), std::clamp(ux + dx, 0, PW - 1));
            if (std::isfinite(d)) dmax = std::max(dmax, d);
          }
        if (dmax < 0 || static_cast<float>(pc.z()) > dmax + bias) continue;
        const double c = n.dot((P - X).normalized());
        if (!(c > 0)) continue;
        cosr[x] = static_cast<float>(c);
        pxy[x] = cv::Vec2f(static_cast<float>(uv.x()), static_cast<float>(uv.y()));
      }
    }
  });
  lit_mask_.create(camera.height, camera.width, CV_8U);
  const int h = (s - 1) / 2;
  for (int y = 0; y < camera.height; ++y)
    for (int x = 0; x < camera.width; ++x)
      lit_mask_.at<uchar>(y, x) = cosine_.at<float>(y * s + h, x * s + h) > 0 ? 255 : 0;
}

cv::Mat ProjectorLitRenderer::Render(const cv::Mat& pattern, std::uint64_t frame) const {
  if (pattern.empty() || pattern.cols != projector_.width || pattern.rows != projector_.height ||
      (pattern.type() != CV_8UC1 && pattern.type() != CV_8UC3))
    throw InvalidInput("projector pattern must be CV_8UC1 or CV_8UC3 of " +
                       std::to_string(projector_.width) + "x" + std::to_string(projector_.height) +
                       " pixels; resize the pattern");
  const RenderOptions& co = options_.camera;
  const int s = co.supersample;
  const bool grey = pattern.channels() == 1;
  // Without blur, rows go straight to 8 bits (no full-size float image per frame).
  const bool direct = !(co.blur_sigma > 0);
  cv::Mat color_f, color8;
  if (direct)
    color8.create(camera_.height, camera_.width, CV_8UC3);
  else
    color_f.create(camera_.height, camera_.width, CV_32FC3);
  const std::uint64_t seed = co.noise_seed + frame;
  const float ambient = static_cast<float>(options_.ambient);
  const float gain = static_cast<float>(options_.gain / 255.0);
  const float inv_n = 1.0f / static_cast<float>(s * s);
  const int strip_out = std::max(1, 48 / s);
  ParallelRows(camera_.height, NumThreads(co.num_threads), [&](int y0, int y1) {
    cv::Mat sampled;
    std::vector<cv::Vec3f> row_buffer(camera_.width);
    for (int ya = y0; ya < y1; ya += strip_out) {
      const int yb = std::min(y1, ya + strip_out);
      // Bilinear pattern lookup at every sample's projector coordinates.
      cv::remap(pattern, sampled, proj_xy_.rowRange(ya * s, yb * s), cv::noArray(),
                cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(0, 0, 0));
      for (int y = ya; y < yb; ++y) {
        cv::Vec3f* out = direct ? row_buffer.data() : color_f.ptr<cv::Vec3f>(y);
        for (int x = 0; x < camera_.width; ++x) {
          cv::Vec3f acc(0, 0, 0);
          for (int sy = 0; sy < s; ++sy) {
            const int r = y * s + sy;
            const cv::Vec3f* a = albedo_.ptr<cv::Vec3f>(r);
            const float* c = cosine_.ptr<float>(r);
            const uchar* p = sampled.ptr<uchar>(r - ya * s);
            for (int sx = x * s; sx < x * s + s; ++sx) {
              if (c[sx] < 0) {  // empty: background
                acc += a[sx];
                continue;
              }
              const float k = gain * c[sx];
              if (grey) {
                acc += a[sx] * (ambient + k * p[sx]);
              } else {
                for (int ch = 0; ch < 3; ++ch)
                  acc[ch] += a[sx][ch] * (ambient + k * p[3 * sx + ch]);
              }
            }
          }
          out[x] = acc * inv_n;
        }
        if (direct)
          FinishRow(out, color8.ptr<cv::Vec3b>(y), camera_.width, co.noise_sigma, seed, y);
      }
    }
  });
  if (direct) return color8;
  return FinishColor(color_f, co, co.noise_seed + frame);
}

cv::Mat RenderLitByProjector(const Mesh& mesh, const PinholeCamera& camera,
                             const PinholeCamera& projector, const cv::Mat& pattern,
                             const ProjectorOptions& options) {
  return ProjectorLitRenderer(mesh, camera, projector, options).Render(pattern);
}

}  // namespace facerig
