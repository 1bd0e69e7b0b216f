// One frame of tracking (see track/track_frame.h).
#include "track/track_frame.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/errors.h"
#include "core/parallel_for.h"
#include "core/topology.h"

namespace facerig {

bool TrackFrameOptions::Check() const {
  return iterations >= 1 && iterations <= 1000 && pose_rounds >= 0 && pose_rounds <= iterations &&
         max_distance_mm > 0 && std::isfinite(max_distance_mm) && max_normal_angle_deg > 0 &&
         max_normal_angle_deg <= 180 && unstable_pose_weight >= 0 && unstable_pose_weight <= 1 &&
         robust_mm > 0 && std::isfinite(robust_mm) && landmark_weight >= 0 &&
         std::isfinite(landmark_weight) && temporal_weight >= 0 && std::isfinite(temporal_weight) &&
         pose.Check();
}

namespace {

std::vector<double> Scaled(std::vector<double> v, double s) {
  for (double& x : v) x *= s;
  return v;
}

}  // namespace

TrackModel::TrackModel(const Rig& r, std::vector<double> s, const Eigen::Vector3d& c,
                       const FeatureSolveOptions& solve, double anchor_weight)
    : rig(r), eval(r), solver(r, solve, Scaled(s, anchor_weight)), stable(std::move(s)), centre(c) {
  if (static_cast<int>(stable.size()) != rig.num_vertices())
    throw InvalidInput("stable-region weights do not match the rig's vertices, TrackModel");
}

FrameSurface::FrameSurface(const Mesh& m)
    : mesh(m), locator(m), face_normals(ComputeFaceNormals(m)), border_face(m.num_faces(), false) {
  std::vector<bool> border_vertex(m.num_vertices(), false);
  for (const auto& loop : BoundaryLoops(m)) {
    double perimeter = 0;
    for (size_t i = 0; i < loop.size(); ++i)
      perimeter += (m.V.row(loop[i]) - m.V.row(loop[(i + 1) % loop.size()])).norm();
    if (perimeter < kMinBorderLoopMm) continue;  // a pinhole of the capture, not missing surface
    for (int v : loop) border_vertex[v] = true;
  }
  for (int f = 0; f < m.num_faces(); ++f)
    for (int c = 0; c < 3; ++c)
      if (border_vertex[m.F(f, c)]) border_face[f] = true;
}

namespace {

// Per rig vertex: the accepted closest frame point (take frame), its normal, and the distance.
struct Matches {
  RowMatrixX3d point, normal;
  Eigen::VectorXd distance;
  std::vector<bool> ok;
  std::vector<int> face;
};

void FindMatches(const FrameSurface& frame, const Mesh& posed, const TrackFrameOptions& o,
                 Matches* m) {
  const int nv = posed.num_vertices();
  const RowMatrixX3d normals = ComputeVertexNormals(posed);
  const double cos_max = std::cos(o.max_normal_angle_deg * M_PI / 180.0);
  m->point.resize(nv, 3);
  m->normal.resize(nv, 3);
  m->distance.setConstant(nv, std::numeric_limits<double>::infinity());
  m->ok.assign(nv, false);
  if (m->face.size() != static_cast<size_t>(nv)) m->face.assign(nv, -1);
  std::vector<char> ok(nv, 0);  // vector<bool> is not safe to write from several threads
  ParallelFor(nv, [&](int begin, int end) {
    for (int v = begin; v < end; ++v) {
      const Eigen::Vector3d y = posed.V.row(v).transpose();
      const SurfaceLocator::Hit hit = frame.locator.Closest(y, o.max_distance_mm, m->face[v]);
      m->face[v] = hit.face;
      if (hit.face < 0) continue;
      const Eigen::Vector3d n = frame.face_normals.row(hit.face).transpose();
      if (o.reject_border && frame.border_face[hit.face]) continue;
      if (n.dot(normals.row(v).transpose()) < cos_max) continue;
      m->point.row(v) = hit.point.transpose();
      m->normal.row(v) = n.transpose();
      m->distance(v) = hit.distance;
      ok[v] = 1;
    }
  });
  for (int v = 0; v < nv; ++v) m->ok[v] = ok[v] != 0;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

}  // namespace

FrameFit TrackFrame(const TrackModel& model, const FrameSurface& frame, const HeadPose& pose_in,
                    const RowMatrixX3d& displacements, const RowMatrixX3d* previous,
                    const std::vector<FrameLandmark>& landmarks, const TrackFrameOptions& o) {
  if (!o.Check()) throw InvalidInput("tracking options out of range, TrackFrameOptions");
  const Rig& rig = model.rig;
  const int nv = rig.num_vertices();
  if (displacements.rows() != rig.num_features())
    throw InvalidInput("tracking start has " + std::to_string(displacements.rows()) +
                       " features, the rig " + std::to_string(rig.num_features()) + ", TrackFrame");
  FrameFit fit;
  fit.pose = pose_in;
  fit.displacements = displacements;
  Mesh posed = rig.rest;
  posed.N.resize(0, 3);
  Matches m;
  VertexTargets targets;
  targets.point.resize(nv, 3);
  targets.normal.resize(nv, 3);
  targets.weight.setZero(nv);
  for (int it = 0; it <= o.iterations; ++it) {
    const RowMatrixX3d X = model.eval.Apply(fit.displacements);
    for (int v = 0; v < nv; ++v) posed.V.row(v) = fit.pose.Apply(X.row(v).transpose()).transpose();
    FindMatches(frame, posed, o, &m);
    if (it == o.iterations) break;  // the last round only measures
    // Rigid step on the stable region (the rest pulls a little).
    std::vector<PlanePair> pairs;
    pairs.reserve(nv);
    for (int v = 0; v < nv; ++v)
      if (m.ok[v]) {
        const double w = model.stable[v] + (1.0 - model.stable[v]) * o.unstable_pose_weight;
        pairs.push_back({posed.V.row(v).transpose(), m.point.row(v).transpose(),
                         m.normal.row(v).transpose(), w});
      }
    fit.pose = Compose(PoseStep(pairs, o.pose), fit.pose);
    if (it < o.pose_rounds) continue;
    // Feature step: the matches mapped into the rig's frame.
    const Eigen::Matrix3d Rt = fit.pose.rotation.transpose();
    for (int v = 0; v < nv; ++v) {
      if (!m.ok[v]) {
        targets.weight(v) = 0.0;
        continue;
      }
      const Eigen::Vector3d q = fit.pose.Inverse(m.point.row(v).transpose());
      const Eigen::Vector3d n = Rt * m.normal.row(v).transpose();
      targets.point.row(v) = q.transpose();
      targets.normal.row(v) = n.transpose();
      const double r = std::abs(n.dot(q - X.row(v).transpose()));
      targets.weight(v) = r > o.robust_mm ? o.robust_mm / r : 1.0;
    }
    targets.pulls.clear();
    for (const auto& l : landmarks)
      targets.pulls.push_back({l.vertex, fit.pose.Inverse(l.point), o.landmark_weight});
    fit.displacements = model.solver.Solve(targets, previous, o.temporal_weight);
  }
  fit.residual = m.distance;
  std::vector<double> accepted;
  int region = 0, covered = 0;
  const bool segmented = std::any_of(rig.vertex_segment.begin(), rig.vertex_segment.end(),
                                     [](int s) { return s >= 0; }) &&
                         static_cast<int>(rig.vertex_segment.size()) == nv;
  for (int v = 0; v < nv; ++v) {
    if (m.ok[v]) accepted.push_back(m.distance(v));
    if (segmented && rig.vertex_segment[v] < 0) continue;
    ++region;
    covered += m.ok[v] ? 1 : 0;
  }
  fit.coverage = region > 0 ? static_cast<double>(covered) / region : 0.0;
  fit.median_mm = Quantile(accepted, 0.5);
  fit.p95_mm = Quantile(accepted, 0.95);
  return fit;
}

}  // namespace facerig
