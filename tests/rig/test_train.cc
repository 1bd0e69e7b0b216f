// Training a rig on shapes (rig/train_rig.h) and the paired folds (rig/pair_folds.h): synthetic
// cases here; the ICT-FaceKit measurement in Ict.Trained* (test_ict_train.cc).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "core/errors.h"

#include "rig/fit_rig.h"
#include "rig/pair_folds.h"
#include "rig/train_rig.h"
#include "tests/rig/rig_test_util.h"

namespace facerig {
namespace {

TEST(PairFolds, SideTokensAreDropped) {
  EXPECT_EQ(SideFreeName("browDown_L"), SideFreeName("browDown_R"));
  EXPECT_EQ(SideFreeName("mouthLeft"), SideFreeName("mouthRight"));
  EXPECT_EQ(SideFreeName("Left-smile"), SideFreeName("right-smile"));
  EXPECT_EQ(SideFreeName("eyeBlink_L"), "eyeblink_*");
  EXPECT_NE(SideFreeName("eyeLookIn_L"), SideFreeName("eyeLookOut_L"));
  EXPECT_NE(SideFreeName("jawOpen"), SideFreeName("jawForward"));
  // "L" inside a word is not a side token.
  EXPECT_NE(SideFreeName("Lips"), SideFreeName("Rips"));
}

TEST(PairFolds, PairsShareAFoldAndFoldsAreBalanced) {
  std::vector<std::string> names;
  for (const char* base : {"browDown", "eyeBlink", "cheekSquint", "mouthSmile", "mouthFrown"})
    for (const char* side : {"_L", "_R"}) names.push_back(std::string(base) + side);
  for (const char* single : {"jawOpen", "cheekPuff", "mouthClose", "mouthLeft", "mouthRight"})
    names.push_back(single);
  int used = 0;
  const std::vector<int> fold = PairedFolds(names, 5, &used);
  EXPECT_EQ(used, 5);
  for (size_t i = 0; i + 1 < 10; i += 2) EXPECT_EQ(fold[i], fold[i + 1]) << names[i];
  EXPECT_EQ(fold[13], fold[14]);  // mouthLeft / mouthRight
  std::map<int, int> load;  // 6 pairs and 3 singles: one fold holds two pairs
  for (int f : fold) ++load[f];
  ASSERT_EQ(load.size(), 5u);
  for (const auto& [f, n] : load) EXPECT_GE(n, 2) << "fold " << f;
  for (const auto& [f, n] : load) EXPECT_LE(n, 4) << "fold " << f;
  // Fewer groups than folds: capped; a single group: every shape its own.
  PairedFolds({"a_L", "a_R", "b"}, 5, &used);
  EXPECT_EQ(used, 2);
  const std::vector<int> single = PairedFolds({"a_L", "a_R"}, 5, &used);
  EXPECT_EQ(used, 2);
  EXPECT_NE(single[0], single[1]);
}

TEST(PairFolds, FramesOfATakeFoldInContiguousRuns) {
  std::vector<std::string> names;
  for (int i = 11; i >= 0; --i) names.push_back("frame" + std::to_string(i));  // unpadded
  int used = 0;
  const std::vector<int> fold = PairedFolds(names, 5, &used);
  EXPECT_EQ(used, 5);
  // frame0..frame11 in runs: 0,0,0 1,1 2,2,2 3,3 4,4 (r * 5 / 12).
  const int expected[12] = {0, 0, 0, 1, 1, 2, 2, 2, 3, 3, 4, 4};
  for (int i = 0; i < 12; ++i) EXPECT_EQ(fold[11 - i], expected[i]) << "frame" << i;
  // Not one prefix: the group rule.
  PairedFolds({"f0001", "g0002", "f0003"}, 5, &used);
  EXPECT_EQ(used, 3);
}

// A height field whose expressions move each vertex by a smooth function of its features
// that the geometric weights do not reproduce: training must lower the held-out error, keep
// rows summing to one and the support, and leave the features pinned.
struct Synthetic {
  Rig rig;
  std::vector<RowMatrixX3d> shapes;
  std::vector<std::string> names;
};

Synthetic MakeSynthetic(int count) {
  Synthetic s;
  const Mesh mesh = testing::HeightField(24, 24, 2.0, [](double x, double y) {
    return 3.0 * std::sin(x / 15.0) * std::cos(y / 17.0);
  });
  Features features = testing::SampledFeatures(mesh, 30);
  FitOptions o;
  o.method = "sparse-biharmonic";
  s.rig = FitRig(mesh, features, nullptr, o);
  // Shapes: bumps of varying centre and width, pairs mirrored in x.
  for (int i = 0; i < count; ++i) {
    for (int side = 0; side < 2; ++side) {
      const double cx = side ? 48.0 - (8.0 + 4.0 * i) : 8.0 + 4.0 * i, cy = 10.0 + 5.0 * i;
      const double r = 6.0 + i;
      RowMatrixX3d V = mesh.V;
      for (int v = 0; v < mesh.num_vertices(); ++v) {
        const double dx = mesh.V(v, 0) - cx, dy = mesh.V(v, 1) - cy;
        const double g = std::exp(-(dx * dx + dy * dy) / (r * r));
        V(v, 2) += 2.0 * g * g;  // sharper than the weights' interpolant
        V(v, 0) += 0.5 * g;
      }
      s.shapes.push_back(V);
      s.names.push_back("bump" + std::to_string(i) + (side ? "_R" : "_L"));
    }
  }
  return s;
}

TEST(TrainRig, LowersTheHeldOutErrorAndKeepsTheConstraints) {
  const Synthetic s = MakeSynthetic(6);
  const TrainResult r = TrainRig(s.rig, s.shapes, s.names);
  EXPECT_EQ(r.shapes, 12);
  EXPECT_EQ(r.folds.size(), 5u);
  EXPECT_GT(r.strength, 0.0);
  EXPECT_LT(r.cv_trained.mean_mm, r.cv_untrained.mean_mm);
  for (const TrainFold& f : r.folds) EXPECT_GT(f.trained.count, 0);
  Rig trained = s.rig;
  ApplyTraining(r, &trained);
  trained.Validate("test");
  const InfluenceStats is = ComputeInfluenceStats(trained.weights);
  EXPECT_LE(is.max, 8);
  EXPECT_LT(is.max_row_sum_error, 1e-9);
  for (int v = 0; v < trained.num_vertices(); ++v)
    for (WeightMatrix::InnerIterator it(trained.weights, v); it; ++it)
      EXPECT_NE(s.rig.weights.coeff(v, it.col()), 0.0) << "support changed at vertex " << v;
  for (int f = 0; f < trained.num_features(); ++f)
    EXPECT_EQ(trained.weights.coeff(trained.feature_vertices[f], f), 1.0);
  const nlohmann::json j = nlohmann::json::parse(trained.report_json);
  EXPECT_EQ(j["train"]["shapes"], 12);
  EXPECT_DOUBLE_EQ(j["train"]["cv_mean_mm"].get<double>(), r.cv_trained.mean_mm);
  EXPECT_DOUBLE_EQ(j["influences"]["min_weight"].get<double>(), is.min_weight);
}

TEST(TrainRig, NonNegativeRigsStayNonNegative) {
  Synthetic s = MakeSynthetic(4);
  FitOptions o;
  o.method = "barycentric";
  const Rig bary = FitRig(s.rig.rest, testing::SampledFeatures(s.rig.rest, 30), nullptr, o);
  ASSERT_GE(bary.weights.coeffs().minCoeff(), 0.0);
  const TrainResult kept = TrainRig(bary, s.shapes, s.names);
  EXPECT_TRUE(kept.nonnegative);
  EXPECT_EQ(kept.negative_weights, 0);
  EXPECT_GE(kept.weights.coeffs().minCoeff(), 0.0);
  EXPECT_LE(kept.cv_trained.mean_mm, kept.cv_untrained.mean_mm);
  TrainOptions free;
  free.keep_nonnegative = false;
  const TrainResult signed_weights = TrainRig(bary, s.shapes, s.names, free);
  EXPECT_FALSE(signed_weights.nonnegative);
  EXPECT_LE(signed_weights.cv_trained.mean_mm, kept.cv_trained.mean_mm * 1.05);
}

TEST(TrainRig, RefusesBadShapes) {
  Synthetic s = MakeSynthetic(2);
  EXPECT_THROW(TrainRig(s.rig, {s.shapes[0]}, {s.names[0]}), InvalidInput);
  std::vector<RowMatrixX3d> bad = s.shapes;
  bad[1](3, 2) = std::nan("");
  EXPECT_THROW(TrainRig(s.rig, bad, s.names), InvalidInput);
  bad = s.shapes;
  bad[1].conservativeResize(bad[1].rows() - 1, 3);
  EXPECT_THROW(TrainRig(s.rig, bad, s.names), InvalidInput);
  FitOptions o;
  o.method = "biharmonic";
  const Rig dense = FitRig(s.rig.rest, testing::SampledFeatures(s.rig.rest, 30), nullptr, o);
  EXPECT_THROW(TrainRig(dense, s.shapes, s.names), InvalidInput);
}

}  // namespace
}  // namespace facerig
