#include "cli/track_outputs.h"

#include "capture/cluster_vertices.h"
#include "cli/cli_common.h"
#include "core/errors.h"
#include "core/parallel_for.h"
#include "core/preview.h"
#include "rig/evaluate.h"

namespace facerig {

Mesh LoadCheckedTakeFrame(const TakeFrame& frame, double mm_per_unit) {
  Mesh m;
  try {
    m = LoadTakeFrame(frame, mm_per_unit);
  } catch (const Error& e) {
    throw InvalidInput("frame '" + frame.name + "' could not be read (" + e.what() + ")");
  }
  CheckFaceSize(m, 1.0, frame.path);
  return m;
}

FeatureMotion TrackedMotion(const Rig& rig, const TrackResult& r) {
  FeatureMotion m;
  m.ids = rig.feature_ids;
  for (const auto& f : r.frames) {
    m.frame_names.push_back(f.name);
    m.frames.push_back(f.positions);
    m.head_poses.push_back({f.pose.rotation, f.pose.translation});
    m.fits.push_back({f.median_mm, f.p95_mm, f.coverage, f.start, f.flags});
  }
  return m;
}

Mesh PosedRigMesh(const Rig& rig, const RowMatrixX3d& V, const HeadPose* pose) {
  Mesh m = rig.rest;
  m.N.resize(0, 3);
  m.V = V;
  if (pose)
    for (Eigen::Index v = 0; v < V.rows(); ++v)
      m.V.row(v) = pose->Apply(V.row(v).transpose()).transpose();
  return m;
}

// Scan and tracked surface (residual to the scan as a heatmap, 0-2 mm) for a few frames.
cv::Mat TrackPreview(const Rig& rig, const std::vector<TakeFrame>& frames, double mm_per_unit,
                     const TrackResult& r) {
  std::vector<cv::Mat> images;
  std::vector<std::string> captions;
  const RigEvaluator eval(rig);
  const size_t n = r.frames.size();
  for (size_t i : {size_t{0}, n / 2, n - 1}) {
    if (!images.empty() && captions.back().find(r.frames[i].name) != std::string::npos) continue;
    const Mesh scan = LoadTakeFrame(frames[i], mm_per_unit);
    Mesh tracked = PosedRigMesh(rig, eval.Apply(r.frames[i].displacements), &r.frames[i].pose);
    const FrameSurface surface(scan);
    Eigen::VectorXd err(tracked.num_vertices());
    for (int v = 0; v < tracked.num_vertices(); ++v)
      err(v) = surface.locator.Closest(tracked.V.row(v).transpose(), 1e9).distance;
    tracked.C = HeatmapColors(err, 2.0);
    tracked.texture = cv::Mat();
    PreviewOptions po;
    po.view_direction = r.frames[i].pose.rotation * Eigen::Vector3d::UnitZ();
    po.up = r.frames[i].pose.rotation * Eigen::Vector3d::UnitY();
    images.push_back(RenderPreview(scan, po));
    captions.push_back("scan " + r.frames[i].name);
    images.push_back(RenderPreview(tracked, po));
    captions.push_back("tracked " + r.frames[i].name + " (0-2 mm)");
  }
  return SideBySide(images, captions);
}

nlohmann::json TrackReport(const TrackResult& r, const std::string& take, const std::string& kind) {
  nlohmann::json frames = nlohmann::json::array();
  for (const auto& f : r.frames)
    frames.push_back({{"name", f.name},
                      {"residual_median_mm", f.median_mm},
                      {"residual_p95_mm", f.p95_mm},
                      {"coverage", f.coverage},
                      {"start", f.start},
                      {"flags", f.flags}});
  const double n = std::max<size_t>(1, r.frames.size());
  return {{"format", "facerig.track_report"},
          {"version", 1},
          {"take", take},
          {"frame_kind", kind},
          {"frames", frames},
          {"flagged", r.flagged},
          {"seconds_per_frame",
           {{"load", r.seconds.load / n},
            {"surface", r.seconds.surface / n},
            {"landmarks", r.seconds.landmarks / n},
            {"fit", r.seconds.fit / n},
            {"dense", r.seconds.dense / n}}}};
}

GltfExportStats ExportTakeScans(const std::string& path, std::vector<Mesh> scans,
                                const std::vector<std::string>& names, const HeadPose& first_pose,
                                double fps, double cell_mm) {
  ClusterVerticesOptions c;
  c.cell_mm = cell_mm;
  ParallelFor(static_cast<int>(scans.size()), [&](int begin, int end) {
    for (int i = begin; i < end; ++i) {
      Mesh m = ClusterVertices(scans[i], c).mesh;
      for (Eigen::Index v = 0; v < m.V.rows(); ++v)
        m.V.row(v) = first_pose.Inverse(m.V.row(v).transpose()).transpose();
      scans[i] = std::move(m);
    }
  }, 1);
  GltfExportOptions o;
  o.name = "take";
  o.fps = fps;
  return ExportFrameMeshesGltf(path, scans, names, o);
}

}  // namespace facerig
