// The ICT actor retargeted onto characters of other topology (tests/retarget/other_targets.h):
// the MediaPipe canonical face (468 vertices) and the Lee Perry-Smith scan, landmarks detected
// on both (MediaPipe's also scored against the documented vertex table). No ground truth: end to end without error,
// the correspondence report (placed / unplaced), no flipped or degenerate segments, and the
// feature motion neither flipped nor rescaled, no vertex thrown far (a spike). Skips without ../shared/data.
#include <gtest/gtest.h>

#include <cstdio>

#include "tests/retarget/other_targets.h"

namespace facerig {
namespace {

using namespace facerig::testing;

struct Actor {
  Mesh mesh;
  Features features;
  Rig rig;
};

const Actor* GetActor() {
  static const Actor* actor = []() -> const Actor* {
    const IctData& d = LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
    if (!d.ok) return nullptr;
    const IctIdentityModes& m = LoadIctIdentityModes(d, FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
    if (!m.ok) return nullptr;
    auto* a = new Actor;
    a->mesh = IctIdentityFace(d, m, IctIdentityCoefficients(m, 0));
    a->features = IctActorFeatures(d, a->mesh, 300);
    FitOptions fo;  // the paper's rig, on which the spike bounds below were measured
    fo.method = "bezier2";
    a->rig = FitRig(a->mesh, a->features, nullptr, fo);
    return a;
  }();
  return actor;
}

const std::vector<std::string> kShapes = {"jawOpen", "mouthSmile_L+mouthSmile_R",
                                          "mouthPucker", "eyeBlink_L+eyeBlink_R"};

OtherRun RunAndCheck(const OtherTarget& t) {
  const Actor* a = GetActor();
  const IctData& d = LoadIctData(FACERIG_SHARED_DATA, FACERIG_TEST_TMP);
  FitOptions fo;
  fo.method = "bezier2";
  OtherRun r = RetargetOntoOther(d, a->mesh, a->features, a->rig, t, kShapes, fo);
  int normal = 0;
  for (const auto& why : r.corr.unplaced_reasons) normal += why == "normal";
  std::printf(
      "%s (%d vertices, %d landmarks %s): placed %d, unplaced %zu (normal %d; landmark "
      "features inner %d, jaw %d), winding reversed %d, similarity scale %.3f rms %.2f mm; "
      "segments: mapped actor %d (flipped %d, degenerate %d), target rig %d (flipped %d); "
      "feature motion ratio %.2f, cosine %.3f; jawOpen largest motion %.1f (actor %.1f) mm\n",
      t.name.c_str(), t.mesh.num_vertices(), t.landmarks_found, t.landmark_source.c_str(),
      r.corr.target_features.size(), r.corr.unplaced_ids.size(), normal,
      r.unplaced_inner_landmarks, r.unplaced_jaw_landmarks, r.corr.target_winding_reversed,
      r.corr.similarity.scale, r.corr.similarity_rms, r.segments.actor_segments,
      r.segments.mapped_flipped, r.segments.mapped_degenerate, r.segments.target_segments,
      r.segments.target_flipped, r.median_ratio, r.mean_cosine, r.max_target_disp[0],
      r.max_actor_disp[0]);
  // Valid output: target features on the target, a rig, finite frames of its size.
  EXPECT_NO_THROW(ValidateFeatures(r.corr.target_features, t.mesh, "target features"));
  EXPECT_NO_THROW(r.target_rig.Validate("target rig"));
  EXPECT_EQ(r.local_v.size(), kShapes.size());
  for (const RowMatrixX3d& V : r.local_v) {
    EXPECT_EQ(V.rows(), t.mesh.num_vertices());
    EXPECT_TRUE(V.allFinite());
  }
  // Nothing degenerate, nothing flipped; every landmark feature placed.
  EXPECT_EQ(r.segments.target_flipped, 0);
  EXPECT_EQ(r.unplaced_inner_landmarks, 0);
  EXPECT_EQ(r.unplaced_jaw_landmarks, 0);
  EXPECT_EQ(r.segments.mapped_degenerate, 0);
  EXPECT_EQ(r.segments.mapped_flipped, 0);
  EXPECT_GT(r.segments.actor_segments, 150);
  // The motion keeps its direction and size (about: the characters are of similar size).
  EXPECT_GT(r.mean_cosine, 0.9);
  EXPECT_GT(r.median_ratio, 0.7);
  EXPECT_LT(r.median_ratio, 1.4);
  // No spike: with the default `local` frame (smoothed similarity) no target vertex moves much
  // more than the actor's largest motion in any shape, nor much more than `direct` moves it
  // (the warp-Jacobian frame throws a MediaPipe lower-lip vertex 82.6 mm on jawOpen, where
  // the actor moves 42.0 and direct 41.6).
  for (size_t i = 0; i < kShapes.size(); ++i) {
    const double direct = (r.direct_v[i] - t.mesh.V).rowwise().norm().maxCoeff();
    EXPECT_LT(r.max_target_disp[i], 1.15 * r.max_actor_disp[i] + 0.5) << kShapes[i];
    EXPECT_LT(r.max_target_disp[i], 1.15 * direct + 0.5) << kShapes[i];
  }
  return r;
}

TEST(IctOnto, MediaPipeCanonicalFace) {
  OtherTarget t;
  if (!GetActor() || !LoadMediaPipeTarget(FACERIG_SHARED_DATA, &t))
    GTEST_SKIP() << "ICT-FaceKit or MediaPipe data not found under " FACERIG_SHARED_DATA;
  std::printf("MediaPipe: %d dlib68 points detected, against the vertex table mean %.2f mm "
              "(17..67: %.2f), max %.2f mm\n",
              t.landmarks_found, t.table_error_mean, t.table_error_inner_mean,
              t.table_error_max);
  EXPECT_EQ(t.landmarks_found, 68);
  EXPECT_LT(t.table_error_inner_mean, 5.0);
  EXPECT_LT(t.table_error_mean, 7.0);
  const OtherRun r = RunAndCheck(t);
  // The mask covers the face from brows to chin: actor features on the neck, the forehead top
  // and the ears find no surface ("distance"); every inner-face landmark feature is placed.
  EXPECT_GE(r.corr.target_features.size(), 135u);
  EXPECT_FALSE(r.corr.target_winding_reversed);
  EXPECT_LT(r.corr.similarity_rms, 10.0);
}

TEST(IctOnto, LeePerrySmithScan) {
  OtherTarget t;
  if (!GetActor() || !LoadLeePerrySmithTarget(FACERIG_SHARED_DATA, &t))
    GTEST_SKIP() << "ICT-FaceKit or Lee Perry-Smith data not found under " FACERIG_SHARED_DATA;
  EXPECT_NEAR(t.mm_per_unit, 100.0, 1e-9);  // decimetres
  EXPECT_GE(t.landmarks_found, 60);
  const OtherRun r = RunAndCheck(t);
  // The OBJ's faces wind clockwise (normals inward); correspond detects it. Without that,
  // 241 of 300 features were refused for "normal".
  EXPECT_TRUE(r.corr.target_winding_reversed);
  int normal = 0;
  for (const auto& why : r.corr.unplaced_reasons) normal += why == "normal";
  EXPECT_LE(normal, 10);
  EXPECT_GE(r.corr.target_features.size(), 260u);
  EXPECT_LT(r.corr.similarity_rms, 10.0);
}

}  // namespace
}  // namespace facerig
