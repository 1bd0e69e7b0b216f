// The tracker (track/) on real motion: ICT-FaceKit expressions over time, the head moving,
// each frame re-meshed (tests/track/ict_take.h), tracked with the ICT neutral's rig. Skipped
// when the data is absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/errors.h"
#include "tests/track/ict_take.h"
#include "track/feature_solve.h"
#include "track/head_pose.h"
#include "track/track_take.h"

namespace facerig {
namespace {

using testing::IctTake;
using testing::LoadIctTake;

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5))];
}

TEST(HeadPose, PointsAndSteps) {
  RowMatrixX3d a(5, 3);
  a << 0, 0, 0, 50, 0, 0, 0, 60, 0, 0, 0, 30, 20, 30, 40;
  HeadPose truth;
  truth.rotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  truth.translation = Eigen::Vector3d(5, -7, 11);
  RowMatrixX3d b(5, 3);
  for (int i = 0; i < 5; ++i) b.row(i) = truth.Apply(a.row(i).transpose()).transpose();
  const HeadPose p = PoseFromPoints(a, b);
  EXPECT_LT(p.AngleTo(truth), 1e-9);
  EXPECT_LT(p.DistanceAt(truth, Eigen::Vector3d::Zero()), 1e-9);
  EXPECT_THROW(PoseFromPoints(a.topRows(2), b.topRows(2)), InvalidInput);
  RowMatrixX3d line(3, 3);
  line << 0, 0, 0, 1, 0, 0, 2, 0, 0;
  EXPECT_THROW(PoseFromPoints(line, line), InvalidInput);
  // A point-to-plane step on a box's faces undoes a small offset.
  std::vector<PlanePair> pairs;
  const Eigen::Vector3d off(0.3, -0.2, 0.1);
  for (int axis = 0; axis < 3; ++axis)
    for (int s = -1; s <= 1; s += 2)
      for (int k = 0; k < 4; ++k) {
        Eigen::Vector3d n = Eigen::Vector3d::Zero();
        n(axis) = s;
        Eigen::Vector3d q = 20.0 * n;
        q((axis + 1) % 3) += (k % 2 ? 5 : -5);
        q((axis + 2) % 3) += (k / 2 ? 5 : -5);
        pairs.push_back({q + off, q, n, 1.0});
      }
  const HeadPose d = PoseStep(pairs);
  EXPECT_LT((d.Apply(pairs[0].model) - pairs[0].target).norm(), 1e-6);
}

// The tracker's velocity start, pose * before^-1 * pose, repeated over a long take: the
// composed rotation stays a rotation (an unprojected product drifts off SO(3) geometrically).
TEST(HeadPose, ComposeStaysARotationOverALongTake) {
  HeadPose before, pose;
  pose.rotation = Eigen::AngleAxisd(0.01, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  pose.rotation(0, 1) += 1e-12;  // the rounding a long chain of products leaves
  pose.translation = Eigen::Vector3d(0.5, -0.2, 0.1);
  for (int frame = 0; frame < 500; ++frame) {
    HeadPose inverse;
    inverse.rotation = before.rotation.transpose();
    inverse.translation = -(inverse.rotation * before.translation);
    const HeadPose next = Compose(Compose(pose, inverse), pose);
    before = pose;
    pose = next;
  }
  const Eigen::Matrix3d R = pose.rotation;
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-9);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-9);
  EXPECT_NEAR(Eigen::AngleAxisd(R).angle(), 2 * M_PI - 501 * 0.01, 1e-6);  // angle() is in [0, pi]
}

// Upper bounds of what the tracker measures on the ICT take (features that move > 1 mm,
// rig frame; head pose at the face's centre).
constexpr double kIctTakeFeatureMean = 2.3, kIctTakeFeatureP95 = 5.5;
constexpr double kIctTakePoseDeg = 0.45, kIctTakePoseMm = 0.35;
constexpr double kIctTakeDenseScanMean = 0.2;

struct TakeErrors {
  double mean = 0, p95 = 0, rest_mean = 0, rest_p95 = 0, max_angle = 0, max_shift = 0;
  double first_quarter = 0, last_quarter = 0;
  int moving = 0;
};

TakeErrors Score(const IctTake& take, const TrackResult& r) {
  TakeErrors e;
  const RowMatrixX3d rest = take.rig.FeatureRestPositions();
  const Eigen::Vector3d centre = take.rig.rest.V.colwise().mean().transpose();
  std::vector<double> err, rest_err;
  const size_t n = r.frames.size();
  std::vector<double> per_frame(n, 0.0);
  for (size_t k = 0; k < n; ++k) {
    int count = 0;
    for (int i = 0; i < take.rig.num_features(); ++i) {
      if ((take.features[k].row(i) - rest.row(i)).norm() <= 1.0) continue;
      const double d = (r.frames[k].positions.row(i) - take.features[k].row(i)).norm();
      err.push_back(d);
      rest_err.push_back((rest.row(i) - take.features[k].row(i)).norm());
      per_frame[k] += d;
      ++count;
    }
    per_frame[k] = count ? per_frame[k] / count : 0.0;
    e.max_angle = std::max(e.max_angle, r.frames[k].pose.AngleTo(take.poses[k]));
    e.max_shift = std::max(e.max_shift, r.frames[k].pose.DistanceAt(take.poses[k], centre));
  }
  e.moving = static_cast<int>(err.size());
  for (double d : err) e.mean += d / err.size();
  for (double d : rest_err) e.rest_mean += d / rest_err.size();
  e.p95 = Quantile(err, 0.95);
  e.rest_p95 = Quantile(rest_err, 0.95);
  const size_t q = std::max<size_t>(1, n / 4);
  for (size_t k = 0; k < q; ++k) e.first_quarter += per_frame[k] / q;
  for (size_t k = n - q; k < n; ++k) e.last_quarter += per_frame[k] / q;
  return e;
}

TEST(Track, RemeshedIctTakeWithHeadMotion) {
  const IctTake& take = LoadIctTake();
  if (!take.ok) GTEST_SKIP() << "ICT-FaceKit data not found";
  TrackOptions o;
  const TrackResult r = TrackTake(
      take.rig, take.names, [&](int i) { return take.scans[i]; }, o);
  ASSERT_EQ(r.frames.size(), take.names.size());
  const TakeErrors e = Score(take, r);
  std::printf(
      "ICT take: %d moving features, tracked mean %.3f p95 %.3f mm (rest %.3f / %.3f), "
      "pose max %.3f deg %.3f mm, quarters %.3f -> %.3f, flagged %d; s/frame fit %.2f\n",
      e.moving, e.mean, e.p95, e.rest_mean, e.rest_p95, e.max_angle, e.max_shift, e.first_quarter,
      e.last_quarter, r.flagged, r.seconds.fit / r.frames.size());
  // The accuracy docs/method/track.md states for this take.
  EXPECT_GT(e.moving, 400);
  EXPECT_LE(e.mean, kIctTakeFeatureMean);
  EXPECT_LE(e.p95, kIctTakeFeatureP95);
  EXPECT_LE(e.mean, 0.35 * e.rest_mean);
  EXPECT_LE(e.max_angle, kIctTakePoseDeg);
  EXPECT_LE(e.max_shift, kIctTakePoseMm);
  EXPECT_LE(e.last_quarter, 1.2 * e.first_quarter + 0.05);  // no drift
  EXPECT_EQ(r.flagged, 0);
  for (const auto& f : r.frames) EXPECT_GT(f.coverage, 0.85) << f.name;
}

}  // namespace
}  // namespace facerig

namespace facerig {
namespace {

// The dense registration (`track --dense`): the rest mesh registered onto each scan beyond
// eq. (6), against the true surface, beside eq. (6) of the tracked and of the exact features.
TEST(Track, DenseRegistrationRefinesTheRigSurface) {
  testing::IctTakeOptions to;
  to.frames = 4;
  const IctTake& take = LoadIctTake(to);
  if (!take.ok) GTEST_SKIP() << "ICT-FaceKit data not found";
  TrackOptions o;
  o.dense = true;
  const TrackResult r = TrackTake(
      take.rig, take.names, [&](int i) { return take.scans[i]; }, o);
  const RigEvaluator eval(take.rig);
  double dense_fit = 0, eq6_fit = 0, dense_truth = 0, eq6_truth = 0;
  int n = 0;
  for (size_t k = 0; k < r.frames.size(); ++k) {
    ASSERT_EQ(r.frames[k].dense.rows(), take.rig.num_vertices());
    const RowMatrixX3d a = eval.Apply(r.frames[k].displacements);
    const FrameSurface scan(take.scans[k]);
    for (int v = 0; v < take.rig.num_vertices(); ++v) {
      const Eigen::Vector3d d = r.frames[k].pose.Apply(r.frames[k].dense.row(v).transpose());
      const Eigen::Vector3d e = r.frames[k].pose.Apply(a.row(v).transpose());
      const auto hd = scan.locator.Closest(d, 5.0), he = scan.locator.Closest(e, 5.0);
      if (hd.face < 0 || he.face < 0) continue;  // off the scan (its border, the hole)
      dense_fit += hd.distance;
      eq6_fit += he.distance;
      dense_truth += (r.frames[k].dense.row(v) - take.surfaces[k].row(v)).norm();
      eq6_truth += (a.row(v) - take.surfaces[k].row(v)).norm();
      ++n;
    }
  }
  ASSERT_GT(n, 0);
  std::printf(
      "ICT take, dense registration: distance to the scan %.3f mm (eq. 6 %.3f), to the "
      "true vertex %.3f mm (eq. 6 %.3f); s/frame dense %.2f\n",
      dense_fit / n, eq6_fit / n, dense_truth / n, eq6_truth / n,
      r.seconds.dense / r.frames.size());
  EXPECT_LT(dense_fit, 0.8 * eq6_fit);
  EXPECT_LE(dense_fit / n, kIctTakeDenseScanMean);
}

}  // namespace
}  // namespace facerig
