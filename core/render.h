// A software z-buffer rasterizer of facerig::Mesh through a PinholeCamera, and a projector
// model (a camera in reverse that lights the surface with an image pattern, with shadows).
//
// How it works: every vertex is projected with the camera's distortion; triangles are then
// rasterized with straight edges in the (distorted) pixel space, so distortion is exact at the
// vertices and approximate inside a triangle (negligible for triangles of a few pixels, which
// is what scans and the synthetic faces give). Pixels are sampled at their centres (integer
// coordinates, OpenCV convention). Depth and attributes use perspective-correct interpolation
// (exact for a planar triangle without distortion). Triangles with a vertex closer than
// `near_mm` to the camera plane are skipped (no near-plane clipping).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>

#include "core/camera.h"
#include "core/mesh.h"

namespace facerig {

struct RenderOptions {
  /// Direction *toward* the light in world coordinates (need not be unit). Zero: a headlight
  /// (light at the camera centre, per pixel direction to the camera).
  Eigen::Vector3d light_direction = Eigen::Vector3d::Zero();
  /// Lambert shading: colour = albedo * min(1, ambient + diffuse * max(0, n.l)). 0..1 each.
  double ambient = 0.25;
  double diffuse = 0.75;
  /// False: colour = albedo (no shading).
  bool shade = true;
  /// Skip triangles whose front (counter-clockwise) side faces away from the camera.
  bool cull_back_faces = false;
  /// Colour (BGR) of pixels that see no surface.
  cv::Vec3b background = cv::Vec3b(0, 0, 0);
  /// Albedo (BGR) when the mesh has neither texture nor vertex colours.
  cv::Vec3b default_color = cv::Vec3b(180, 180, 180);
  /// Compute the colour image (false: only depth, triangle id and barycentrics).
  bool compute_color = true;
  /// Odd supersampling factor (1, 3, 5) for the colour image only: colour is the mean of
  /// supersample^2 samples per pixel (anti-aliasing); depth, triangle id and barycentrics are
  /// the centre sample, i.e. exactly the non-supersampled values.
  int supersample = 1;
  /// Gaussian blur of the colour image (sigma in pixels, 0 = none), applied before noise.
  double blur_sigma = 0.0;
  /// Additive Gaussian sensor noise on the colour image (sigma in 8-bit levels, 0 = none).
  double noise_sigma = 0.0;
  std::uint64_t noise_seed = 1;
  /// Triangles with a vertex at camera z < near_mm are not drawn.
  double near_mm = 1.0;
  /// Worker threads over image rows (0 = std::thread::hardware_concurrency(), capped at 8).
  int num_threads = 0;

  bool Check() const;
};

struct RenderResult {
  /// height x width CV_8UC3, BGR. Empty if !compute_color.
  cv::Mat color;
  /// height x width CV_32F camera-frame z (mm) of the visible surface; 0 where empty.
  cv::Mat depth;
  /// height x width CV_32S index into mesh.F of the visible triangle; -1 where empty.
  cv::Mat triangle_id;
  /// height x width CV_32FC3 perspective-correct barycentric weights (w0, w1, w2) of the
  /// triangle's corners F(t, 0..2) (they sum to 1); 0 where empty.
  cv::Mat barycentric;
};

/// Renders `mesh` (validated; may be empty of faces) through `camera`. Albedo comes from the
/// texture (bilinear, sampled at the interpolated corner UVs) when mesh.has_texture(), else from
/// the interpolated vertex colours (mesh.C is RGB), else options.default_color. Normals are
/// mesh.N if present, else area-weighted vertex normals, and are flipped toward the viewer
/// (two-sided lighting). Throws InvalidInput on a bad mesh, camera or options.
RenderResult Render(const Mesh& mesh, const PinholeCamera& camera,
                    const RenderOptions& options = RenderOptions());

/// World point on the surface seen at pixel (x, y) from the triangle id and barycentrics of a
/// render of `mesh`. Returns false where the pixel is empty or outside the image.
bool SurfacePointAtPixel(const Mesh& mesh, const RenderResult& render, int x, int y,
                         Eigen::Vector3d* point);

/// The surface point of every pixel at once: height x width CV_64FC3 world coordinates (mm),
/// NaN where empty.
cv::Mat SurfacePoints(const Mesh& mesh, const RenderResult& render);

struct ProjectorOptions {
  /// Camera-side rendering (supersample, noise, blur, background, default_color, threads).
  /// Its light_direction/ambient/diffuse/shade are not used; see below.
  RenderOptions camera;
  /// Ambient light (0..1 of albedo) present in every frame, also where the projector is
  /// shadowed; the black frame shows exactly this.
  double ambient = 0.1;
  /// Projector brightness: a surface facing the projector under a 255 pattern pixel receives
  /// `gain` * albedo (plus ambient); scaled by cos(angle to the projector).
  double gain = 0.85;
  /// Shadow test bias (mm): a point is lit if its projector depth is within `shadow_bias_mm`
  /// of the projector's depth map (max over the 2x2 nearest pixels).
  double shadow_bias_mm = 1.0;

  bool Check() const;
};

/// What `camera` sees when `mesh` is lit by `projector` showing `pattern` (projector.width x
/// projector.height, CV_8UC1 or CV_8UC3), plus ambient light. The geometry (visibility from
/// both devices, projector coordinates of every camera sample) is computed once in the
/// constructor and reused by every Render(pattern) call, so a pattern sequence is cheap.
class ProjectorLitRenderer {
 public:
  ProjectorLitRenderer(const Mesh& mesh, const PinholeCamera& camera,
                       const PinholeCamera& projector,
                       const ProjectorOptions& options = ProjectorOptions());
  /// CV_8UC3 BGR image of camera.height x camera.width. Noise uses options.camera.noise_seed
  /// + `frame` so every frame of a sequence gets its own noise.
  cv::Mat Render(const cv::Mat& pattern, std::uint64_t frame = 0) const;
  /// The camera's own geometric render (depth, triangle id, barycentrics; no colour).
  const RenderResult& camera_view() const { return camera_view_; }
  /// Camera-resolution mask (CV_8U, 255 = the visible surface is lit by the projector at the
  /// pixel centre).
  const cv::Mat& lit_mask() const { return lit_mask_; }

 private:
  PinholeCamera camera_, projector_;
  ProjectorOptions options_;
  RenderResult camera_view_;
  cv::Mat lit_mask_;
  // Per sample (camera grid scaled by options.camera.supersample): projector pixel
  // coordinates (CV_32FC2, far outside where unlit), albedo (CV_32FC3, 0..255 BGR; the
  // background colour where empty), cos factor (CV_32F, 0 where unlit or shadowed, -1 where
  // empty).
  cv::Mat proj_xy_, albedo_, cosine_;
};

/// One-shot convenience wrapper of ProjectorLitRenderer.
cv::Mat RenderLitByProjector(const Mesh& mesh, const PinholeCamera& camera,
                             const PinholeCamera& projector, const cv::Mat& pattern,
                             const ProjectorOptions& options = ProjectorOptions());

}  // namespace facerig
