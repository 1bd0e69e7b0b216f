// Accuracy on real data: ICT-FaceKit (../shared/data/ict-facekit, MIT), the protocol of
// issue 5: face area (vertices 0..9408, quads split), cm -> mm, 57 expressions at weight 1,
// features by geodesic FPS seeded with the 68 Multi-PIE landmarks, error at every non-feature
// face vertex. Skipped when the data is absent.
#include <gtest/gtest.h>

#include "tests/extract_archive.h"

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
#include "rig/segment.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
constexpr int kFaceVertices = 9409;

// Minimal OBJ reading for this fixed data set: "v" lines and fan-triangulated "f" lines.
void ParseObj(const std::string& path, int max_vertices, RowMatrixX3d* V, RowMatrixX3i* F) {
  const std::string text = ReadFileToString(path);
  std::vector<double> v;
  std::vector<int> f;
  const char* p = text.c_str();
  const char* end = p + text.size();
  while (p < end) {
    const char* eol = static_cast<const char*>(memchr(p, '\n', end - p));
    if (!eol) eol = end;
    if (p[0] == 'v' && p[1] == ' ') {
      if (static_cast<int>(v.size()) < 3 * max_vertices) {
        char* q;
        const double x = std::strtod(p + 2, &q);
        const double y = std::strtod(q, &q);
        const double z = std::strtod(q, &q);
        v.insert(v.end(), {x, y, z});
      }
    } else if (F && p[0] == 'f' && p[1] == ' ') {
      std::vector<int> idx;
      const char* q = p + 2;
      while (q < eol) {
        while (q < eol && *q == ' ') ++q;
        if (q >= eol || *q == '\r') break;
        idx.push_back(std::atoi(q) - 1);
        while (q < eol && *q != ' ') ++q;
      }
      bool face = true;
      for (int i : idx) face = face && i < max_vertices;
      for (size_t k = 1; face && k + 1 < idx.size(); ++k)
        f.insert(f.end(), {idx[0], idx[k], idx[k + 1]});
    }
    p = eol + 1;
  }
  *V = Eigen::Map<RowMatrixX3d>(v.data(), v.size() / 3, 3) * 10.0;  // cm -> mm
  if (F) *F = Eigen::Map<RowMatrixX3i>(f.data(), f.size() / 3, 3);
}

struct Ict {
  bool ok = false;
  Mesh face;
  std::vector<int> landmarks;
  std::vector<std::string> names;
  std::vector<Mesh> expressions;
};

const Ict& LoadIct() {
  static const Ict ict = [] {
    Ict d;
    const fs::path root = fs::path(FACERIG_SHARED_DATA) / "ict-facekit";
    if (!fs::exists(root / "generic_neutral_mesh.obj")) return d;
    ParseObj((root / "generic_neutral_mesh.obj").string(), kFaceVertices, &d.face.V, &d.face.F);
    std::ifstream lm(root / "landmarks_multipie68_vertex_indices.txt");
    std::string line;
    while (std::getline(lm, line)) {
      if (line.empty() || line[0] == '#') continue;
      std::istringstream is(line);
      int i;
      while (is >> i)
        if (std::find(d.landmarks.begin(), d.landmarks.end(), i) == d.landmarks.end())
          d.landmarks.push_back(i);
    }
    const fs::path dir = fs::path(FACERIG_TEST_TMP) / "ict_expressions";
    if (!facerig::testing::ExtractArchiveOnce((root / "expressions.tar.xz").string(),
                                              dir.string()))
      return d;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".obj") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    for (const fs::path& f : files) {
      Mesh m = d.face;
      ParseObj(f.string(), kFaceVertices, &m.V, nullptr);
      if (m.V.rows() != kFaceVertices) return d;
      d.names.push_back(f.stem().string());
      d.expressions.push_back(std::move(m));
    }
    d.ok = d.face.num_vertices() == kFaceVertices && d.landmarks.size() == 68 &&
           d.expressions.size() == 57;
    return d;
  }();
  return ict;
}

Features IctFeatures(int count) {
  const Ict& d = LoadIct();
  SampleFeaturesOptions o;
  o.count = count;
  std::vector<std::string> names;
  for (size_t i = 0; i < d.landmarks.size(); ++i) names.push_back("dlib68_" + std::to_string(i));
  return SampleFeatures(d.face, d.landmarks, names, {}, o);
}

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
  return {method, f.size(), r.summary, is.mean, is.max, s, std::move(r)};
}

// The table of issue 5 (method x 100/300/1000 features), and the accuracy targets at 300.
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
  std::map<std::string, ErrorStats> at300;
  for (const Row& r : rows)
    if (r.features == 300) at300[r.method] = r.stats;
  // Sanity: zero motion would be 0.752 mean; every method does far better.
  for (const auto& [m, s] : at300) EXPECT_LT(s.mean_mm, 0.3) << m;
  // Measured targets (issue 5) with a small margin; see docs/method.md for the numbers.
  EXPECT_LT(at300["biharmonic"].mean_mm, 0.086);
  EXPECT_LT(at300["biharmonic"].p95_mm, 0.43);
  EXPECT_LT(at300["biharmonic"].max_mm, 9.8);
  EXPECT_LT(at300["bezier2"].mean_mm, 0.135);
  EXPECT_LT(at300["barycentric"].mean_mm, 0.135);
  EXPECT_LT(at300["nearest"].mean_mm, 0.195);
  EXPECT_LT(at300["bezier2-smooth"].mean_mm, 0.135);
  EXPECT_LT(at300["bezier3"].mean_mm, 0.135);
  EXPECT_LT(at300["triharmonic"].mean_mm, 0.088);
  EXPECT_LT(at300["hessian"].mean_mm, 0.106);
  EXPECT_LT(at300["rbf"].mean_mm, 0.24);
  // Smooth interpolants beat the C0 ones; more features help.
  EXPECT_LT(at300["biharmonic"].p95_mm, 0.7 * at300["bezier2"].p95_mm);
}

}  // namespace
}  // namespace facerig
