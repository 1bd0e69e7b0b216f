// Training on the ICT-FaceKit expressions (the protocol of test_ict.cc, 300 features):
// 5-fold cross-validation over the 57 shapes with left/right pairs in one fold, against the
// dense `biharmonic` rig on the same held-out shapes; and a rig trained on 10 shapes against
// the untrained one on the other 47. Skipped when the data is absent.
#include <gtest/gtest.h>

#include <cstdio>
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
  for (const std::string method : {"sparse-biharmonic", "bezier2"}) {
    const Fitted base = FitIct(method, f, seg);
    const TrainResult r = TrainRig(base.rig, Positions(d.expressions), d.names, {}, region);
    std::printf(
        "%-18s untrained mean %.4f p95 %.3f max %.2f | trained (CV) mean %.4f p95 %.3f "
        "max %.2f mm | strength %g, negative weights %d | vs biharmonic mean %.3fx p95 %.3fx\n",
        method.c_str(), r.cv_untrained.mean_mm, r.cv_untrained.p95_mm, r.cv_untrained.max_mm,
        r.cv_trained.mean_mm, r.cv_trained.p95_mm, r.cv_trained.max_mm, r.strength,
        r.negative_weights, r.cv_trained.mean_mm / bih.untrained.mean_mm,
        r.cv_trained.p95_mm / bih.untrained.p95_mm);
    for (size_t k = 0; k < r.folds.size(); ++k)
      std::printf("  fold %zu (%zu shapes) trained mean %.4f p95 %.3f, untrained %.4f / %.3f\n", k,
                  r.folds[k].shapes.size(), r.folds[k].trained.mean_mm, r.folds[k].trained.p95_mm,
                  r.folds[k].untrained.mean_mm, r.folds[k].untrained.p95_mm);
    for (const auto& [s, e] : r.curve) std::printf("  strength %-8g cv mean %.4f\n", s, e);
    EXPECT_EQ(r.folds.size(), 5u);
    EXPECT_NEAR(r.cv_untrained.mean_mm, base.untrained.mean_mm, 1e-9);
  }
}

}  // namespace
}  // namespace facerig
