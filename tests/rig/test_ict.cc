// Accuracy on real data: ICT-FaceKit (../shared/data/ict-facekit, MIT), the rig protocol:
// face area (vertices 0..9408, quads split), cm -> mm, 57 expressions at weight 1,
// features by geodesic FPS seeded with the 68 Multi-PIE landmarks, error at every non-feature
// face vertex. Skipped when the data is absent.
#include <gtest/gtest.h>

#include "tests/rig/ict_data.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "landmarks/sample_features.h"
#include "rig/evaluate.h"
#include "rig/fit_rig.h"
#include "rig/reconstruct.h"
#include "rig/segment.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
using facerig::testing::kIctFaceVertices;
constexpr int kFaceVertices = kIctFaceVertices;
using Ict = facerig::testing::IctData;

const Ict& LoadIct() {
  return facerig::testing::LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
}

Features IctFeatures(int count) { return facerig::testing::IctFeatures(LoadIct(), count); }

TEST(Ict, DataAndProtocol) {
  const Ict& d = LoadIct();
  if (!d.ok) GTEST_SKIP() << "ICT-FaceKit data not found";
  EXPECT_EQ(d.face.num_vertices(), kFaceVertices);
  EXPECT_GT(d.face.num_faces(), 18000);  // 9230 polygons, mostly quads
  // Openings: the mouth and both eyes are holes of the face area (plus the outer border).
  // A face span of about 20 cm confirms the cm -> mm scale.
  const double width = d.face.V.col(0).maxCoeff() - d.face.V.col(0).minCoeff();
  EXPECT_GT(width, 120.0);
  EXPECT_LT(width, 300.0);
}

struct Row {
  std::string method;
  int features;
  ErrorStats stats;
  double influences;
  int max_influences;
  double seconds;
  EvalReport report;
  ErrorStats skin;  // as a glTF skin plays the rig (SkinWeights)
};

Row Evaluate(const Mesh& face, const Features& f, const Segmentation& seg,
             const std::string& method, FitOptions o = {}) {
  const Ict& d = LoadIct();
  o.method = method;
  const auto t0 = std::chrono::steady_clock::now();
  const Rig rig = FitRig(face, f, &seg, o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EvalReport r = EvaluateRig(rig, d.expressions, d.names, std::vector<bool>(kFaceVertices, true));
  const InfluenceStats is = ComputeInfluenceStats(rig.weights);
  ErrorStats as_skin;  // the three rigs the README compares as skins, at 300 features
  if (f.size() == 300 &&
      (method == "bezier2" || method == "sparse-biharmonic" || method == "sparse-biharmonic-skin")) {
    Rig skin = rig;
    skin.weights = SkinWeights(rig.weights, 8);
    as_skin = EvaluateRig(skin, d.expressions, d.names, std::vector<bool>(kFaceVertices, true)).summary;
  }
  return {method, f.size(), r.summary, is.mean, is.max, s, std::move(r), as_skin};
}

// The accuracy table (method x 100/300/1000 features), and the accuracy targets at 300.
TEST(Ict, AccuracyTable) {
  const Ict& d = LoadIct();
  if (!d.ok) GTEST_SKIP() << "ICT-FaceKit data not found";
  std::vector<std::string> methods = FitMethods();
  std::vector<Row> rows;
  nlohmann::json table = nlohmann::json::array();
  for (int count : {100, 300, 1000}) {
    const Features f = IctFeatures(count);
    const Segmentation seg = SegmentMesh(d.face, f);
    std::printf(
        "features %d: %d segments, min angle %.1f deg (mean of minima %.1f), "
        "disagreements %d, ambiguous %d, outside %d, empty %d\n",
        count, static_cast<int>(seg.triangles.rows()), seg.quality.min_angle_deg,
        seg.quality.mean_min_angle_deg, seg.disagreements, seg.ambiguous, seg.assigned_outside,
        seg.empty_segments);
    for (const std::string& m : methods) {
      rows.push_back(Evaluate(d.face, f, seg, m));
      const Row& r = rows.back();
      std::printf(
          "%-12s %5d  mean %.4f  p95 %.3f  max %6.2f  rms %.4f mm  influences %.1f (max %d)"
          "  fit %.2f s\n",
          m.c_str(), count, r.stats.mean_mm, r.stats.p95_mm, r.stats.max_mm, r.stats.rms_mm,
          r.influences, r.max_influences, r.seconds);
      table.push_back({{"method", m},
                       {"features", count},
                       {"mean_mm", r.stats.mean_mm},
                       {"p95_mm", r.stats.p95_mm},
                       {"max_mm", r.stats.max_mm},
                       {"rms_mm", r.stats.rms_mm},
                       {"influences_mean", r.influences},
                       {"influences_max", r.max_influences}});
    }
  }
  // Worst ten expressions of the default method at 300 features.
  for (const Row& r : rows) {
    if (r.method != kDefaultFitMethod || r.features != 300) continue;
    std::vector<ErrorStats> fr = r.report.frames;
    std::sort(fr.begin(), fr.end(),
              [](const ErrorStats& a, const ErrorStats& b) { return a.mean_mm > b.mean_mm; });
    for (size_t i = 0; i < 10 && i < fr.size(); ++i)
      std::printf("  worst %-18s mean %.4f  p95 %.3f  max %.2f\n", fr[i].name.c_str(),
                  fr[i].mean_mm, fr[i].p95_mm, fr[i].max_mm);
  }
  WriteTextFileAtomically((fs::path(FACERIG_TEST_TMP) / "ict_accuracy.json").string(),
                          table.dump(1));
  // The eq. (5) prior of bezier2-smooth: curvature term t (strength 10).
  {
    const Features f = IctFeatures(300);
    const Segmentation seg = SegmentMesh(d.face, f);
    for (double t : {0.0, 0.125, 0.5}) {
      FitOptions o;
      o.smooth_curvature = t;
      const Row r = Evaluate(d.face, f, seg, "bezier2-smooth", o);
      std::printf("bezier2-smooth t=%.3f  mean %.4f  p95 %.3f  max %6.2f\n", t, r.stats.mean_mm,
                  r.stats.p95_mm, r.stats.max_mm);
    }
  }
  std::map<std::string, ErrorStats> at100, at300, at1000, skin300;
  std::map<std::string, int> max_influences;
  for (const Row& r : rows) {
    max_influences[r.method] = std::max(max_influences[r.method], r.max_influences);
    if (r.features == 100) at100[r.method] = r.stats;
    if (r.features == 300) at300[r.method] = r.stats, skin300[r.method] = r.skin;
    if (r.features == 1000) at1000[r.method] = r.stats;
  }
  // 1000 features: keeping the lips apart (keep_openings_apart) holds the maxima at the inner
  // lips near the corners (measured 16.6 / 16.6 mm, means 0.0642 / 0.0641).
  EXPECT_LT(at1000["bezier2"].mean_mm, 0.066);
  EXPECT_LT(at1000["bezier2"].p95_mm, 0.32);
  EXPECT_LT(at1000["bezier2"].max_mm, 17.5);
  EXPECT_LT(at1000["barycentric"].mean_mm, 0.066);
  EXPECT_LT(at1000["barycentric"].max_mm, 17.5);
  // Sanity: zero motion would be 0.752 mean; every method does far better.
  for (const auto& [m, s] : at300) EXPECT_LT(s.mean_mm, 0.3) << m;
  // Measured (docs/accuracy/rig.md, scripts/ict-table) with a small margin; the target at 300
  // features is bezier2 mean <= 0.12 (measured 0.115); docs/accuracy/rig.md says why no method
  // here beats biharmonic.
  EXPECT_LT(at300["biharmonic"].mean_mm, 0.086);
  EXPECT_LT(at300["biharmonic"].p95_mm, 0.43);
  EXPECT_LT(at300["biharmonic"].max_mm, 9.8);
  // The consistent mass: about 1% better than the lumped one (0.0812 / 0.402 / 9.34).
  EXPECT_LT(at300["biharmonic-fem"].mean_mm, 0.083);
  EXPECT_LT(at300["biharmonic-fem"].p95_mm, 0.41);
  EXPECT_LT(at300["biharmonic-fem"].max_mm, 9.6);
  EXPECT_LT(at300["biharmonic-fem"].mean_mm, at300["biharmonic"].mean_mm);
  EXPECT_LE(at300["bezier2"].mean_mm, 0.12);
  EXPECT_LT(at300["bezier2"].p95_mm, 0.64);
  EXPECT_LT(at300["bezier2"].max_mm, 10.5);  // needs the lips kept apart in the segmentation
  EXPECT_LE(at300["barycentric"].mean_mm, 0.12);
  EXPECT_LT(at300["barycentric"].max_mm, 10.0);
  EXPECT_LT(at300["nearest"].mean_mm, 0.195);
  EXPECT_LE(at300["bezier2-smooth"].mean_mm, 0.12);
  EXPECT_LE(at300["bezier3"].mean_mm, 0.12);
  EXPECT_LT(at300["triharmonic"].mean_mm, 0.088);
  EXPECT_LT(at300["hessian"].mean_mm, 0.106);
  EXPECT_LT(at300["rbf"].mean_mm, 0.24);
  // The sparse rig, sparse-biharmonic (docs/method/rig.md): at most 8 influences, mean within 3%
  // and p95 within 5% of biharmonic's at 100, 300 and 1000 features, max not above
  // biharmonic's at 100 and 300 (at 1000 it is 1.9% above: measured 9.397 vs 9.223 mm).
  EXPECT_LE(max_influences["sparse-biharmonic"], 8);
  for (auto* at : {&at100, &at300, &at1000}) {
    const ErrorStats& s = (*at)["sparse-biharmonic"];
    const ErrorStats& b = (*at)["biharmonic"];
    EXPECT_LE(s.mean_mm, 1.03 * b.mean_mm);
    EXPECT_LE(s.p95_mm, 1.05 * b.p95_mm);
  }
  EXPECT_LE(at100["sparse-biharmonic"].max_mm, at100["biharmonic"].max_mm);
  EXPECT_LE(at300["sparse-biharmonic"].max_mm, at300["biharmonic"].max_mm);
  EXPECT_LE(at1000["sparse-biharmonic"].max_mm, 1.02 * at1000["biharmonic"].max_mm);
  // Its rows of the tables (0.191 / 0.997 / 9.33, 0.084 / 0.418 / 9.34, 0.042 / 0.190 / 9.40).
  EXPECT_LT(at100["sparse-biharmonic"].mean_mm, 0.1915);
  EXPECT_LT(at100["sparse-biharmonic"].p95_mm, 1.0);
  EXPECT_LT(at300["sparse-biharmonic"].mean_mm, 0.0845);
  EXPECT_LT(at300["sparse-biharmonic"].p95_mm, 0.4185);
  EXPECT_LT(at300["sparse-biharmonic"].max_mm, 9.35);
  EXPECT_LT(at1000["sparse-biharmonic"].mean_mm, 0.0425);
  EXPECT_LT(at1000["sparse-biharmonic"].p95_mm, 0.1905);
  EXPECT_LT(at1000["sparse-biharmonic"].max_mm, 9.40);
  // The skin-exact sparse rig, sparse-biharmonic-skin (non-negative weights): better than bezier2
  // at every count in mean, p95 and max (measured 0.189 / 1.020 / 9.60, 0.102 / 0.531 / 9.60,
  // 0.0556 / 0.280 / 8.74; bezier2 0.209 / 1.153 / 9.65, 0.115 / 0.615 / 9.76, 0.064 / 0.308 / 16.6).
  EXPECT_LE(max_influences["sparse-biharmonic-skin"], 8);
  for (auto* at : {&at100, &at300, &at1000}) {
    const ErrorStats& s = (*at)["sparse-biharmonic-skin"];
    const ErrorStats& b = (*at)["bezier2"];
    EXPECT_LT(s.mean_mm, 0.95 * b.mean_mm);
    EXPECT_LT(s.p95_mm, 0.95 * b.p95_mm);
    EXPECT_LE(s.max_mm, b.max_mm);
  }
  EXPECT_LT(at100["sparse-biharmonic-skin"].mean_mm, 0.190);
  EXPECT_LT(at100["sparse-biharmonic-skin"].p95_mm, 1.025);
  EXPECT_LT(at300["sparse-biharmonic-skin"].mean_mm, 0.1025);
  EXPECT_LT(at300["sparse-biharmonic-skin"].p95_mm, 0.534);
  EXPECT_LT(at300["sparse-biharmonic-skin"].max_mm, 9.65);
  EXPECT_LT(at1000["sparse-biharmonic-skin"].mean_mm, 0.056);
  EXPECT_LT(at1000["sparse-biharmonic-skin"].p95_mm, 0.282);
  EXPECT_LT(at1000["sparse-biharmonic-skin"].max_mm, 8.8);
  // As glTF skins play them (README, limits): the skin variant exactly; bezier2 and
  // sparse-biharmonic without their negative weights (measured 0.1140 and 0.1085 mean).
  EXPECT_NEAR(skin300["sparse-biharmonic-skin"].mean_mm, at300["sparse-biharmonic-skin"].mean_mm, 1e-9);
  EXPECT_LT(skin300["bezier2"].mean_mm, 0.1145);
  EXPECT_LT(skin300["sparse-biharmonic"].mean_mm, 0.1090);
  EXPECT_LT(skin300["sparse-biharmonic-skin"].mean_mm, skin300["sparse-biharmonic"].mean_mm);
  EXPECT_LT(skin300["sparse-biharmonic-skin"].mean_mm, skin300["bezier2"].mean_mm);
  // Smooth interpolants beat the C0 ones; more features help.
  EXPECT_LT(at300["biharmonic"].p95_mm, 0.7 * at300["bezier2"].p95_mm);
}

// The segmentation keeps the lips apart (no vertex of one lip in a segment whose corners are
// all on the other lip), and the seams of the C0 patchwork: the displacement gradient across
// segment edges over the gradient inside segments, relative to the same ratio of the truth.
TEST(Ict, LipsApartAndSeams) {
  const Ict& d = LoadIct();
  if (!d.ok) GTEST_SKIP() << "ICT-FaceKit data not found";
  std::vector<double> mouth_dist;
  const std::vector<int> side = facerig::testing::LipSides(d, 15.0, &mouth_dist);
  // Lip vertices in a segment with all corners on the other lip, or with two (the mouth-corner
  // landmarks count as lower lip here, so an upper-lip segment at a corner has one).
  auto across = [&](const Features& f, const Segmentation& seg, int* near_mouth, int* two) {
    const std::vector<int> fv = f.vertices();
    int all = 0;
    *near_mouth = 0;
    *two = 0;
    for (int v = 0; v < kFaceVertices; ++v) {
      const int s = seg.vertex_segment[v];
      if (side[v] == 0 || s < 0) continue;
      ++*near_mouth;
      int other = 0;
      for (int k = 0; k < 3; ++k) other += side[fv[seg.triangles(s, k)]] == -side[v];
      all += other == 3;
      *two += other >= 2;
    }
    return all;
  };
  for (int count : {300, 1000}) {
    const Features fc = IctFeatures(count);
    const Segmentation sc = SegmentMesh(d.face, fc);
    SegmentOptions off;
    off.keep_openings_apart = false;
    const Segmentation before = SegmentMesh(d.face, fc, off);
    int near_mouth = 0, two = 0, near_before = 0, two_before = 0;
    const int all = across(fc, sc, &near_mouth, &two);
    const int all_before = across(fc, before, &near_before, &two_before);
    std::printf(
        "%d features: vertices within 15 mm of the mouth %d, in a segment of the other lip %d, "
        "with two corners on the other lip %d (without keep_openings_apart: %d, %d); across an "
        "opening %d, regrown without restriction %d\n",
        count, near_mouth, all, two, all_before, two_before, sc.across_opening,
        sc.grown_unrestricted);
    EXPECT_GT(near_mouth, 500);
    EXPECT_EQ(all, 0);
    EXPECT_LE(two, two_before);
    if (count == 1000) {
      EXPECT_LT(two, two_before);  // lower-lip vertices in segments with upper-lip corners
    }
  }
  const Features f = IctFeatures(300);
  const Segmentation seg = SegmentMesh(d.face, f);
  std::vector<RowMatrixX3d> truth;
  for (const Mesh& e : d.expressions) truth.push_back(e.V);
  const double t = facerig::testing::SeamRatio(d.face, truth, seg.vertex_segment);
  std::map<std::string, double> seam;
  std::map<std::string, double> mean;
  for (const char* m :
       {"sparse-biharmonic", "bezier2", "barycentric", "biharmonic", "bezier2 seam_blend 1"}) {
    FitOptions o;
    o.method = std::string(m).substr(0, std::string(m).find(' '));
    if (std::string(m).find("seam_blend") != std::string::npos) o.bezier.seam_blend = 1.0;
    const Rig rig = FitRig(d.face, f, &seg, o);
    const Motion motion = MotionFromMeshes(rig, d.expressions, d.names);
    std::vector<RowMatrixX3d> rec;
    for (const RowMatrixX3d& fr : motion.frames) rec.push_back(rig.Apply(fr - rig.FeatureRestPositions()));
    seam[m] = facerig::testing::SeamRatio(d.face, rec, seg.vertex_segment) / t;
    mean[m] = EvaluateRig(rig, d.expressions, d.names, std::vector<bool>(kFaceVertices, true))
                  .summary.mean_mm;
    std::printf("seam ratio %-22s %.3f (truth 1), mean %.4f mm\n", m, seam[m], mean[m]);
  }
  // The smooth biharmonic has no seams (about the truth's ratio); the Bézier patchwork has
  // C0 creases along the segment edges (measured 1.33), no steps (a step would blow this up).
  EXPECT_LT(seam["biharmonic"], 1.15);
  EXPECT_LT(seam["sparse-biharmonic"], 1.08);  // measured 1.03
  EXPECT_LT(seam["bezier2"], 1.45);
  EXPECT_LT(seam["bezier2"], seam["barycentric"] + 0.02);
  // The seam blend (docs/method/rig-segmentation.md): measured seam ratio 1.26 against 1.33,
  // at the same mean (0.1150).
  EXPECT_LT(seam["bezier2 seam_blend 1"], seam["bezier2"] - 0.05);
  EXPECT_LT(mean["bezier2 seam_blend 1"], 0.1155);
}

}  // namespace
}  // namespace facerig
