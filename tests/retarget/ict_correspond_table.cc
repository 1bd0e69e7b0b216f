// ict_correspond_table: `correspond` on the ICT-FaceKit identity pairs of
// tests/retarget/ict_correspond.h, scored against the true correspondence (the shared vertex
// numbering), with the dense registration and with the feature-only ICP, as markdown rows.
// Run by scripts/ict-correspond-table; not part of ctest (IctCorrespond.* asserts the bounds).
#include <cstdio>
#include <sstream>
#include <string>

#include "core/atomic_file.h"
#include "tests/retarget/ict_correspond.h"

using namespace facerig;
using namespace facerig::testing;

int main(int argc, char** argv) {
  int features = 300;
  std::string markdown, dump;
  CorrespondOptions base;
  bool only_dense = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--features" && i + 1 < argc) features = std::stoi(argv[++i]);
    else if (a == "--markdown" && i + 1 < argc) markdown = argv[++i];
    else if (a == "--dump" && i + 1 < argc) dump = argv[++i];  // per-feature CSV, dense rows
    else if (a == "--dense-only") only_dense = true;
    else if (a == "--set" && i + 1 < argc) {  // a registration option, name=value
      const std::string kv = argv[++i];
      const std::string k = kv.substr(0, kv.find('='));
      const double v = std::stod(kv.substr(kv.find('=') + 1));
      RegisterOptions& r = base.registration;
      if (k == "stiffness_start") r.stiffness_start = v;
      else if (k == "stiffness_end") r.stiffness_end = v;
      else if (k == "stiffness_steps") r.stiffness_steps = static_cast<int>(v);
      else if (k == "iterations_per_step") r.iterations_per_step = static_cast<int>(v);
      else if (k == "landmark_weight") r.landmark_weight = v;
      else if (k == "symmetric_weight") r.symmetric_weight = v;
      else if (k == "tangential_weight") r.tangential_weight = v;
      else if (k == "max_normal_angle_deg") r.max_normal_angle_deg = v;
      else if (k == "max_distance") r.max_distance = v;
      else if (k == "match_borders") r.match_borders = v != 0;
      else if (k == "reject_border") r.reject_border = v != 0;
      else if (k == "landmark_regularization") base.landmark_regularization = v;
      else { std::fprintf(stderr, "unknown option %s\n", k.c_str()); return 2; }
    }
    else {
      std::fprintf(stderr, "usage: ict_correspond_table [--features 300] [--markdown F.md]\n");
      return 2;
    }
  }
  const IctData& d = LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
  const IctIdentityModes& m = LoadIctIdentityModes(d, FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
  if (!d.ok || !m.ok) {
    std::fprintf(stderr, "ICT-FaceKit data (with identities) not found under %s\n",
                 FACERIG_SHARED_DATA);
    return 1;
  }
  std::ostringstream md;
  md << "| pair (actor, target seed, spread) | method | placed | whole mean / p95 / max mm "
        "| front mean / p95 mm | residual mean / p95 mm | s |\n|---|---|---|---|---|---|---|\n";
  for (const IctPair& p : IctCorrespondPairs()) {
    for (bool dense : {false, true}) {
      if (only_dense && !dense) continue;
      CorrespondOptions o = base;
      o.dense = dense;
      const IctCorrespondScore s = ScoreIctPair(d, m, p, features, o);
      char row[512];
      std::snprintf(row, sizeof row,
                    "| %u, %u, %.0fx | %s | %d / %d | %.2f / %.2f / %.1f | %.2f / %.2f (%d/%d) "
                    "| %.3f / %.3f | %.2f |\n",
                    p.actor_seed, p.target_seed, p.spread, dense ? "dense" : "feature ICP",
                    s.whole.placed, s.whole.count, s.whole.mean, s.whole.p95, s.whole.max,
                    s.front.mean, s.front.p95, s.front.placed, s.front.count,
                    s.corr.residual_mean, s.corr.residual_p95, s.seconds);
      md << row;
      if (!dump.empty() && dense) {
        std::FILE* f = std::fopen(dump.c_str(), "a");
        for (size_t k = 0; k < s.errors.size(); ++k) {
          const int v = s.actor_features.items[s.corr.actor_index[k]].vertex;
          const int vt = s.corr.target_features.items[k].vertex;
          const Eigen::Vector3d e = s.target.V.row(vt) - s.target.V.row(v);
          std::fprintf(f, "%u,%u,%d,%.2f,%.2f,%.2f,%.3f,%.3f,placed,%.2f,%.2f,%.2f\n",
                       p.actor_seed, p.target_seed, v, d.face.V(v, 0), d.face.V(v, 1),
                       d.face.V(v, 2), s.errors[k], s.corr.registration.residual[v], e.x(),
                       e.y(), e.z());
        }
        for (size_t k = 0; k < s.corr.unplaced_ids.size(); ++k) {
          int v = -1;
          for (const Feature& ft : s.actor_features.items)
            if (ft.id == s.corr.unplaced_ids[k]) v = ft.vertex;
          std::fprintf(f, "%u,%u,%d,%.2f,%.2f,%.2f,0,%.3f,%s\n", p.actor_seed, p.target_seed, v,
                       d.face.V(v, 0), d.face.V(v, 1), d.face.V(v, 2),
                       s.corr.registration.residual[v], s.corr.unplaced_reasons[k].c_str());
        }
        std::fclose(f);
      }
      std::fputs(row, stdout);
      std::fflush(stdout);
    }
  }
  if (!markdown.empty()) WriteTextFileAtomically(markdown, md.str());
  return 0;
}
