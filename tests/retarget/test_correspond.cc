#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "core/errors.h"
#include "retarget/correspond.h"
#include "retarget_test_util.h"

namespace facerig {
namespace {

using testing::SynthFeatures;
using testing::SynthOptions;
using testing::TruthLandmarks;

TEST(RbfWarp, InterpolatesCentresAndReproducesAffineMaps) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-50, 50);
  RowMatrixX3d src(12, 3);
  for (int i = 0; i < 12; ++i) src.row(i) << u(rng), u(rng), u(rng);
  Eigen::Matrix3d A;
  A << 1.2, 0.1, 0, -0.2, 0.9, 0.05, 0, 0.1, 1.1;
  const Eigen::Vector3d t(5, -3, 2);
  RowMatrixX3d dst = (src * A.transpose()).rowwise() + t.transpose();
  const RbfWarp w = FitRbfWarp(src, dst, {0.0});
  // An affine map is reproduced exactly everywhere, with its Jacobian.
  const Eigen::Vector3d x(7, 8, -9);
  EXPECT_LT((w.Apply(x) - (A * x + t)).norm(), 1e-8);
  EXPECT_LT((w.Jacobian(x) - A).norm(), 1e-8);
  // A non-affine target is interpolated at the centres; the Jacobian matches finite differences.
  dst(3, 0) += 4.0;
  dst(7, 2) -= 3.0;
  const RbfWarp w2 = FitRbfWarp(src, dst, {0.0});
  for (int i = 0; i < 12; ++i)
    EXPECT_LT((w2.Apply(src.row(i).transpose()) - dst.row(i).transpose()).norm(), 1e-8);
  Eigen::Matrix3d fd;
  const double h = 1e-5;
  for (int c = 0; c < 3; ++c) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e[c] = h;
    fd.col(c) = (w2.Apply(x + e) - w2.Apply(x - e)) / (2 * h);
  }
  EXPECT_LT((w2.Jacobian(x) - fd).norm(), 1e-6);
  EXPECT_THROW(FitRbfWarp(src.topRows(3), dst.topRows(3), {0.0}), InvalidInput);
  RowMatrixX3d flat = src;
  flat.col(2).setZero();
  EXPECT_THROW(FitRbfWarp(flat, dst, {0.0}), SolverError);
}

TEST(SurfaceLocator, MatchesBruteForceClosestPoint) {
  const Mesh m = MakeFace(BuiltinIdentity(1), {}, SynthOptions(3000));
  const SurfaceLocator loc(m);
  std::mt19937 rng(5);
  const auto [lo, hi] = BoundingBox(m);
  std::uniform_real_distribution<double> u(0, 1);
  int worse = 0;
  for (int q = 0; q < 200; ++q) {
    Eigen::Vector3d p;
    for (int c = 0; c < 3; ++c) p[c] = lo[c] - 10 + (hi[c] - lo[c] + 20) * u(rng);
    const auto hit = loc.Closest(p, std::numeric_limits<double>::infinity());
    ASSERT_GE(hit.face, 0);
    // Brute force over the vertices bounds the true distance from above.
    double best = std::numeric_limits<double>::infinity();
    for (int v = 0; v < m.num_vertices(); ++v)
      best = std::min(best, (m.V.row(v).transpose() - p).norm());
    if (hit.distance > best + 1e-9) ++worse;
    EXPECT_NEAR((hit.point - p).norm(), hit.distance, 1e-9);
  }
  EXPECT_EQ(worse, 0);
  // Nothing within a tiny radius of a far point.
  EXPECT_LT(loc.Closest(hi + Eigen::Vector3d(100, 100, 100), 1.0).face, 0);
}

// Same identity, another resolution, in centimetres and rotated: the placed features must
// land where the similarity puts the actor's features.
TEST(Correspond, RecoversSimilarityAcrossResolutionUnitsAndOrientation) {
  const SynthFace a = GenerateSynthFace(BuiltinIdentity(0), {}, SynthOptions(4000));
  SynthFace b = GenerateSynthFace(BuiltinIdentity(0), {}, SynthOptions(9000));
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.5, Eigen::Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix();
  const double s = 0.1;  // mm -> cm
  const Eigen::Vector3d t(3, -2, 7);
  for (int v = 0; v < b.mesh.num_vertices(); ++v)
    b.mesh.V.row(v) = (s * R * b.mesh.V.row(v).transpose() + t).transpose();
  for (auto& l : b.landmarks) l.position = s * R * l.position + t;
  const Features fa = SynthFeatures(a, 150);
  CorrespondOptions o;
  o.max_distance = 1.0;  // cm
  o.border_distance = 0.1;
  // Without the units the target reads as a tenth of the actor's size: an error.
  EXPECT_THROW(Correspond(a.mesh, fa, TruthLandmarks(a), b.mesh, TruthLandmarks(b), o),
               InvalidInput);
  o.expected_scale = s;
  const Correspondence c = Correspond(a.mesh, fa, TruthLandmarks(a), b.mesh, TruthLandmarks(b), o);
  EXPECT_NEAR(c.similarity.scale, s, 1e-3);
  EXPECT_LT((c.similarity.rotation - R).norm(), 1e-2);
  EXPECT_EQ(c.landmark_names.size(), 15u);
  EXPECT_EQ(c.target_features.size() + static_cast<int>(c.unplaced_ids.size()), fa.size());
  EXPECT_GE(c.target_features.size(), fa.size() - 2);
  double sum = 0, worst = 0;
  for (int i = 0; i < c.target_features.size(); ++i) {
    const Feature& tf = c.target_features.items[i];
    const Feature& af = fa.items[c.actor_index[i]];
    EXPECT_EQ(tf.id, af.id);
    const double e = (tf.position - (s * R * af.position + t)).norm() / s;  // mm
    sum += e;
    worst = std::max(worst, e);
  }
  const double mean = sum / c.target_features.size();
  std::printf(
      "same identity, 4k -> 9k, cm + rotated: mean %.3f mm, max %.3f mm, "
      "projection %.4f cm, snap %.4f cm\n",
      mean, worst, c.mean_projection_distance, c.mean_snap_distance);
  EXPECT_LT(mean, 1.5);  // about half an edge of the 9k mesh (~2.4 mm)
  EXPECT_LT(worst, 5.0);
  // Valid target features with distinct vertices.
  EXPECT_NO_THROW(ValidateFeatures(c.target_features, b.mesh, "target"));
}

TEST(Correspond, ReportsUnplacedFeaturesAndRejectsBadInput) {
  const SynthFace a = GenerateSynthFace(BuiltinIdentity(0), {}, SynthOptions(3000));
  SynthFace b = GenerateSynthFace(BuiltinIdentity(2), {}, SynthOptions(3000));
  // Cut away the target's forehead: actor features there find no surface.
  std::vector<bool> keep(b.mesh.num_faces());
  for (int f = 0; f < b.mesh.num_faces(); ++f)
    keep[f] = b.mesh.V(b.mesh.F(f, 0), 1) < 50 && b.mesh.V(b.mesh.F(f, 1), 1) < 50 &&
              b.mesh.V(b.mesh.F(f, 2), 1) < 50;
  std::vector<int> old_from_new;
  const Mesh cut = SubMesh(b.mesh, keep, &old_from_new);
  std::vector<int> new_from_old(b.mesh.num_vertices(), -1);
  for (size_t i = 0; i < old_from_new.size(); ++i) new_from_old[old_from_new[i]] = i;
  LandmarkSet lb = TruthLandmarks(b);
  for (auto& l : lb.landmarks) l.vertex = new_from_old[l.vertex];
  lb.mesh_vertices = cut.num_vertices();
  lb.mesh_sha256.clear();
  const Features fa = SynthFeatures(a, 120);
  CorrespondOptions o;
  o.max_distance = 5.0;
  const Correspondence c = Correspond(a.mesh, fa, TruthLandmarks(a), cut, lb, o);
  int high = 0;
  for (const Feature& f : fa.items) high += f.position.y() > 62;
  EXPECT_GT(high, 3);
  EXPECT_GE(static_cast<int>(c.unplaced_ids.size()), high);
  EXPECT_EQ(c.unplaced_ids.size(), c.unplaced_reasons.size());
  for (const Feature& f : c.target_features.items) EXPECT_LT(cut.V(f.vertex, 1), 50.0 + 1e-9);
  const std::string report = CorrespondenceReportJson(c);
  EXPECT_NE(report.find("\"unplaced\":" + std::to_string(c.unplaced_ids.size())),
            std::string::npos);

  // A landmark repeated under another name at the same place on both faces (as a dlib68 point
  // combined onto its fiducial): the pair is used once, the warp stays regular.
  {
    LandmarkSet ra = TruthLandmarks(a), rb = TruthLandmarks(b);
    Landmark extra_a = ra.landmarks[0], extra_b = rb.landmarks[0];
    extra_a.name = extra_b.name = "repeat_of_" + extra_a.name;
    ra.landmarks.push_back(extra_a);
    rb.landmarks.push_back(extra_b);
    const Correspondence plain = Correspond(a.mesh, fa, TruthLandmarks(a), b.mesh, TruthLandmarks(b), o);
    const Correspondence rc = Correspond(a.mesh, fa, ra, b.mesh, rb, o);
    EXPECT_EQ(rc.landmark_names.size(), plain.landmark_names.size());
    ASSERT_EQ(rc.target_features.size(), plain.target_features.size());
    for (int i = 0; i < rc.target_features.size(); ++i)
      EXPECT_EQ(rc.target_features.items[i].vertex, plain.target_features.items[i].vertex);
  }
  LandmarkSet few = TruthLandmarks(b);
  few.landmarks.resize(3);
  EXPECT_THROW(Correspond(a.mesh, fa, TruthLandmarks(a), b.mesh, few), InvalidInput);
  CorrespondOptions bad;
  bad.max_distance = -1;
  EXPECT_THROW(Correspond(a.mesh, fa, TruthLandmarks(a), b.mesh, TruthLandmarks(b), bad),
               InvalidInput);
}

TEST(Correspond, TargetWithReversedWindingIsDetected) {
  // A target whose faces wind clockwise (normals inward, as the Lee Perry-Smith OBJ) must place
  // the same features as the same target wound counter-clockwise.
  const SynthFace a = GenerateSynthFace(BuiltinIdentity(0), {}, SynthOptions(3000));
  const SynthFace b = GenerateSynthFace(BuiltinIdentity(2), {}, SynthOptions(4000));
  Mesh flipped = b.mesh;
  flipped.F.col(1).swap(flipped.F.col(2));
  flipped.N.resize(0, 3);
  LandmarkSet lf = TruthLandmarks(b);
  lf.mesh_sha256.clear();
  const Features fa = SynthFeatures(a, 120);
  const Correspondence c = Correspond(a.mesh, fa, TruthLandmarks(a), b.mesh, TruthLandmarks(b));
  const Correspondence r = Correspond(a.mesh, fa, TruthLandmarks(a), flipped, lf);
  EXPECT_FALSE(c.target_winding_reversed);
  EXPECT_TRUE(r.target_winding_reversed);
  ASSERT_EQ(r.target_features.size(), c.target_features.size());
  for (int i = 0; i < c.target_features.size(); ++i)
    EXPECT_EQ(r.target_features.items[i].vertex, c.target_features.items[i].vertex);
  EXPECT_NE(CorrespondenceReportJson(r).find("\"target_winding_reversed\":true"),
            std::string::npos);
}

}  // namespace
}  // namespace facerig
