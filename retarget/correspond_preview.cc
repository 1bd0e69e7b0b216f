#include "retarget/correspond_preview.h"

#include "core/errors.h"
#include "core/preview.h"
#include "rig/evaluate.h"

namespace facerig {

namespace {

// One mesh of `a` (colour ca) and `b` (colour cb) for a single rendering.
Mesh Combined(const Mesh& a, const cv::Vec3b& ca, const Mesh& b, const cv::Vec3b& cb) {
  Mesh m;
  m.V.resize(a.num_vertices() + b.num_vertices(), 3);
  m.V << a.V, b.V;
  m.F.resize(a.num_faces() + b.num_faces(), 3);
  m.F << a.F, (b.F.array() + a.num_vertices()).matrix();
  m.C.resize(m.V.rows(), 3);
  for (int v = 0; v < m.V.rows(); ++v) {
    const cv::Vec3b c = v < a.num_vertices() ? ca : cb;
    m.C.row(v) << c[0], c[1], c[2];
  }
  return m;
}

}  // namespace

cv::Mat CorrespondPreview(const Mesh& actor, const Mesh& target, const Correspondence& c,
                          double max_mm) {
  if (c.registration.V.rows() != actor.num_vertices())
    throw InvalidInput("correspond preview needs the dense registration, CorrespondPreview");
  Mesh registered = actor;
  registered.V = c.registration.V;
  registered.C.resize(0, 3);
  registered.UV.resize(0, 2);
  registered.FUV.resize(0, 3);
  registered.texture = cv::Mat();
  registered.N.resize(0, 3);
  Mesh plain = target;
  plain.C.resize(0, 3);
  plain.N.resize(0, 3);
  PreviewOptions po;
  po.view_direction = c.similarity.rotation * Eigen::Vector3d::UnitZ();
  po.up = c.similarity.rotation * Eigen::Vector3d::UnitY();
  const PinholeCamera cam = FramingCamera(plain, po);
  PreviewOptions grey = po;
  grey.grey = true;
  // The target is drawn pushed back a little, so the actor shows wherever it lies on the
  // target and grey only where the target has surface the actor does not reach.
  Mesh behind = plain;
  const auto [lo, hi] = BoundingBox(plain);
  behind.V.rowwise() -= (0.004 * (hi - lo).norm() * po.view_direction.normalized()).transpose();
  const Mesh over =
      Combined(registered, cv::Vec3b(120, 190, 240), behind, cv::Vec3b(150, 150, 150));
  Mesh heat = registered;
  Eigen::VectorXd res = c.registration.residual;
  for (int v = 0; v < res.size(); ++v)
    if (!std::isfinite(res[v])) res[v] = 0;
  heat.C = HeatmapColors(res, max_mm, c.registration.valid);
  return SideBySide({RenderPreview(plain, grey, &cam), RenderPreview(over, po, &cam),
                     RenderPreview(heat, po, &cam)},
                    {"target", "registered actor (blue) over target (grey)",
                     "residual 0.." + std::to_string(max_mm).substr(0, 3) + " mm"});
}

}  // namespace facerig
