// ICT-FaceKit identity -> identity retargeting: actor = one identity, target =
// another, both built from the 100 identity modes of ../shared/data/ict-facekit on the face
// area (vertices 0..9408, cm -> mm). ICT expression deltas are the same on every identity, so
// the truth for each of the 57 shapes at weight 1 is the target neutral + that delta.
//
// The pipeline is the one a user runs (facerig sample / fit / correspond / fit / retarget):
//   actor: features by geodesic FPS seeded with the 68 Multi-PIE landmark vertices, rig fitted;
//   correspond: Correspond() with the 68 landmarks given on both faces (the
//     --source-landmarks / --target-landmarks equivalent; named dlib68_00..67) -- the
//     similarity + thin-plate warp + ICP + projection, never the shared vertex numbering;
//   target: rig fitted on the corresponded features;
//   motion: the actor's feature vertices on each actor expression (MotionFromMeshes);
//   transfer: BuildFeatureTransfer / RetargetMotion, `direct` and `local`, then eq. (6).
// The shared topology is used only to score: errors at every target face-area vertex against
// the truth, and (diagnostic) how far each placed feature lies from the vertex with the actor
// feature's index on the target.
// Shared by test_retarget (IctRetarget.*) and the ict_retarget_table tool.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <Eigen/SVD>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh.h"
#include "landmarks/landmarks_io.h"
#include "landmarks/sample_features.h"
#include "retarget/correspond.h"
#include "retarget/transfer_motion.h"
#include "rig/fit_rig.h"
#include "tests/extract_archive.h"
#include "tests/retarget/retarget_test_util.h"
#include "tests/rig/ict_data.h"

namespace facerig::testing {

struct IctIdentityModes {
  bool ok = false;
  /// identity_i - generic neutral on the face area (#9409 by 3, mm), i = 0..99.
  std::vector<RowMatrixX3d> modes;
  /// sample_identity_coeffs.json's identity coefficients restricted to the modes present.
  std::vector<double> sample;
};

/// Loads (once) the identity modes; `ok` false when the data is absent.
inline const IctIdentityModes& LoadIctIdentityModes(const IctData& d,
                                                    const std::string& shared_data,
                                                    const std::string& tmp) {
  namespace fs = std::filesystem;
  static const IctIdentityModes modes = [&] {
    IctIdentityModes m;
    const fs::path root = fs::path(shared_data) / "ict-facekit";
    if (!d.ok || !fs::exists(root / "identities.tar.xz")) return m;
    const fs::path dir = fs::path(tmp) / "ict_identities";
    if (!ExtractArchiveOnce((root / "identities.tar.xz").string(), dir.string())) return m;
    for (const fs::path& f : SortedObjFiles(dir)) {
      RowMatrixX3d V;
      ParseIctObj(f.string(), kIctFaceVertices, &V, nullptr);
      if (V.rows() != kIctFaceVertices) return m;
      m.modes.push_back(V - d.face.V);
    }
    const nlohmann::json j =
        nlohmann::json::parse(ReadFileToString((root / "sample_identity_coeffs.json").string()));
    for (const auto& c : j.at("identity_coefficients")) m.sample.push_back(c.get<double>());
    m.sample.resize(std::min(m.sample.size(), m.modes.size()));
    m.ok = m.modes.size() == 100 && m.sample.size() == 100;
    return m;
  }();
  return modes;
}

/// Identity coefficients "drawn as in sample_identity_coeffs.json": the sample's coefficients
/// shrink with the mode index (|a_i| ~ 0.7 for the first modes, ~0.05 past 80), so mode i is
/// drawn N(0, s_i^2) with s_i the RMS of the sample's coefficients over modes i-5..i+5.
/// seed 0 returns the sample's own coefficients.
inline std::vector<double> IctIdentityCoefficients(const IctIdentityModes& m, unsigned seed) {
  const int n = static_cast<int>(m.sample.size());
  if (seed == 0) return m.sample;
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 1.0);
  std::vector<double> c(n);
  for (int i = 0; i < n; ++i) {
    double ss = 0.0;
    int k = 0;
    for (int j = std::max(0, i - 5); j <= std::min(n - 1, i + 5); ++j) ss += m.sample[j] * m.sample[j], ++k;
    c[i] = std::sqrt(ss / k) * nd(rng);
  }
  return c;
}

/// Identity coefficients drawn as IctIdentityCoefficients, times `spread`, clamped to
/// +-2 of the per-mode spread.
inline std::vector<double> IctPairCoefficients(const IctIdentityModes& m, unsigned seed,
                                               double spread) {
  std::vector<double> c = IctIdentityCoefficients(m, seed);
  if (spread == 1.0) return c;
  const int n = static_cast<int>(m.sample.size());
  for (int i = 0; i < n; ++i) {
    double ss = 0.0;
    int k = 0;
    for (int j = std::max(0, i - 5); j <= std::min(n - 1, i + 5); ++j)
      ss += m.sample[j] * m.sample[j], ++k;
    const double s = std::sqrt(ss / k);
    c[i] = std::clamp(spread * c[i], -2.0 * s, 2.0 * s);
  }
  return c;
}

/// The face-area mesh of identity `coeffs` (generic neutral + sum a_i mode_i).
inline Mesh IctIdentityFace(const IctData& d, const IctIdentityModes& m,
                            const std::vector<double>& coeffs) {
  Mesh face = d.face;
  for (size_t i = 0; i < coeffs.size() && i < m.modes.size(); ++i) face.V += coeffs[i] * m.modes[i];
  return face;
}

/// The 68 Multi-PIE landmark vertices of an ICT-topology mesh as a landmark set named
/// dlib68_00..67 (what `facerig landmarks` names the 68 points), i.e. a landmarks.json a
/// user would pass with --source-landmarks / --target-landmarks.
inline LandmarkSet IctLandmarkSet(const Mesh& mesh, const std::vector<int>& lm68) {
  std::vector<Landmark> lms;
  for (size_t k = 0; k < lm68.size(); ++k) {
    Landmark l;
    char name[16];
    std::snprintf(name, sizeof name, "dlib68_%02d", static_cast<int>(k));
    l.name = name;
    l.vertex = lm68[k];
    l.position = mesh.V.row(lm68[k]).transpose();
    l.confidence = 1.0;
    l.cue = "given";
    lms.push_back(l);
  }
  return MakeLandmarkSet(mesh, lms);
}

/// The actor's features: geodesic FPS seeded with the 68 landmark vertices (named
/// dlib68_00..67), `count` in all (`facerig sample --count N`).
inline Features IctActorFeatures(const IctData& d, const Mesh& actor, int count) {
  SampleFeaturesOptions so;
  so.count = count;
  std::vector<std::string> seed_names;
  for (size_t k = 0; k < d.landmarks.size(); ++k) {
    char name[16];
    std::snprintf(name, sizeof name, "dlib68_%02d", static_cast<int>(k));
    seed_names.push_back(name);
  }
  return SampleFeatures(actor, d.landmarks, seed_names, {}, so);
}

/// The actor's expression `name` (an ICT shape, or several joined by '+', each at weight 1).
inline Mesh IctActorExpression(const IctData& d, const Mesh& actor, const std::string& name) {
  Mesh a = actor;
  size_t start = 0;
  while (start <= name.size()) {
    const size_t plus = name.find('+', start);
    const std::string one = name.substr(start, plus == std::string::npos ? std::string::npos
                                                                          : plus - start);
    const auto it = std::find(d.names.begin(), d.names.end(), one);
    if (it == d.names.end()) throw InvalidInput("no ICT expression '" + one + "'");
    a.V += d.expressions[it - d.names.begin()].V - d.face.V;
    if (plus == std::string::npos) break;
    start = plus + 1;
  }
  return a;
}

struct IctRetargetOptions {
  int features = 300;
  std::string method = kDefaultFitMethod;
  /// Identity coefficient seeds (0 = sample_identity_coeffs.json itself).
  unsigned actor_seed = 0;
  unsigned target_seed = 1;
  /// Expression names to run (empty: all 57).
  std::vector<std::string> shapes;
  /// More `local` variants scored next to the default (label, options).
  std::vector<std::pair<std::string, TransferOptions>> variants = DefaultLocalVariants();
  /// Replace the placed features by the true correspondence (the actor features' vertices on
  /// the target): the same rigs and transfer given the truth, for comparison.
  bool true_correspondence = false;
  /// Identity coefficient spread (1 = the sample's; IctPairCoefficients).
  double spread = 1.0;
};

struct ShapeError {
  std::string name;
  double mean = 0, p95 = 0, max = 0;
  double mean_non_feature = 0;  ///< the same mean with the target's feature vertices left out
};

struct TransferRow {
  std::string label;
  std::vector<ShapeError> shapes;
  ShapeError pooled;  ///< over every shape and vertex
};

struct IctRetargetResult {
  Mesh actor, target;
  Features actor_features;
  Rig actor_rig, target_rig;
  Correspondence corr;
  /// Placed feature -> vertex with the actor feature's index on the target (scoring only).
  double placement_mean_mm = 0, placement_max_mm = 0;
  /// The actor's own rig on its own expressions (mean over face vertices, features included).
  double actor_rig_mean_mm = 0;
  std::vector<std::string> names;
  std::vector<RowMatrixX3d> truth;              ///< target positions per shape
  std::vector<RowMatrixX3d> direct_v, local_v;  ///< retargeted target positions per shape
  TransferRow zero, oracle, direct, local;
  std::vector<TransferRow> variants;  ///< per IctRetargetOptions::variants (scored, not kept)
  /// The default `local` maps: singular values' median / max over features, and the largest
  /// ratio of largest to smallest singular value.
  double jacobian_sv_median = 0, jacobian_sv_max = 0, jacobian_condition_max = 0;
  double seconds_actor = 0, seconds_correspond = 0, seconds_target = 0, seconds_transfer = 0;
};

inline ShapeError ScoreShape(const std::string& name, const RowMatrixX3d& V,
                             const RowMatrixX3d& truth, const std::vector<bool>& is_feature,
                             std::vector<double>* pooled) {
  ShapeError e;
  e.name = name;
  const Eigen::VectorXd err = (V - truth).rowwise().norm();
  std::vector<double> s(err.data(), err.data() + err.size());
  if (pooled) pooled->insert(pooled->end(), s.begin(), s.end());
  e.mean = err.mean();
  e.max = err.maxCoeff();
  double nf = 0;
  int n = 0;
  for (int v = 0; v < err.size(); ++v)
    if (!is_feature[v]) nf += err[v], ++n;
  e.mean_non_feature = n ? nf / n : 0.0;
  std::sort(s.begin(), s.end());
  e.p95 = s[static_cast<size_t>(0.95 * (s.size() - 1))];
  return e;
}

inline TransferRow ScoreRow(const std::string& label, const std::vector<RowMatrixX3d>& V,
                            const IctRetargetResult& r) {
  std::vector<bool> is_feature(r.target.num_vertices(), false);
  for (int v : r.target_rig.feature_vertices) is_feature[v] = true;
  TransferRow row;
  row.label = label;
  std::vector<double> pooled;
  double nf = 0;
  for (size_t i = 0; i < V.size(); ++i) {
    row.shapes.push_back(ScoreShape(r.names[i], V[i], r.truth[i], is_feature, &pooled));
    nf += row.shapes.back().mean_non_feature / V.size();
  }
  row.pooled.name = "pooled";
  if (!pooled.empty()) {
    double sum = 0;
    for (double x : pooled) sum += x;
    row.pooled.mean = sum / pooled.size();
    row.pooled.max = *std::max_element(pooled.begin(), pooled.end());
    std::sort(pooled.begin(), pooled.end());
    row.pooled.p95 = pooled[static_cast<size_t>(0.95 * (pooled.size() - 1))];
    row.pooled.mean_non_feature = nf;
  }
  return row;
}

/// The whole identity -> identity run. Throws what the stages throw.
inline IctRetargetResult RunIctRetarget(const IctData& d, const IctIdentityModes& m,
                                        const IctRetargetOptions& o) {
  using clock = std::chrono::steady_clock;
  auto secs = [](clock::time_point a, clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  };
  IctRetargetResult r;
  r.actor = IctIdentityFace(d, m, IctPairCoefficients(m, o.actor_seed, o.spread));
  r.target = IctIdentityFace(d, m, IctPairCoefficients(m, o.target_seed, o.spread));
  std::vector<int> picked;
  for (size_t i = 0; i < d.names.size(); ++i)
    if (o.shapes.empty() ||
        std::find(o.shapes.begin(), o.shapes.end(), d.names[i]) != o.shapes.end())
      picked.push_back(static_cast<int>(i));
  // Actor: sample -> fit (as `facerig sample --count N` + `facerig fit`).
  const auto t0 = clock::now();
  r.actor_features = IctActorFeatures(d, r.actor, o.features);
  FitOptions fo;
  fo.method = o.method;
  r.actor_rig = FitRig(r.actor, r.actor_features, nullptr, fo);
  const auto t1 = clock::now();
  // Correspond with the 68 landmarks given on both faces.
  r.corr = Correspond(r.actor, r.actor_features, IctLandmarkSet(r.actor, d.landmarks), r.target,
                      IctLandmarkSet(r.target, d.landmarks));
  if (o.true_correspondence) {
    r.corr.target_features.items.clear();
    r.corr.actor_index.clear();
    r.corr.unplaced_ids.clear();
    r.corr.unplaced_reasons.clear();
    for (int k = 0; k < r.actor_features.size(); ++k) {
      Feature t = r.actor_features.items[k];
      t.position = r.target.V.row(t.vertex).transpose();
      r.corr.target_features.items.push_back(t);
      r.corr.actor_index.push_back(k);
    }
  }
  const auto t2 = clock::now();
  r.target_rig = FitRig(r.target, r.corr.target_features, nullptr, fo);
  const auto t3 = clock::now();
  {
    double sum = 0;
    for (size_t k = 0; k < r.corr.actor_index.size(); ++k) {
      const int va = r.actor_features.items[r.corr.actor_index[k]].vertex;
      const int vt = r.corr.target_features.items[k].vertex;
      const double e = (r.target.V.row(vt) - r.target.V.row(va)).norm();
      sum += e;
      r.placement_max_mm = std::max(r.placement_max_mm, e);
    }
    r.placement_mean_mm = r.corr.actor_index.empty() ? 0.0 : sum / r.corr.actor_index.size();
  }
  // Actor expressions and the target truth (the same delta on the target neutral).
  std::vector<Mesh> actor_frames;
  for (int i : picked) {
    const RowMatrixX3d delta = d.expressions[i].V - d.face.V;
    Mesh a = r.actor;
    a.V += delta;
    actor_frames.push_back(std::move(a));
    r.truth.push_back(r.target.V + delta);
    r.names.push_back(d.names[i]);
  }
  {
    double s = 0;
    const RowMatrixX3d rest = r.actor_rig.FeatureRestPositions();
    for (const Mesh& a : actor_frames) {
      RowMatrixX3d disp(r.actor_rig.num_features(), 3);
      for (int k = 0; k < r.actor_rig.num_features(); ++k)
        disp.row(k) = a.V.row(r.actor_rig.feature_vertices[k]) - rest.row(k);
      s += (r.actor_rig.Apply(disp) - a.V).rowwise().norm().mean() / actor_frames.size();
    }
    r.actor_rig_mean_mm = s;
  }
  const FeatureMotion motion = MotionFromMeshes(r.actor_features, actor_frames, r.names);
  const auto t4 = clock::now();
  TransferOptions direct;
  direct.mode = TransferMode::kDirect;
  std::vector<TransferOptions> modes = {direct, TransferOptions{}};
  for (const auto& v : o.variants) modes.push_back(v.second);
  for (size_t t = 0; t < modes.size(); ++t) {
    std::vector<RowMatrixX3d> variant_v;
    std::vector<RowMatrixX3d>* out = t == 0 ? &r.direct_v : t == 1 ? &r.local_v : &variant_v;
    const FeatureTransfer ft =
        BuildFeatureTransfer(r.corr, r.actor, r.actor_features, r.target_rig, modes[t]);
    const RetargetResult rr = RetargetMotion(ft, motion, r.actor_features);
    for (const RowMatrixX3d& fd : rr.feature_displacements)
      out->push_back(r.target_rig.Apply(fd));
    if (t >= 2) r.variants.push_back(ScoreRow(o.variants[t - 2].first, variant_v, r));
    if (t == 1) {
      std::vector<double> sv;
      for (const Eigen::Matrix3d& M : ft.maps) {
        const Eigen::Vector3d s = Eigen::JacobiSVD<Eigen::Matrix3d>(M).singularValues();
        if (s[0] <= 0) continue;
        sv.insert(sv.end(), {s[0], s[1], s[2]});
        r.jacobian_condition_max =
            std::max(r.jacobian_condition_max, s[2] > 0 ? s[0] / s[2] : 1e300);
      }
      if (!sv.empty()) {
        std::sort(sv.begin(), sv.end());
        r.jacobian_sv_median = sv[sv.size() / 2];
        r.jacobian_sv_max = sv.back();
      }
    }
  }
  const auto t5 = clock::now();
  r.seconds_actor = secs(t0, t1);
  r.seconds_correspond = secs(t1, t2);
  r.seconds_target = secs(t2, t3);
  r.seconds_transfer = secs(t4, t5);
  // The rows.
  std::vector<RowMatrixX3d> zero(r.truth.size(), r.target.V), oracle;
  for (const RowMatrixX3d& T : r.truth) {
    RowMatrixX3d fd(r.target_rig.num_features(), 3);
    for (int k = 0; k < r.target_rig.num_features(); ++k) {
      const int v = r.target_rig.feature_vertices[k];
      fd.row(k) = T.row(v) - r.target.V.row(v);
    }
    oracle.push_back(r.target_rig.Apply(fd));
  }
  r.zero = ScoreRow("no motion (target neutral)", zero, r);
  r.oracle = ScoreRow("target's own feature motion (the rig's limit)", oracle, r);
  r.direct = ScoreRow("`direct`", r.direct_v, r);
  r.local = ScoreRow("`local` (default)", r.local_v, r);
  return r;
}

}  // namespace facerig::testing
