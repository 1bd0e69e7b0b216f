// `correspond` on ICT-FaceKit identity pairs (tests/retarget/ict_correspond.h), scored against
// the true correspondence (the shared vertex numbering). Skips without ../shared/data.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/retarget/ict_correspond.h"

namespace facerig {
namespace {

using namespace facerig::testing;

const std::vector<IctCorrespondScore>* Scores() {
  static const std::vector<IctCorrespondScore>* scores = []() -> std::vector<IctCorrespondScore>* {
    const IctData& d = LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
    if (!d.ok) return nullptr;
    const IctIdentityModes& m = LoadIctIdentityModes(d, FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
    if (!m.ok) return nullptr;
    auto* out = new std::vector<IctCorrespondScore>;
    for (const IctPair& p : IctCorrespondPairs()) out->push_back(ScoreIctPair(d, m, p, 300));
    return out;
  }();
  return scores;
}

TEST(IctCorrespond, PlacesEveryFeatureNearTheTrueCorrespondence) {
  const auto* scores = Scores();
  if (!scores) GTEST_SKIP() << "ICT-FaceKit (with identities) not found under " FACERIG_SHARED_DATA;
  double whole_mean = 0, front_mean = 0;
  for (const IctCorrespondScore& s : *scores) {
    std::printf("pair %u-%u spread %.0f: placed %d/%d, whole %.2f / p95 %.2f / max %.1f mm, "
                "front %.2f / p95 %.2f mm, residual %.3f / p95 %.3f mm, %.2f s\n",
                s.pair.actor_seed, s.pair.target_seed, s.pair.spread, s.whole.placed,
                s.whole.count, s.whole.mean, s.whole.p95, s.whole.max, s.front.mean, s.front.p95,
                s.corr.residual_mean, s.corr.residual_p95, s.seconds);
    const std::string pair = std::to_string(s.pair.actor_seed) + "-" +
                             std::to_string(s.pair.target_seed);
    // Every feature placed on these complete faces; the front within a fraction of a mm.
    EXPECT_EQ(s.whole.placed, s.whole.count) << pair;
    EXPECT_EQ(s.front.placed, s.front.count) << pair;
    EXPECT_LT(s.front.mean, 0.3) << pair;
    EXPECT_LT(s.front.p95, 2.2) << pair;
    // The whole face area (neck, ears and the back of the cut included).
    EXPECT_LT(s.whole.mean, 1.1) << pair;
    EXPECT_LT(s.whole.p95, 7.0) << pair;
    // The registered surface lies on the target.
    EXPECT_LT(s.corr.residual_mean, 0.12) << pair;
    EXPECT_LT(s.corr.residual_p95, 0.35) << pair;
    EXPECT_GT(s.corr.residual_valid_fraction, 0.9) << pair;
    whole_mean += s.whole.mean / scores->size();
    front_mean += s.front.mean / scores->size();
  }
  std::printf("over the pairs: whole mean %.2f mm, front mean %.2f mm\n", whole_mean, front_mean);
  EXPECT_LT(whole_mean, 0.7);
  EXPECT_LT(front_mean, 0.12);
}

}  // namespace
}  // namespace facerig
