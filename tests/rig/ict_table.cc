// ict_table: the accuracy table on ICT-FaceKit (method x features), the worst
// expressions, a heatmap of the worst expression, and diagnostics (where the errors are).
// Run by scripts/ict-table; not part of ctest (test_ict asserts the targets at 300 features).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/preview.h"
#include "core/topology.h"
#include "rig/evaluate.h"
#include "rig/fit_rig.h"
#include "rig/reconstruct.h"
#include "rig/segment.h"
#include "tests/rig/ict_data.h"

using namespace facerig;
using facerig::testing::IctData;
using facerig::testing::LipSides;
using facerig::testing::Split;

namespace {

struct Result {
  std::string method;
  int features = 0;
  ErrorStats stats;
  InfluenceStats infl;
  double seconds = 0.0;
  double seam = 0.0;
  EvalReport report;
  Rig rig;
};

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> counts = {100, 300, 1000};
  std::vector<std::string> methods = FitMethods();
  std::string markdown, heatmap, json, stamp;
  bool diag = false, as_skin = false;
  int candidates = SparseBiharmonicOptions::kDefaultCandidates;
  double seam_blend = -1.0;  // < 0: the default of BezierFitOptions
  int worst = 10;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--counts") {
      counts.clear();
      for (const auto& s : Split(next())) counts.push_back(std::stoi(s));
    } else if (a == "--methods") {
      methods = Split(next());
    } else if (a == "--seam-blend") {
      seam_blend = std::stod(next());
    } else if (a == "--stamp") {
      stamp = next();
    } else if (a == "--sparse-candidates") {
      candidates = std::stoi(next());
    } else if (a == "--as-skin") {
      as_skin = true;
    } else if (a == "--diag") {
      diag = true;
    } else if (a == "--markdown") {
      markdown = next();
    } else if (a == "--heatmap") {
      heatmap = next();
    } else if (a == "--json") {
      json = next();
    } else if (a == "--worst") {
      worst = std::stoi(next());
    } else {
      std::fprintf(stderr,
                   "usage: ict_table [--counts 100,300,1000] [--methods a,b] [--worst N] "
                   "[--markdown F] [--heatmap F.png] [--json F] [--diag] [--as-skin]\n"
                   "  --as-skin: each rig as its glTF skin plays it (non-negative, 8 influences)\n"
                   "  --sparse-candidates N: sparse-biharmonic's candidates per vertex\n"
                   "  --stamp TEXT: the commit and machine, first line of the markdown\n");
      return 2;
    }
  }
  const IctData& d = facerig::testing::LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
  if (!d.ok) {
    std::fprintf(stderr, "ICT-FaceKit data not found under %s\n", FACERIG_SHARED_DATA);
    return 1;
  }
  std::vector<double> mouth_dist;
  const std::vector<int> side = LipSides(d, 15.0, &mouth_dist);
  const std::vector<bool> all(facerig::testing::kIctFaceVertices, true);
  std::vector<Result> results;
  for (int count : counts) {
    const Features f = facerig::testing::IctFeatures(d, count);
    const Segmentation seg = SegmentMesh(d.face, f);
    const std::vector<int> fv = f.vertices();
    int bridging = 0;
    for (int s = 0; s < seg.triangles.rows(); ++s) {
      bool u = false, l = false;
      for (int k = 0; k < 3; ++k) {
        const int sd = side[fv[seg.triangles(s, k)]];
        u = u || sd > 0;
        l = l || sd < 0;
      }
      bridging += u && l;
    }
    std::vector<RowMatrixX3d> truth;
    for (const Mesh& e : d.expressions) truth.push_back(e.V);
    const double truth_seam = facerig::testing::SeamRatio(d.face, truth, seg.vertex_segment);
    std::fprintf(stderr,
                 "features %d: %d segments (%d with corners on both lips), truth seam ratio %.3f; "
                 "foreign %d, across an opening %d, grown %d (unrestricted %d)\n",
                 count, static_cast<int>(seg.triangles.rows()), bridging, truth_seam, seg.foreign,
                 seg.across_opening, seg.assigned_outside, seg.grown_unrestricted);
    for (const std::string& m : methods) {
      FitOptions o;
      o.method = m;
      if (seam_blend >= 0.0) o.bezier.seam_blend = seam_blend;
      o.sparse.candidates = candidates;
      Result r;
      const auto t0 = std::chrono::steady_clock::now();
      r.rig = FitRig(d.face, f, &seg, o);
      r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (as_skin) r.rig.weights = SkinWeights(r.rig.weights, 8);
      r.report = EvaluateRig(r.rig, d.expressions, d.names, all);
      r.stats = r.report.summary;
      r.infl = ComputeInfluenceStats(r.rig.weights);
      r.method = m;
      r.features = count;
      {
        const Motion motion = MotionFromMeshes(r.rig, d.expressions, d.names);
        const RowMatrixX3d rest = r.rig.FeatureRestPositions();
        std::vector<RowMatrixX3d> rec;
        for (const RowMatrixX3d& fr : motion.frames) rec.push_back(r.rig.Apply(fr - rest));
        r.seam = facerig::testing::SeamRatio(d.face, rec, seg.vertex_segment) / truth_seam;
      }
      std::printf(
          "%-14s %5d  mean %.5f  p95 %.4f  max %6.3f  influences %.1f (max %d)  seam %.2f  "
          "%.2f s\n",
          m.c_str(), count, r.stats.mean_mm, r.stats.p95_mm, r.stats.max_mm, r.infl.mean,
          r.infl.max, r.seam, r.seconds);
      std::fflush(stdout);
      if (diag) {
        // Share of the error near the mouth, and the largest errors with their segments.
        const std::vector<bool> mask = EvaluationMask(r.rig, all);
        const Motion motion = MotionFromMeshes(r.rig, d.expressions, d.names);
        const RowMatrixX3d rest = r.rig.FeatureRestPositions();
        double total = 0.0, near = 0.0;
        struct Big {
          double e;
          int frame, v;
        };
        std::vector<Big> big;
        std::vector<double> per_expr(d.expressions.size(), 0.0);
        for (size_t i = 0; i < d.expressions.size(); ++i) {
          const Eigen::VectorXd err =
              VertexErrors(r.rig.Apply(motion.frames[i] - rest), d.expressions[i].V);
          for (int v = 0; v < err.size(); ++v) {
            if (!mask[v]) continue;
            total += err[v];
            if (mouth_dist[v] <= 10.0) near += err[v];
            per_expr[i] += err[v];
            big.push_back({err[v], static_cast<int>(i), v});
          }
        }
        std::printf("  error within 10 mm of the mouth: %.1f%%\n", 100.0 * near / total);
        std::sort(big.begin(), big.end(), [](const Big& a, const Big& b) { return a.e > b.e; });
        std::set<int> shown;
        for (const Big& b : big) {
          if (shown.size() >= 12) break;
          if (!shown.insert(b.v).second) continue;
          const int s = r.rig.vertex_segment[b.v];
          std::string corners;
          if (s >= 0)
            for (int k = 0; k < 3; ++k) {
              const int fk = r.rig.segments(s, k);
              corners += std::to_string(fk) + "(" + std::to_string(side[fv[fk]]) + ") ";
            }
          std::printf("  %6.2f mm  %-16s v %5d side %+d mouth %.1f mm  seg %d: %s\n", b.e,
                      d.names[b.frame].c_str(), b.v, side[b.v], mouth_dist[b.v], s,
                      corners.c_str());
        }
      }
      results.push_back(std::move(r));
    }
  }
  // Markdown: method x features, then the worst expressions of the default at 300 (or the
  // middle count).
  auto fmt = [](const ErrorStats& e) {
    char b[96];
    std::snprintf(b, sizeof b, "%.3f / %.3f / %.1f", e.mean_mm, e.p95_mm, e.max_mm);
    return std::string(b);
  };
  std::ostringstream md;
  if (!stamp.empty()) md << "Generated by `scripts/ict-table" << (as_skin ? " --as-skin" : "") << "` (" << stamp << ").\n\n";
  if (as_skin)
    md << "Each rig as its glTF skin plays it (`retarget --as skin`): negative weights dropped, "
          "at most 8 influences with the static root, renormalised.\n\n";
  md << "| method | influences/vertex (mean, max) |";
  for (int c : counts) md << " " << c << " features |";
  md << " seam ratio |\n|---|---|";
  for (size_t i = 0; i < counts.size(); ++i) md << "---|";
  md << "---|\n";
  const int ref = std::find(counts.begin(), counts.end(), 300) != counts.end() ? 300 : counts[0];
  for (const std::string& m : methods) {
    const Result* at_ref = nullptr;
    for (const Result& r : results)
      if (r.method == m && r.features == ref) at_ref = &r;
    char infl[64];
    std::snprintf(infl, sizeof infl, "%.1f, %d", at_ref ? at_ref->infl.mean : 0.0,
                  at_ref ? at_ref->infl.max : 0);
    md << "| `" << m << "`" << (m == kDefaultFitMethod ? " (default)" : "") << " | " << infl
       << " |";
    for (int c : counts)
      for (const Result& r : results)
        if (r.method == m && r.features == c) md << " " << fmt(r.stats) << " |";
    char seam[32];
    std::snprintf(seam, sizeof seam, "%.2f", at_ref ? at_ref->seam : 0.0);
    md << " " << seam << " |\n";
  }
  const Result* def = nullptr;
  for (const Result& r : results)
    if (r.method == kDefaultFitMethod && r.features == ref) def = &r;
  if (!def && !results.empty()) def = &results.front();
  if (def) {
    std::vector<ErrorStats> fr = def->report.frames;
    std::sort(fr.begin(), fr.end(),
              [](const ErrorStats& a, const ErrorStats& b) { return a.mean_mm > b.mean_mm; });
    md << "\nWorst " << worst << " expressions of `" << def->method << "` at " << def->features
       << " features (mean / p95 / max, mm):\n\n| expression | error |\n|---|---|\n";
    for (int i = 0; i < worst && i < static_cast<int>(fr.size()); ++i)
      md << "| " << fr[i].name << " | " << fmt(fr[i]) << " |\n";
    if (!heatmap.empty()) {
      const int w = def->report.worst_frame;
      const Motion motion = MotionFromMeshes(def->rig, d.expressions, d.names);
      Mesh shown = d.face;
      shown.V = def->rig.Apply(motion.frames[w] - def->rig.FeatureRestPositions());
      shown.C = HeatmapColors(def->report.worst_errors, 2.0, EvaluationMask(def->rig, all));
      Mesh truth = d.expressions[w];
      WriteImageAtomically(heatmap,
                           SideBySide({RenderPreview(shown), RenderPreview(truth)},
                                      {def->method + " " + d.names[w] + ", error 0-2 mm",
                                       d.names[w] + " (truth)"}));
    }
  }
  std::fputs(md.str().c_str(), stdout);
  if (!markdown.empty()) WriteTextFileAtomically(markdown, md.str());
  return 0;
}
