// ICT-FaceKit identity -> identity retargeting, a few shapes of the
// ict_retarget_table protocol (tests/retarget/ict_retarget.h): the pipeline a user runs, scored
// against the exact truth (target neutral + the same ICT delta). Skips without ../shared/data.
#include <gtest/gtest.h>

#include <cstdio>
#include <tuple>

#include "tests/retarget/ict_retarget.h"

namespace facerig {
namespace {

using namespace facerig::testing;

const std::vector<std::string> kShapes = {"jawOpen",       "mouthSmile_L", "mouthPucker",
                                          "browInnerUp_L", "eyeBlink_R",   "cheekPuff_R"};

const IctRetargetResult* GetResult() {
  static const IctRetargetResult* result = [] () -> const IctRetargetResult* {
    const IctData& d = LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
    if (!d.ok) return nullptr;
    const IctIdentityModes& m = LoadIctIdentityModes(d, FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
    if (!m.ok) return nullptr;
    IctRetargetOptions o;
    o.shapes = kShapes;
    return new IctRetargetResult(RunIctRetarget(d, m, o));
  }();
  return result;
}

void Print(const TransferRow& row) {
  std::printf("  %-60s mean %.3f  p95 %.3f  max %.2f mm\n", row.label.c_str(), row.pooled.mean,
              row.pooled.p95, row.pooled.max);
  for (const ShapeError& e : row.shapes)
    std::printf("      %-16s %.3f / %.3f\n", e.name.c_str(), e.mean, e.p95);
}

TEST(IctRetarget, CorrespondencePlacesFeaturesNearTheirCounterparts) {
  const IctRetargetResult* r = GetResult();
  if (!r) GTEST_SKIP() << "ICT-FaceKit (with identities) not found under " FACERIG_SHARED_DATA;
  std::printf("correspondence: %s\nplaced feature -> actor index vertex on target: mean %.2f, "
              "max %.2f mm\n",
              CorrespondenceReportJson(r->corr).c_str(), r->placement_mean_mm,
              r->placement_max_mm);
  EXPECT_EQ(r->corr.target_features.size(), 300u);
  EXPECT_LT(r->corr.mean_projection_distance, 0.2);
  // Scoring only (the shared numbering is not used by the pipeline): a placed feature lies
  // near where the same-index vertex is on the target (the identities differ by ~4.6 mm).
  EXPECT_LT(r->placement_mean_mm, 1.1);
  EXPECT_EQ(r->target_rig.num_features(), static_cast<int>(r->corr.target_features.size()));
}

TEST(IctRetarget, TransfersAreCloseToTheTruth) {
  const IctRetargetResult* r = GetResult();
  if (!r) GTEST_SKIP() << "ICT-FaceKit (with identities) not found under " FACERIG_SHARED_DATA;
  std::printf("ICT identity -> identity, %zu shapes, all %d target face vertices (features "
              "included):\n",
              r->names.size(), r->target.num_vertices());
  for (const TransferRow* row : {&r->zero, &r->oracle, &r->direct, &r->local}) Print(*row);
  for (const TransferRow& row : r->variants) Print(row);
  // The rig's limit is well below doing nothing.
  EXPECT_LT(r->oracle.pooled.mean, 0.2 * r->zero.pooled.mean);
  // direct: ICT deltas are identical on every identity, so direct is near the limit.
  EXPECT_LT(r->direct.pooled.mean, 0.2 * r->zero.pooled.mean);
  EXPECT_LT(r->direct.pooled.mean, 1.3 * r->oracle.pooled.mean + 0.02);
  EXPECT_LT(r->direct.pooled.p95, 0.25 * r->zero.pooled.p95);
  // local (default): clearly below doing nothing on the pool and on every shape that moves.
  EXPECT_LT(r->local.pooled.mean, 0.35 * r->zero.pooled.mean);
  EXPECT_LT(r->local.pooled.p95, 0.35 * r->zero.pooled.p95);
  EXPECT_LT(r->local.pooled.mean, 0.6);
  // The default `local` frame (smoothed similarity) stays near `direct`, the exact model here,
  // and throws no vertex far (measured on these six shapes: mean 0.221 vs 0.204, p95 1.21 vs
  // 1.04, max 10.3 vs 9.6 mm; the warp-Jacobian frame 0.360 / 1.83 / 20.5).
  EXPECT_LT(r->local.pooled.mean, 1.2 * r->direct.pooled.mean);
  EXPECT_LT(r->local.pooled.p95, 1.3 * r->direct.pooled.p95);
  EXPECT_LT(r->local.pooled.max, 1.25 * r->direct.pooled.max);
  for (size_t i = 0; i < r->names.size(); ++i) {
    if (r->zero.shapes[i].mean < 0.5) continue;
    EXPECT_LT(r->local.shapes[i].mean, 0.4 * r->zero.shapes[i].mean) << r->names[i];
    EXPECT_LT(r->direct.shapes[i].mean, 0.3 * r->zero.shapes[i].mean) << r->names[i];
  }
}

// The same rigs and transfer given the true correspondence: the automatic correspondence
// costs little retargeting accuracy.
TEST(IctRetarget, AutomaticCorrespondenceRetargetsNearlyAsWellAsTheTruth) {
  const IctRetargetResult* r = GetResult();
  if (!r) GTEST_SKIP() << "ICT-FaceKit (with identities) not found under " FACERIG_SHARED_DATA;
  static const IctRetargetResult* truth = [] {
    const IctData& d = LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
    const IctIdentityModes& m = LoadIctIdentityModes(d, FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
    IctRetargetOptions o;
    o.shapes = kShapes;
    o.variants.clear();
    o.true_correspondence = true;
    return new IctRetargetResult(RunIctRetarget(d, m, o));
  }();
  for (const auto& [label, a, t] :
       {std::tuple{"direct", &r->direct, &truth->direct}, {"local", &r->local, &truth->local}}) {
    std::printf("%s: automatic %.3f / p95 %.3f mm, true correspondence %.3f / p95 %.3f mm "
                "(ratio %.3f / %.3f)\n",
                label, a->pooled.mean, a->pooled.p95, t->pooled.mean, t->pooled.p95,
                a->pooled.mean / t->pooled.mean, a->pooled.p95 / t->pooled.p95);
    EXPECT_LT(a->pooled.mean, 1.15 * t->pooled.mean) << label;
    EXPECT_LT(a->pooled.p95, 1.15 * t->pooled.p95) << label;
  }
}

}  // namespace
}  // namespace facerig
