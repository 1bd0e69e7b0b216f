#include "track/track_score.h"

#include <algorithm>

#include "core/errors.h"

namespace facerig {
namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / v.size();
}

}  // namespace

TrackScore ScoreTrackedTake(const Rig& rig, const std::vector<RowMatrixX3d>& tracked,
                            const std::vector<HeadPose>& tracked_poses,
                            const std::vector<RowMatrixX3d>& truth,
                            const std::vector<HeadPose>& truth_poses,
                            const std::vector<bool>& mask, const TrackScoreOptions& options) {
  if (!options.Check()) throw InvalidInput("track score options out of range, ScoreTrackedTake");
  const size_t n = tracked.size();
  if (n == 0 || tracked_poses.size() != n || truth.size() != n || truth_poses.size() != n)
    throw InvalidInput("tracked and true frames differ in count, ScoreTrackedTake");
  const int nf = rig.num_features(), nv = rig.num_vertices();
  const RowMatrixX3d rest = rig.FeatureRestPositions();
  const Eigen::Vector3d centre = rig.rest.V.colwise().mean().transpose();
  const RigEvaluator eval(rig);
  TrackScore s;
  s.frames = static_cast<int>(n);
  std::vector<double> moving, at_rest, angles, shifts, per_frame(n, 0.0);
  std::vector<Eigen::VectorXd> err_tracked, err_exact;
  double all = 0;
  for (size_t k = 0; k < n; ++k) {
    if (tracked[k].rows() != nf || truth[k].rows() != nv)
      throw InvalidInput("frame " + std::to_string(k) + " has the wrong shape, ScoreTrackedTake");
    RowMatrixX3d exact(nf, 3);
    int count = 0;
    for (int i = 0; i < nf; ++i) {
      exact.row(i) = truth[k].row(rig.feature_vertices[i]);
      const double d = (tracked[k].row(i) - exact.row(i)).norm();
      all += d;
      if ((exact.row(i) - rest.row(i)).norm() <= options.moving_mm) continue;
      moving.push_back(d);
      at_rest.push_back((exact.row(i) - rest.row(i)).norm());
      per_frame[k] += d;
      ++count;
    }
    per_frame[k] = count ? per_frame[k] / count : 0.0;
    angles.push_back(tracked_poses[k].AngleTo(truth_poses[k]));
    shifts.push_back(tracked_poses[k].DistanceAt(truth_poses[k], centre));
    err_tracked.push_back(VertexErrors(eval.Apply(tracked[k] - rest), truth[k]));
    err_exact.push_back(VertexErrors(eval.Apply(exact - rest), truth[k]));
  }
  s.moving = static_cast<int>(moving.size());
  s.moving_mean_mm = Mean(moving);
  s.moving_p95_mm = Quantile(moving, 0.95);
  s.moving_max_mm = moving.empty() ? 0.0 : *std::max_element(moving.begin(), moving.end());
  s.rest_mean_mm = Mean(at_rest);
  s.rest_p95_mm = Quantile(at_rest, 0.95);
  s.all_mean_mm = all / (static_cast<double>(n) * std::max(1, nf));
  s.pose_max_deg = *std::max_element(angles.begin(), angles.end());
  s.pose_mean_deg = Mean(angles);
  s.pose_max_mm = *std::max_element(shifts.begin(), shifts.end());
  s.pose_mean_mm = Mean(shifts);
  const size_t q = std::max<size_t>(1, n / 4);
  for (size_t k = 0; k < q; ++k) s.first_quarter_mm += per_frame[k] / q;
  for (size_t k = n - q; k < n; ++k) s.last_quarter_mm += per_frame[k] / q;
  s.surface_tracked = PoolErrors(err_tracked, mask);
  s.surface_exact = PoolErrors(err_exact, mask);
  return s;
}

}  // namespace facerig
