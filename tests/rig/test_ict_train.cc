// Training on the ICT-FaceKit expressions (the protocol of test_ict.cc, 300 features):
// 5-fold cross-validation over the 57 shapes with left/right pairs in one fold, against the
// dense `biharmonic` rig on the same held-out shapes; and a rig trained on 10 shapes against
// the untrained one on the other 47. Skipped when the data is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <algorithm>
#include <chrono>
#include <set>

#include "rig/evaluate.h"
#include "rig/fit_rig.h"
#include "rig/pair_folds.h"
#include "rig/segment.h"
#include "rig/train_rig.h"
#include "tests/rig/ict_data.h"

namespace facerig {
namespace {

using facerig::testing::IctData;
using facerig::testing::kIctFaceVertices;

const IctData& LoadIct() {
  return facerig::testing::LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
}

struct Fitted {
  Rig rig;
  ErrorStats untrained;  // over all 57 shapes
};

Fitted FitIct(const std::string& method, const Features& f, const Segmentation& seg) {
  const IctData& d = LoadIct();
  FitOptions o;
  o.method = method;
  Fitted r{FitRig(d.face, f, &seg, o), {}};
  r.untrained = EvaluateRig(r.rig, d.expressions, d.names,
                            std::vector<bool>(kIctFaceVertices, true))
                    .summary;
  return r;
}

std::vector<RowMatrixX3d> Positions(const std::vector<Mesh>& meshes) {
  std::vector<RowMatrixX3d> out;
  for (const Mesh& m : meshes) out.push_back(m.V);
  return out;
}

TEST(Ict, TrainedCrossValidation) {
  const IctData& d = LoadIct();
  if (!d.ok) GTEST_SKIP() << "ICT-FaceKit data not found";
  const Features f = facerig::testing::IctFeatures(d, 300);
  const Segmentation seg = SegmentMesh(d.face, f);
  const std::vector<bool> region(kIctFaceVertices, true);
  const Fitted bih = FitIct("biharmonic", f, seg);
  std::printf("biharmonic          mean %.4f  p95 %.3f  max %.2f mm\n", bih.untrained.mean_mm,
              bih.untrained.p95_mm, bih.untrained.max_mm);
  for (const std::string variant :
       {"sparse-biharmonic", "bezier2", "barycentric", "barycentric signed"}) {
    const std::string method = variant.substr(0, variant.find(' '));
    const Fitted base = FitIct(method, f, seg);
    TrainOptions to;
    to.keep_nonnegative = variant.find("signed") == std::string::npos;
    const auto t0 = std::chrono::steady_clock::now();
    const TrainResult r = TrainRig(base.rig, Positions(d.expressions), d.names, to, region);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::printf(
        "%-18s untrained mean %.4f p95 %.3f max %.2f | trained (CV) mean %.4f p95 %.3f "
        "max %.2f mm | strength %g, negative weights %d | vs biharmonic mean %.3fx p95 %.3fx | "
        "%.2f s\n",
        variant.c_str(), r.cv_untrained.mean_mm, r.cv_untrained.p95_mm, r.cv_untrained.max_mm,
        r.cv_trained.mean_mm, r.cv_trained.p95_mm, r.cv_trained.max_mm, r.strength,
        r.negative_weights, r.cv_trained.mean_mm / bih.untrained.mean_mm,
        r.cv_trained.p95_mm / bih.untrained.p95_mm, seconds);
    std::printf("  geometric weights below zero: %d of %d\n",
                static_cast<int>((base.rig.weights.coeffs().array() < 0.0).count()),
                static_cast<int>(base.rig.weights.nonZeros()));
    for (size_t k = 0; k < r.folds.size(); ++k) {
      std::vector<Mesh> held;
      for (const std::string& n : r.folds[k].shapes) {
        const auto at = std::find(d.names.begin(), d.names.end(), n) - d.names.begin();
        held.push_back(d.expressions[at]);
      }
      const ErrorStats b = EvaluateRig(bih.rig, held, r.folds[k].shapes, region).summary;
      std::printf(
          "  fold %zu (%zu shapes) trained mean %.4f p95 %.3f, untrained %.4f / %.3f, "
          "biharmonic %.4f / %.3f\n",
          k, r.folds[k].shapes.size(), r.folds[k].trained.mean_mm, r.folds[k].trained.p95_mm,
          r.folds[k].untrained.mean_mm, r.folds[k].untrained.p95_mm, b.mean_mm, b.p95_mm);
    }
    for (const auto& [s, e] : r.curve) std::printf("  strength %-8g cv mean %.4f\n", s, e);
    EXPECT_EQ(r.folds.size(), 5u);
    EXPECT_NEAR(r.cv_untrained.mean_mm, base.untrained.mean_mm, 1e-9);
    EXPECT_LT(r.cv_trained.mean_mm, r.cv_untrained.mean_mm) << variant;
    EXPECT_LT(r.cv_trained.p95_mm, r.cv_untrained.p95_mm) << variant;
    if (variant == "sparse-biharmonic") {
      // The target: held-out mean and p95 at most 0.92x of biharmonic's.
      EXPECT_LE(r.cv_trained.mean_mm, 0.92 * bih.untrained.mean_mm);
      EXPECT_LE(r.cv_trained.p95_mm, 0.92 * bih.untrained.p95_mm);
      EXPECT_LE(r.cv_trained.mean_mm, 0.0725);  // docs/method/rig.md, Training
      EXPECT_LE(r.cv_trained.p95_mm, 0.362);
      EXPECT_LE(r.cv_trained.max_mm, 7.1);
    } else if (variant == "bezier2") {
      EXPECT_LE(r.cv_trained.mean_mm, 0.0895);
      EXPECT_LE(r.cv_trained.p95_mm, 0.436);
    } else if (variant == "barycentric") {
      EXPECT_TRUE(r.nonnegative);
      EXPECT_EQ(r.negative_weights, 0);
    }
  }
}

// Ten training shapes (whole left/right groups, spread over the set), the other 47 held out:
// the trained rig against the untrained one, for several such sets.
TEST(Ict, TrainedOnTenShapes) {
  const IctData& d = LoadIct();
  if (!d.ok) GTEST_SKIP() << "ICT-FaceKit data not found";
  const Features f = facerig::testing::IctFeatures(d, 300);
  const Segmentation seg = SegmentMesh(d.face, f);
  const std::vector<bool> region(kIctFaceVertices, true);
  std::vector<std::string> keys;
  for (const std::string& n : d.names) keys.push_back(SideFreeName(n));
  std::vector<std::string> groups = keys;
  std::sort(groups.begin(), groups.end());
  groups.erase(std::unique(groups.begin(), groups.end()), groups.end());
  for (const std::string method : {"sparse-biharmonic", "bezier2"}) {
    const Fitted base = FitIct(method, f, seg);
    for (int offset = 0; offset < 4; ++offset) {
      std::set<std::string> chosen;
      int count = 0;
      for (size_t k = 0; k < 2 * groups.size() && count < 10; ++k) {
        const std::string& g = groups[(offset + 7 * k) % groups.size()];
        const int size = static_cast<int>(std::count(keys.begin(), keys.end(), g));
        if (chosen.count(g) || count + size > 10) continue;
        chosen.insert(g);
        count += size;
      }
      std::vector<RowMatrixX3d> train;
      std::vector<std::string> names, test_names;
      std::vector<Mesh> test;
      for (size_t s = 0; s < d.names.size(); ++s) {
        if (chosen.count(keys[s])) {
          train.push_back(d.expressions[s].V);
          names.push_back(d.names[s]);
        } else {
          test.push_back(d.expressions[s]);
          test_names.push_back(d.names[s]);
        }
      }
      ASSERT_EQ(train.size(), 10u);
      const TrainResult r = TrainRig(base.rig, train, names, {}, region);
      Rig trained = base.rig;
      ApplyTraining(r, &trained);
      const ErrorStats before = EvaluateRig(base.rig, test, test_names, region).summary;
      const ErrorStats after = EvaluateRig(trained, test, test_names, region).summary;
      std::printf(
          "%-18s set %d: 47 held-out shapes, untrained mean %.4f p95 %.3f, trained on 10 "
          "(strength %g) mean %.4f p95 %.3f: %.3fx / %.3fx\n",
          method.c_str(), offset, before.mean_mm, before.p95_mm, r.strength, after.mean_mm,
          after.p95_mm, after.mean_mm / before.mean_mm, after.p95_mm / before.p95_mm);
      // The target: never worse than untrained by more than 2% (measured: better).
      const double bound = method == "bezier2" ? 0.94 : 0.98;
      EXPECT_LE(after.mean_mm, bound * before.mean_mm) << method << " set " << offset;
      EXPECT_LE(after.p95_mm, bound * before.p95_mm) << method << " set " << offset;
    }
  }
}

}  // namespace
}  // namespace facerig
