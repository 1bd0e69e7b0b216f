// End to end on synthetic faces: actor = identity 0, target = identity 3 at another resolution
// (other topology); the truth is the same expression weights generated on the target.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/errors.h"
#include "retarget/correspond.h"
#include "retarget/transfer_motion.h"
#include "retarget_test_util.h"
#include "rig/fit_rig.h"

namespace facerig {
namespace {

using testing::SynthFeatures;
using testing::SynthOptions;
using testing::TruthLandmarks;

constexpr int kActorResolution = 6000;
constexpr int kTargetResolution = 9000;
constexpr int kFeatures = 300;

struct SynthSetup {
  Identity target_identity;
  SynthFace actor, target;
  Features actor_features;
  Correspondence corr;
  Rig target_rig;
  std::vector<ExpressionWeights> expressions;
  FeatureMotion motion;
  std::vector<RowMatrixX3d> truth;  // target vertex positions per expression
};

// `scale` shrinks the target about the origin (a smaller character: its truth is the scaled
// expression, since every expression is defined relative to the face's own size).
SynthSetup MakeSetup(double scale, const CorrespondOptions& co = {},
                     const Identity& target_identity = BuiltinIdentity(3)) {
  {
    const auto t0 = std::chrono::steady_clock::now();
    SynthSetup s;
    s.target_identity = target_identity;
    s.actor = GenerateSynthFace(BuiltinIdentity(0), {}, SynthOptions(kActorResolution));
    s.target = GenerateSynthFace(target_identity, {},
                                 SynthOptions(kTargetResolution));
    s.target.mesh.V *= scale;
    for (auto& l : s.target.landmarks) l.position *= scale;
    s.actor_features = SynthFeatures(s.actor, kFeatures);
    s.corr = Correspond(s.actor.mesh, s.actor_features, TruthLandmarks(s.actor), s.target.mesh,
                        TruthLandmarks(s.target), co);
    const auto t1 = std::chrono::steady_clock::now();
    // The transfer modes are compared on the paper's rig, where their ratios were measured.
    FitOptions fo;
    fo.method = "bezier2";
    s.target_rig = FitRig(s.target.mesh, s.corr.target_features, nullptr, fo);
    const auto t2 = std::chrono::steady_clock::now();
    s.expressions = {{{"jaw_open", 0.5}},
                     {{"smile_l", 1.0}, {"smile_r", 1.0}},
                     {{"pucker", 0.8}},
                     {{"brow_raise", 1.0}},
                     {{"blink_l", 1.0}},
                     {{"cheek_puff", 0.7}},
                     {{"mouth_left", 0.8}, {"sneer_r", 0.5}}};
    std::vector<Mesh> frames;
    std::vector<std::string> names;
    for (size_t e = 0; e < s.expressions.size(); ++e) {
      frames.push_back(
          MakeFace(BuiltinIdentity(0), s.expressions[e], SynthOptions(kActorResolution)));
      names.push_back("expr_" + std::to_string(e));
      s.truth.push_back(
          scale *
          MakeFace(target_identity, s.expressions[e],
                   SynthOptions(kTargetResolution))
              .V);
    }
    s.motion = MotionFromMeshes(s.actor_features, frames, names);
    const auto t3 = std::chrono::steady_clock::now();
    std::printf(
        "setup: correspond %.2f s, FitRig %.2f s (%d target vertices, %d features, "
        "method %s), expressions %.2f s\n",
        std::chrono::duration<double>(t1 - t0).count(),
        std::chrono::duration<double>(t2 - t1).count(), s.target.mesh.num_vertices(),
        s.target_rig.num_features(), s.target_rig.method.c_str(),
        std::chrono::duration<double>(t3 - t2).count());
    return s;
  }
}

const SynthSetup& GetSetup() {
  static const SynthSetup s = MakeSetup(1.0);
  return s;
}
const SynthSetup& GetNoIcpSetup() {
  static const SynthSetup s = [] {
    CorrespondOptions o;
    o.dense = false;
    o.icp_iterations = 0;
    return MakeSetup(1.0, o);
  }();
  return s;
}
const SynthSetup& GetSmallSetup() {
  static const SynthSetup s = MakeSetup(0.7);
  return s;
}

struct Errors {
  double mean = 0, p95 = 0, max_mean = 0, max = 0;
  double moving_mean = 0;  ///< over vertices the truth moves by more than 0.2 mm
};

// Mean vertex error (mm) per expression, averaged; p95 over all vertices of all expressions.
Errors Evaluate(const SynthSetup& s, const std::vector<RowMatrixX3d>& target_disp) {
  Errors e;
  std::vector<double> all;
  for (size_t f = 0; f < target_disp.size(); ++f) {
    const RowMatrixX3d V = s.target_rig.Apply(target_disp[f]);
    const Eigen::VectorXd err = (V - s.truth[f]).rowwise().norm();
    e.mean += err.mean() / target_disp.size();
    e.max_mean = std::max(e.max_mean, err.mean());
    e.max = std::max(e.max, err.maxCoeff());
    const Eigen::VectorXd moved = (s.truth[f] - s.target.mesh.V).rowwise().norm();
    double sum = 0;
    int n = 0;
    for (Eigen::Index v = 0; v < moved.size(); ++v)
      if (moved[v] > 0.2) sum += err[v], ++n;
    e.moving_mean += (n ? sum / n : 0.0) / target_disp.size();
    all.insert(all.end(), err.data(), err.data() + err.size());
  }
  std::sort(all.begin(), all.end());
  e.p95 = all[static_cast<size_t>(0.95 * (all.size() - 1))];
  return e;
}

TEST(RetargetSynth, CorrespondencePlacesAlmostEveryFeature) {
  const SynthSetup& s = GetSetup();
  std::printf("correspondence: %s\n", CorrespondenceReportJson(s.corr).c_str());
  EXPECT_GE(s.corr.target_features.size(), kFeatures - 2);
  EXPECT_LT(s.corr.mean_projection_distance, 1.0);
  EXPECT_LT(s.corr.similarity_rms, 15.0);
}

struct AllErrors {
  Errors neutral, oracle, direct, local, jacobian, neighbours;
};

Errors EvaluateTransfer(const SynthSetup& s, const TransferOptions& o) {
  return Evaluate(
      s, RetargetMotion(BuildFeatureTransfer(s.corr, s.actor.mesh, s.actor_features, s.target_rig, o),
                        s.motion, s.actor_features)
             .feature_displacements);
}

void PrintRow(const char* name, const Errors& e) {
  std::printf("  %-44s %.3f / %.3f / %.3f / %.3f / %.2f\n", name, e.mean, e.moving_mean, e.p95,
              e.max_mean, e.max);
}

AllErrors RunAll(const SynthSetup& s, const char* label) {
  // Oracle: the target's own feature displacements through its rig (the rig's limit).
  std::vector<RowMatrixX3d> oracle;
  for (const RowMatrixX3d& T : s.truth) {
    RowMatrixX3d d(s.target_rig.num_features(), 3);
    for (int k = 0; k < s.target_rig.num_features(); ++k)
      d.row(k) = T.row(s.target_rig.feature_vertices[k]) -
                 s.target.mesh.V.row(s.target_rig.feature_vertices[k]);
    oracle.push_back(d);
  }
  AllErrors e;
  e.oracle = Evaluate(s, oracle);
  TransferOptions direct, jac, nb;
  direct.mode = TransferMode::kDirect;
  jac.local_frame = LocalFrame::kWarpJacobian;
  nb.local_frame = LocalFrame::kNeighbourSimilarity;
  nb.neighbours = 12;
  e.direct = EvaluateTransfer(s, direct);
  e.local = EvaluateTransfer(s, TransferOptions{});
  e.jacobian = EvaluateTransfer(s, jac);
  e.neighbours = EvaluateTransfer(s, nb);
  // Doing nothing (the neutral target) for scale.
  std::vector<RowMatrixX3d> zero(s.truth.size(),
                                 RowMatrixX3d::Zero(s.target_rig.num_features(), 3));
  e.neutral = Evaluate(s, zero);
  std::printf(
      "%s: identity 0 (%d v) -> identity %s (%d v), %zu expressions; mean all vertices "
      "/ mean moving vertices / p95 all / worst-expression mean / max (mm):\n",
      label, s.actor.mesh.num_vertices(), s.target_identity.name.c_str(),
      s.target.mesh.num_vertices(),
      s.truth.size());
  const std::pair<const char*, const Errors*> rows[] = {
      {"neutral (no motion)", &e.neutral},
      {"oracle features", &e.oracle},
      {"direct", &e.direct},
      {"local (default: smoothed similarity)", &e.local},
      {"local (warp jacobian)", &e.jacobian},
      {"local (least-squares neighbours)", &e.neighbours}};
  for (const auto& [name, r] : rows) PrintRow(name, *r);
  // FACERIG_LOCAL_GRID=1: the kSmoothSimilarity settings of ict_retarget_table --grid too.
  if (const char* g = std::getenv("FACERIG_LOCAL_GRID"); g && *g == '1')
    for (const auto& [name, o] : testing::LocalVariantGrid())
      PrintRow(name.c_str(), EvaluateTransfer(s, o));
  return e;
}

TEST(RetargetSynth, LocalTransferMeetsToleranceOnAnotherIdentity) {
  const AllErrors e = RunAll(GetSetup(), "same scale");
  EXPECT_LT(e.local.mean, 0.5);  // the target over the whole face
  EXPECT_LT(e.local.moving_mean, 0.25 * e.neutral.moving_mean);
  EXPECT_LE(e.local.moving_mean, 1.1 * e.direct.moving_mean);
  // The default frame (smoothed similarity, measured 0.073) beats `direct` (0.083) and the
  // warp-Jacobian frame (0.085) on a target of the actor's proportions.
  EXPECT_LT(e.local.mean, 0.95 * e.direct.mean);
  EXPECT_LT(e.local.mean, e.jacobian.mean);
  EXPECT_LT(e.local.p95, e.direct.p95);
}

TEST(RetargetSynth, DenseRegistrationPlacesFeaturesOnTheSurface) {
  const SynthSetup& s = GetNoIcpSetup();
  std::printf("correspondence from the landmark warp alone: %s\n",
              CorrespondenceReportJson(s.corr).c_str());
  const AllErrors e = RunAll(s, "same scale, landmark warp alone");
  // The registered features lie on the target surface, closer than the landmark warp's.
  EXPECT_LT(GetSetup().corr.mean_projection_distance, 0.25);
  EXPECT_LT(GetSetup().corr.mean_projection_distance, 0.5 * s.corr.mean_projection_distance);
  EXPECT_GE(GetSetup().corr.target_features.size(), s.corr.target_features.size());
  EXPECT_LT(e.local.mean, 0.5);
}

TEST(RetargetSynth, LocalTransferScalesMotionForASmallerCharacter) {
  const AllErrors e = RunAll(GetSmallSetup(), "target scaled 0.7");
  EXPECT_LT(e.local.mean, 0.5);
  // Direct keeps the actor's (larger) motion; local scales it down.
  EXPECT_LT(e.local.moving_mean, 0.7 * e.direct.moving_mean);
  EXPECT_LT(e.neighbours.moving_mean, 0.7 * e.direct.moving_mean);
  // Measured 0.052 (oracle 0.034, warp-Jacobian frame 0.059, direct 0.205).
  EXPECT_LT(e.local.mean, 1.7 * e.oracle.mean);
  EXPECT_LT(e.local.mean, e.jacobian.mean);
}

// Other proportions: the synthetic expressions scale with the target's own mouth width, face
// height and eye opening, so a target whose features are not a uniformly scaled actor tests
// the local part of `local`.
TEST(RetargetSynth, LocalTransferOnOtherProportions) {
  std::vector<Identity> targets = {BuiltinIdentity(1), BuiltinIdentity(2), BuiltinIdentity(4)};
  // The reference face with a small mouth (40 instead of 50 mm wide: its mouth motion is 0.8
  // of the actor's, the rest unchanged).
  Identity small_mouth;
  small_mouth.name = "small_mouth";
  small_mouth.mouth_width = 40;
  targets.push_back(small_mouth);
  Identity big_mouth;
  big_mouth.name = "big_mouth";
  big_mouth.mouth_width = 62;
  targets.push_back(big_mouth);
  for (const Identity& id : targets) {
    const SynthSetup s = MakeSetup(1.0, {}, id);
    const AllErrors e = RunAll(s, "other proportions");
    EXPECT_LT(e.local.mean, 0.5) << id.name;
    EXPECT_LT(e.local.moving_mean, 0.3 * e.neutral.moving_mean) << id.name;
    // Never much worse than `direct` anywhere and no worse where it moves (measured: mean
    // 0.96 / 1.00 / 0.82 / 1.06 / 1.03 of direct, moving mean 0.98 / 0.99 / 0.95 / 0.97 / 0.99,
    // for narrow_long / broad_round / petite / small_mouth / big_mouth).
    EXPECT_LT(e.local.mean, 1.1 * e.direct.mean) << id.name;
    EXPECT_LT(e.local.moving_mean, 1.02 * e.direct.moving_mean) << id.name;
    EXPECT_LT(e.local.max, 1.05 * e.direct.max + 0.05) << id.name;
  }
}

// The default frame is a similarity whose scale cannot run away: the upper half of the
// placed target features is spread 3x about its centroid (a correspondence gone wrong there),
// and every map stays s_k R with s_k within 1.25x of the global spread-ratio scale, while the
// unsmoothed least-squares neighbourhood fit follows the stretch.
TEST(RetargetSynth, LocalScaleIsClampedAboutTheGlobalScale) {
  const SynthSetup& s = GetSetup();
  Correspondence c = s.corr;
  std::vector<int> upper;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < c.target_features.items.size(); ++i)
    if (c.target_features.items[i].position.y() > 20.0) {
      upper.push_back(static_cast<int>(i));
      centroid += c.target_features.items[i].position;
    }
  ASSERT_GT(upper.size(), 40u);
  centroid /= upper.size();
  for (int i : upper) {
    Eigen::Vector3d& p = c.target_features.items[i].position;
    p = centroid + 3.0 * (p - centroid);
  }
  // The global spread ratio over all placed features (what the clamp is relative to).
  Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
  const int n = static_cast<int>(c.actor_index.size());
  for (int i = 0; i < n; ++i) {
    ma += s.actor.mesh.V.row(s.actor_features.items[c.actor_index[i]].vertex).transpose();
    mt += c.target_features.items[i].position;
  }
  ma /= n, mt /= n;
  double va = 0, vt = 0;
  for (int i = 0; i < n; ++i) {
    va += (s.actor.mesh.V.row(s.actor_features.items[c.actor_index[i]].vertex).transpose() - ma)
              .squaredNorm();
    vt += (c.target_features.items[i].position - mt).squaredNorm();
  }
  const double sg = std::sqrt(vt / va);
  const FeatureTransfer t =
      BuildFeatureTransfer(c, s.actor.mesh, s.actor_features, s.target_rig);
  TransferOptions nb;
  nb.local_frame = LocalFrame::kNeighbourSimilarity;
  const FeatureTransfer tn =
      BuildFeatureTransfer(c, s.actor.mesh, s.actor_features, s.target_rig, nb);
  double smin = 1e9, smax = 0, nb_max = 0;
  for (int k = 0; k < t.num_target_features(); ++k) {
    if (t.actor_index[k] < 0) continue;
    const Eigen::Matrix3d& M = t.maps[k];
    const double sk = std::cbrt(M.determinant());
    // A similarity with the correspondence's rotation.
    EXPECT_LT((M - sk * c.similarity.rotation).cwiseAbs().maxCoeff(), 1e-9 * sk) << k;
    smin = std::min(smin, sk), smax = std::max(smax, sk);
    nb_max = std::max(nb_max, std::cbrt(tn.maps[k].determinant()));
  }
  std::printf("clamp: global scale %.3f, default scales %.3f..%.3f, least-squares "
              "neighbourhoods up to %.3f\n", sg, smin, smax, nb_max);
  EXPECT_GE(smin, sg / 1.25 - 1e-9);
  EXPECT_LE(smax, sg * 1.25 + 1e-9);
  EXPECT_NEAR(smax, sg * 1.25, 1e-9);  // the stretched half hits the clamp
  EXPECT_GT(nb_max, 1.5 * sg);         // ... which the unclamped fit follows
  TransferOptions bad;
  bad.max_scale_ratio = 0.9;
  EXPECT_THROW(BuildFeatureTransfer(c, s.actor.mesh, s.actor_features, s.target_rig, bad),
               InvalidInput);
}

}  // namespace
}  // namespace facerig
