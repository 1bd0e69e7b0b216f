// Tests of the automatic fiducials: curvature, face frame, the landmark file, the preview, and
// accuracy on synthetic faces (fixtures/synthface.h) and on ICT-FaceKit (real data).
#include <gtest/gtest.h>

#include "tests/extract_archive.h"
#include "tests/landmarks/fiducial_data.h"

#include <Eigen/Geometry>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "core/errors.h"
#include "core/landmark_names.h"
#include "core/mesh_io.h"
#include "fixtures/synthface.h"
#include "landmarks/colour_cues.h"
#include "landmarks/curvature.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/dlib_landmarks.h"
#include "landmarks/face_frame.h"
#include "landmarks/landmarks_io.h"
#include "landmarks/preview.h"
#include "tests/retarget/other_targets.h"
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace facerig {
namespace {

namespace fs = std::filesystem;
using namespace facerig::testing;

std::string TmpDir() {
  const std::string d = std::string(FACERIG_TEST_TMP) + "/landmarks";
  fs::create_directories(d);
  return d;
}

Mesh Sphere(double radius, int n_theta, int n_phi) {
  Mesh m;
  m.V.resize(n_theta * n_phi + 2, 3);
  m.V.row(0) << 0, 0, radius;
  m.V.row(1) << 0, 0, -radius;
  for (int i = 0; i < n_theta; ++i)
    for (int j = 0; j < n_phi; ++j) {
      const double th = M_PI * (i + 1) / (n_theta + 1), ph = 2 * M_PI * j / n_phi;
      m.V.row(2 + i * n_phi + j) << radius * std::sin(th) * std::cos(ph),
          radius * std::sin(th) * std::sin(ph), radius * std::cos(th);
    }
  std::vector<Eigen::Vector3i> f;
  auto id = [&](int i, int j) { return 2 + i * n_phi + (j % n_phi); };
  for (int j = 0; j < n_phi; ++j) {
    f.emplace_back(0, id(0, j), id(0, j + 1));
    f.emplace_back(1, id(n_theta - 1, j + 1), id(n_theta - 1, j));
  }
  for (int i = 0; i + 1 < n_theta; ++i)
    for (int j = 0; j < n_phi; ++j) {
      f.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  m.F.resize(f.size(), 3);
  for (size_t k = 0; k < f.size(); ++k) m.F.row(k) = f[k].transpose();
  // Orientation: make normals point outward.
  UpdateNormals(m);
  if (m.N.row(0).dot(m.V.row(0)) < 0) {
    m.F.col(1).swap(m.F.col(2));
    UpdateNormals(m);
  }
  return m;
}

TEST(Landmarks, DefaultsAreValid) {
  EXPECT_TRUE(CurvatureOptions().Check());
  EXPECT_TRUE(FaceFrameOptions().Check());
  EXPECT_TRUE(DlibLandmarksOptions().Check());
  EXPECT_TRUE(DetectLandmarksOptions().Check());
  EXPECT_TRUE(LandmarkPreviewOptions().Check());
  CurvatureOptions c;
  c.radius_mm = -1;
  EXPECT_FALSE(c.Check());
  DlibLandmarksOptions d;
  d.image_size = 10;
  EXPECT_FALSE(d.Check());
  DetectLandmarksOptions o;
  o.curvature_radius_mm = 0;
  EXPECT_FALSE(o.Check());
  EXPECT_THROW(DetectLandmarks(Sphere(80, 30, 60), o), InvalidInput);
}

TEST(Curvature, SphereIsACapOfCurvatureOneOverR) {
  const Mesh m = Sphere(20.0, 60, 120);
  CurvatureOptions o;
  o.radius_mm = 4.0;
  const Curvature c = ComputeCurvature(m, o);
  double max_err = 0.0, min_si = 1.0;
  for (int i = 0; i < m.num_vertices(); ++i) {
    max_err = std::max({max_err, std::abs(c.k1[i] - 0.05), std::abs(c.k2[i] - 0.05)});
    min_si = std::min(min_si, c.shape_index[i]);
  }
  EXPECT_LT(max_err, 0.05 * 0.05);  // 5 % of 1/R
  EXPECT_GT(min_si, 0.95);
  // Flipped orientation: a cup.
  Mesh inv = m;
  inv.F.col(1).swap(inv.F.col(2));
  inv.N.resize(0, 3);
  const Curvature ci = ComputeCurvature(inv, o);
  EXPECT_NEAR(ci.shape_index[10], -1.0, 0.05);
  // Units: the same sphere in cm gives the same curvature in 1/mm.
  Mesh cm = m;
  cm.V /= 10.0;
  o.mm_per_unit = 10.0;
  const Curvature cc = ComputeCurvature(cm, o);
  EXPECT_NEAR(cc.k1[100], c.k1[100], 1e-9);
  EXPECT_THROW(ComputeCurvature(Mesh(), CurvatureOptions()), InvalidInput);
}

TEST(Curvature, CylinderIsARidge) {
  // Open cylinder of radius 10 mm along z.
  Mesh m;
  const int na = 120, nz = 60;
  m.V.resize(na * nz, 3);
  for (int k = 0; k < nz; ++k)
    for (int a = 0; a < na; ++a)
      m.V.row(k * na + a) << 10 * std::cos(2 * M_PI * a / na), 10 * std::sin(2 * M_PI * a / na),
          k * 0.5;
  std::vector<Eigen::Vector3i> f;
  for (int k = 0; k + 1 < nz; ++k)
    for (int a = 0; a < na; ++a) {
      const int i = k * na + a, j = k * na + (a + 1) % na;
      f.emplace_back(i, j, j + na);
      f.emplace_back(i, j + na, i + na);
    }
  m.F.resize(f.size(), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(i) = f[i].transpose();
  UpdateNormals(m);
  const int v = (nz / 2) * na + 7;
  if (m.N.row(v).dot(Eigen::Vector3d(m.V(v, 0), m.V(v, 1), 0)) < 0) {
    m.F.col(1).swap(m.F.col(2));
    UpdateNormals(m);
  }
  CurvatureOptions o;
  o.radius_mm = 3.0;
  const std::vector<int> subset = {v};
  const Curvature c = ComputeCurvature(m, o, &subset);
  EXPECT_NEAR(c.k1[v], 0.1, 0.005);
  EXPECT_NEAR(c.k2[v], 0.0, 0.005);
  EXPECT_NEAR(c.shape_index[v], 0.5, 0.03);
  EXPECT_TRUE(std::isnan(c.k1[0]));
}

// ---------------------------------------------------------------------------------------------
// Synthetic faces.


TEST(FaceFrame, RecoversPoseAndUnitsOfSyntheticFaces) {
  std::mt19937 rng(7);
  SynthFaceOptions so;
  so.resolution = 20000;
  so.texture_size = 0;
  double worst_lateral = 0.0;
  for (int id = 0; id < NumBuiltinIdentities(); ++id) {
    const SynthFace face = GenerateSynthFace(BuiltinIdentity(id), {}, so);
    // Trial 2: one eye closed, a one-sided expression that moves the nose tip's vertex
    // choice (identity 2: the tip vertex 1.9 mm off the midline).
    const SynthFace blink = GenerateSynthFace(BuiltinIdentity(id), {{"blink_r", 1.0}}, so);
    for (int trial = 0; trial < 3; ++trial) {
      const Pose p = trial == 0 && id == 3
                         ? Pose{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 1.0}
                         : RandomPose(rng);
      const Mesh m = ApplyPose(trial == 2 ? blink.mesh : face.mesh, p, 0.1, rng);
      const FaceFrame fr = EstimateFaceFrame(m);
      EXPECT_DOUBLE_EQ(fr.mm_per_unit, p.mm_per_unit);
      const double fwd = std::acos(std::clamp(fr.forward.dot(p.R.col(2)), -1.0, 1.0)) * 180 / M_PI;
      const double up = std::acos(std::clamp(fr.up.dot(p.R.col(1)), -1.0, 1.0)) * 180 / M_PI;
      EXPECT_LT(fwd, 8.0) << "identity " << id;
      EXPECT_LT(up, 8.0) << "identity " << id;
      // The origin on the face's mid-sagittal plane (x = 0 of the synthetic face), not just
      // at the nose tip's vertex (up to a mesh edge, 1.9 mm, beside it).
      const double lateral =
          std::abs((p.R.transpose() * (fr.origin * p.mm_per_unit - p.t)).x());
      worst_lateral = std::max(worst_lateral, lateral);
      std::printf("identity %d trial %d: forward error %.2f deg, up error %.2f deg, left %.2f deg, "
                  "sym %.2f mm, origin %.2f mm off the midline\n",
                  id, trial, fwd, up,
                  std::acos(std::clamp(fr.left.dot(p.R.col(0)), -1.0, 1.0)) * 180 / M_PI,
                  fr.symmetry_rms_mm, lateral);
    }
  }
  EXPECT_LT(worst_lateral, 0.8);  // 0.52 (the tip vertex itself: 1.78, identity 9)
}

// A rough frame about another cap (pitched 12 degrees, centred on the chin: what puckered
// lips or a chin give EstimateFaceFrame) re-estimated about the true nose tip.
TEST(FaceFrame, RefitAboutAKnownNoseTip) {
  std::mt19937 rng(5);
  SynthFaceOptions so;
  so.resolution = 20000;
  so.texture_size = 0;
  const auto deg = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) * 180 / M_PI;
  };
  double worst_fwd = 0, worst_up = 0, worst_tip = 0, worst_direct = 0;
  for (int id = 0; id < NumBuiltinIdentities(); ++id) {
    const SynthFace face = GenerateSynthFace(BuiltinIdentity(id), {}, so);
    const Pose p = RandomPose(rng);
    const Mesh m = ApplyPose(face.mesh, p, 0.1, rng);
    Eigen::Vector3d tip = Eigen::Vector3d::Zero(), chin = tip;
    for (const auto& g : face.landmarks) {
      if (g.name == "pronasale") tip = g.position;
      if (g.name == "pogonion") chin = g.position;
    }
    FaceFrame rough = EstimateFaceFrame(m);
    worst_direct = std::max({worst_direct, deg(rough.forward, p.R.col(2)), deg(rough.up, p.R.col(1))});
    const Eigen::AngleAxisd pitch(12.0 * M_PI / 180.0, rough.left);
    rough.forward = pitch * rough.forward;
    rough.up = pitch * rough.up;
    rough.origin = (p.R * chin + p.t) / p.mm_per_unit;
    const Eigen::Vector3d tip_mesh = (p.R * tip + p.t) / p.mm_per_unit;
    const FaceFrame fr = RefineFaceFrameAt(m, rough, tip_mesh);
    EXPECT_DOUBLE_EQ(fr.mm_per_unit, p.mm_per_unit);
    worst_fwd = std::max(worst_fwd, deg(fr.forward, p.R.col(2)));
    worst_up = std::max(worst_up, deg(fr.up, p.R.col(1)));
    worst_tip = std::max(worst_tip, (fr.origin - tip_mesh).norm() * p.mm_per_unit);
    EXPECT_NEAR(fr.left.dot(fr.up.cross(fr.forward)), 1.0, 1e-9);
  }
  std::printf("refit about the nose tip: worst forward %.2f deg, up %.2f deg, tip %.2f mm "
              "(EstimateFaceFrame itself: %.2f deg)\n", worst_fwd, worst_up, worst_tip, worst_direct);
  EXPECT_LT(worst_fwd, 2.6);  // 2.19 (EstimateFaceFrame on the same meshes: 2.33)
  EXPECT_LT(worst_up, 2.6);
  EXPECT_LT(worst_tip, 8.0);  // the snap radius
  FaceFrame any;
  EXPECT_THROW(RefineFaceFrameAt(Mesh{}, any, Eigen::Vector3d(NAN, 0, 0)), InvalidInput);
}


TEST(Fiducials, SyntheticFacesGeometry) {
  std::vector<int> ids;
  for (int i = 0; i < NumBuiltinIdentities(); ++i) ids.push_back(i);
  const ErrorTable t = RunSynth(true, 20000, ids, true, 11);
  t.Print("Synthetic faces (every identity x neutral + every expression, random pose/units, "
          "0.1 mm noise, holes), all cues (dlib: one frontal view)");
  // Every fiducial within 2 mm on every face and the mean under 1 mm, asserted below; the
  // per-landmark bounds are what the detector reaches (docs/accuracy/landmarks.md) with a small
  // margin, so a regression fails the test.
  int missing = 0;
  for (const auto& [n, c] : t.missing) missing += c;
  // Every fiducial found, the puckered faces' nasion included (frame re-estimated about dlib's
  // nose, the nasion's concave-bend fallback).
  EXPECT_EQ(missing, 0);
  double all = 0;
  int count = 0;
  for (std::string_view name : kLandmarkNames) {
    const std::string n(name);
    ASSERT_TRUE(t.err.count(n)) << n;
    EXPECT_LE(t.Mean(n), 2.0) << n;
    EXPECT_LE(t.Percentile(n, 0.95), 3.6) << n;
    EXPECT_LE(t.Max(n), 2.0) << n;  // the 2 mm target, on every face
    for (double e : t.err.at(n)) all += e, ++count;
  }
  EXPECT_LE(all / count, 0.45);
  // alare's truth is the exact surface point of the ala's lateral end, not the grid vertex
  // nearest it (up to half a cell away at 20k vertices; fixtures/synthface.h).
  const std::map<std::string, double> mean_bound = {
      {"pronasale", 0.3},        {"nasion", 0.5},          {"subnasale", 0.65},
      {"alare_l", 0.6},          {"alare_r", 0.62},         {"endocanthion_l", 0.5},
      {"endocanthion_r", 0.45},  {"exocanthion_l", 0.8},    {"exocanthion_r", 0.85},
      {"cheilion_l", 0.3},       {"cheilion_r", 0.3},       {"labrale_superius", 0.52},
      {"labrale_inferius", 0.5}, {"stomion", 0.4},          {"pogonion", 0.5}};
  for (const auto& [n, b] : mean_bound) EXPECT_LE(t.Mean(n), b) << n;
  // labrale superius / inferius: the vermilion border walked from the lip's reddest point (not
  // its peak, which can sit on the border or past it), its a* smoothed over the vertices and
  // the crossing interpolated; lips slid sideways take each labrale's x from its lip's arc at
  // its own height.
  EXPECT_LE(t.Percentile("labrale_superius", 0.95), 0.9);
  EXPECT_LE(t.Percentile("labrale_inferius", 0.95), 0.85);
  EXPECT_LE(t.Max("labrale_superius"), 1.1);
  EXPECT_LE(t.Max("labrale_inferius"), 1.0);
  // alare: the groove traced over the sections (not a sneer's cheek crease), its height from a
  // Gaussian-weighted parabola fit, the wall's foot at the middle of the averaged bend's hump
  // (not the crease's outer edge); the rules and their measurements:
  // docs/method/landmarks-cues.md.
  EXPECT_LE(t.Percentile("alare_l", 0.95), 1.6);
  EXPECT_LE(t.Percentile("alare_r", 0.95), 1.65);
  // nasion: on the profile at the frame's x = 0, through the nose's crest (not the tip vertex,
  // up to a mesh edge off the midline).
  EXPECT_LE(t.Max("nasion"), 1.7);
  // pronasale: the vertex nearest the midline profile's front point, not the most protruding
  // vertex, which can sit a column off the midline.
  EXPECT_LE(t.Max("pronasale"), 0.6);
  // subnasale: the sharpest corner near the profile's deepest point (a depth allowance of
  // 0.5..1 mm by the corner's sharpness), at the 3 mm scale and then at 1.5 mm downward; a
  // mouth off the midline takes it on a profile 0.3 of the way toward the lips' middle.
  EXPECT_LE(t.Percentile("subnasale", 0.95), 1.6);
  EXPECT_LE(t.Max("subnasale"), 1.95);
  // eye corners: the colour cue's ends interpolated on the edges leaving the sclera set.
  for (const char* n : {"exocanthion_l", "exocanthion_r", "endocanthion_l", "endocanthion_r"})
    EXPECT_LE(t.Max(n), 1.6) << n;
}

// Grey (untextured) dense faces: the eye corners from the lid margins' ridge around a closed
// eye surface (FissureCorners); dlib's grey-render eye still wins on closed eyes and where
// the pair is not found (docs/accuracy/landmarks.md). The 20k-vertex sweep's mesh (1.5 mm
// spacing) is too coarse for the ridge: there the colour cue does the work.
TEST(Fiducials, DenseGreyFacesEyeCorners) {
  const ErrorTable t = RunSynth(true, 100000, {0, 1, 2, 3, 4}, false, 17, false);
  t.Print("Grey synthetic faces, 100k vertices (neutral, identities 0..4), all cues");
  // Reached: endocanthion 0.35 / 0.38 mean, 0.55 / 0.67 max; exocanthion 1.69 / 1.58, 2.28 /
  // 1.92 (before: dlib's, 3-9 mm).
  for (const char* n : {"endocanthion_l", "endocanthion_r"}) {
    EXPECT_LE(t.Mean(n), 0.5) << n;
    EXPECT_LE(t.Max(n), 0.9) << n;
  }
  for (const char* n : {"exocanthion_l", "exocanthion_r"}) {
    EXPECT_LE(t.Mean(n), 2.0) << n;
    EXPECT_LE(t.Max(n), 2.6) << n;
  }
}

// ---------------------------------------------------------------------------------------------
// ICT-FaceKit.


TEST(Fiducials, IctFaceKit) {
  const Ict* ict = LoadIct(true);
  if (!ict) GTEST_SKIP() << "ICT-FaceKit not found in " << kIctDir;
  const std::vector<std::pair<std::string, Mesh>> faces = IctFaces(*ict, 6);
  ErrorTable fid, d68;
  DetectLandmarksOptions opt;
  for (const auto& [name, m] : faces) {
    DetectLandmarksReport rep;
    const auto lms = DetectLandmarks(m, opt, &rep);
    ScoreIct(m, ict->lm68, lms, &fid, &d68);
  }
  fid.Print("ICT-FaceKit fiducials vs Multi-PIE vertices (neutral, 12 expressions, 6 identities)");
  d68.Print("ICT-FaceKit dlib68 points 17..67");
  // Targets: 2 mm mean on the fiducials and 3 mm mean on dlib68 17..67; these bounds are what
  // is reached (docs/accuracy/landmarks.md), with a small margin. ICT's mouth and eye
  // openings are cut out, their boundaries recessed: the mouth and inner eye corners come from
  // dlib; its lower lip has no colour: its height comes from dlib too.
  for (const auto& [name, k] : IctFiducials()) EXPECT_LE(fid.Mean(name), 3.0) << name;
  EXPECT_LE(fid.Mean("pronasale"), 0.5);
  // mouthLeft's columella base moves 7 mm with the lips: subnasale on the columella's crest.
  EXPECT_LE(fid.Mean("subnasale"), 1.1);  // was 1.18; 1.04 with the crest
  EXPECT_LE(fid.Percentile("subnasale", 0.95), 2.6);  // was 18.4, then 4.97
  // mouthLeft (the whole mouth moved 16 mm sideways) gave the p95s: was 9.7 / 9.4 mm, then
  // 4.36 / 4.31 with the corners' midpoint as the lips' midline, now the lips' apex in front
  // of the line between the corners (mouthLeft 4.36 / 4.31 -> under 2 / 2.60; the p95 is now
  // identity2's upper-lip height).
  EXPECT_LE(fid.Mean("labrale_superius"), 1.5);                 // was 1.81, then 1.57
  EXPECT_LE(fid.Percentile("labrale_superius", 0.95), 3.0);     // was 4.36
  EXPECT_LE(fid.Mean("labrale_inferius"), 0.9);  // was 2.06 (dlib's height on grey meshes), 0.91
  EXPECT_LE(fid.Percentile("labrale_inferius", 0.95), 3.0);     // was 4.31
  // The lip slit's ends (was dlib's corners: 2.12 / 2.18 mean, 5.5 / 9.5 p95).
  EXPECT_LE(fid.Mean("cheilion_l"), 1.75);
  EXPECT_LE(fid.Mean("cheilion_r"), 1.75);
  EXPECT_LE(fid.Percentile("cheilion_l", 0.95), 4.3);
  EXPECT_LE(fid.Percentile("cheilion_r", 0.95), 4.3);
  EXPECT_LE(fid.Mean("endocanthion_l"), 1.8);
  EXPECT_LE(fid.Mean("endocanthion_r"), 1.8);
  EXPECT_LE(fid.Mean("exocanthion_l"), 1.0);
  EXPECT_LE(fid.Mean("exocanthion_r"), 1.0);
  double sum = 0;
  int n = 0;
  for (int k = 27; k < 68; ++k) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "dlib68_%02d", k);
    if (!d68.err.count(buf)) continue;
    for (double e : d68.err.at(buf)) sum += e, ++n;
  }
  ASSERT_GT(n, 0);
  std::printf("ICT dlib68 27..67 (brows excluded) mean %.2f mm over %d points\n", sum / n, n);
  EXPECT_LE(sum / n, 2.45);
  double all = 0;
  int n_all = 0;
  for (const auto& [name, v] : d68.err)
    for (double e : v) all += e, ++n_all;
  std::printf("ICT dlib68 17..67 mean %.2f mm over %d points\n", all / n_all, n_all);
  EXPECT_LE(all / n_all, 2.6);  // target 3 mm
  // The brows from the ridge (the mesh has no colour): each brow point's mean, with the brow
  // sections cutting every triangle that crosses them (a section with gaps finds no bend and
  // keeps dlib's point, which is far too low on a grey render).
  for (int k = 17; k <= 26; ++k) {
    char buf[16];
    std::snprintf(buf, sizeof(buf), "dlib68_%02d", k);
    EXPECT_LE(d68.Mean(buf), 4.6) << buf;
  }
}

}  // namespace
}  // namespace facerig

namespace facerig {
namespace {

TEST(FaceFrame, IctNeutralInAnyPoseAndUnit) {
  const Ict* ict = LoadIct(false);
  if (!ict) GTEST_SKIP() << "ICT-FaceKit not found in " << kIctDir;
  std::mt19937 rng(5);
  const Eigen::Vector3d tip = ict->neutral.V.row(ict->lm68[30]).transpose();
  for (int trial = 0; trial < 4; ++trial) {
    const Pose p = trial == 0 ? Pose{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 1.0}
                              : RandomPose(rng);
    const Mesh m = ApplyPose(ict->neutral, p, 0.0, rng);
    const FaceFrame fr = EstimateFaceFrame(m);
    EXPECT_DOUBLE_EQ(fr.mm_per_unit, p.mm_per_unit);
    const double fwd = std::acos(std::clamp(fr.forward.dot(p.R.col(2)), -1.0, 1.0)) * 180 / M_PI;
    const double up = std::acos(std::clamp(fr.up.dot(p.R.col(1)), -1.0, 1.0)) * 180 / M_PI;
    const Eigen::Vector3d o = p.R.transpose() * (fr.origin * fr.mm_per_unit - p.t);
    std::printf("ICT trial %d: forward error %.2f deg, up error %.2f deg, tip error %.2f mm, "
                "symmetry %.2f mm, protrusion %.1f mm\n",
                trial, fwd, up, (o - tip).norm(), fr.symmetry_rms_mm, fr.protrusion_mm);
    EXPECT_LT(fwd, 10.0);
    EXPECT_LT(up, 10.0);
    EXPECT_LT((o - tip).norm(), 6.0);
  }
}

}  // namespace
}  // namespace facerig

namespace facerig {
namespace {

TEST(LandmarksIo, RoundTripAndRejectsBadFiles) {
  SynthFaceOptions so;
  so.resolution = 5000;
  so.texture_size = 0;
  const Mesh m = MakeFace(BuiltinIdentity(0), {}, so);
  std::vector<Landmark> lms(2);
  lms[0].name = "pronasale";
  lms[0].vertex = 12;
  lms[0].position = Eigen::Vector3d(1.5, -2.25, 100.125);
  lms[0].confidence = 0.8;
  lms[0].cue = "curvature";
  lms[1].name = "stomion";  // missing
  const LandmarkSet set = MakeLandmarkSet(m, lms);
  const std::string path = TmpDir() + "/lm.json";
  WriteLandmarks(path, set);
  const LandmarkSet back = ReadLandmarks(path);
  ASSERT_EQ(back.landmarks.size(), 2u);
  const Landmark* p = back.Find("pronasale");
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(p->vertex, 12);
  EXPECT_NEAR((p->position - lms[0].position).norm(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(p->confidence, 0.8);
  EXPECT_EQ(p->cue, "curvature");
  EXPECT_EQ(back.Find("stomion"), nullptr);
  ASSERT_NE(back.Find("stomion", false), nullptr);
  EXPECT_FALSE(back.Find("stomion", false)->found());
  EXPECT_EQ(back.mesh_vertices, m.num_vertices());
  EXPECT_NO_THROW(ValidateLandmarks(back, m, "lm.json"));
  Mesh other = m;
  other.V(0, 0) += 1.0;
  EXPECT_THROW(ValidateLandmarks(back, other, "lm.json"), InvalidInput);
  // Bad files.
  auto write = [&](const std::string& text) {
    std::ofstream(TmpDir() + "/bad.json") << text;
    return TmpDir() + "/bad.json";
  };
  EXPECT_THROW(ReadLandmarks(TmpDir() + "/does_not_exist.json"), IoError);
  EXPECT_THROW(ReadLandmarks(write("{not json")), InvalidInput);
  EXPECT_THROW(ReadLandmarks(write(R"({"format":"facerig.features","version":1,"landmarks":[]})")),
               InvalidInput);
  EXPECT_THROW(ReadLandmarks(write(R"({"format":"facerig.landmarks","version":2,"landmarks":[]})")),
               InvalidInput);
  EXPECT_THROW(ReadLandmarks(write(
                   R"({"format":"facerig.landmarks","version":1,"landmarks":[{"name":"a","vertex":-3,"position":[0,0,0]}]})")),
               InvalidInput);
  EXPECT_THROW(ReadLandmarks(write(
                   R"({"format":"facerig.landmarks","version":1,"landmarks":[{"name":"a","vertex":1,"position":[0,0]}]})")),
               InvalidInput);
}

TEST(Fiducials, DlibOnTexturedSyntheticFaceAndPreview) {
  SynthFaceOptions so;
  so.resolution = 50000;
  so.texture_size = 1024;
  const SynthFace face = GenerateSynthFace(BuiltinIdentity(0), {}, so);
  DetectLandmarksOptions opt;
  DetectLandmarksReport rep;
  const auto lms = DetectLandmarks(face.mesh, opt, &rep);
  ASSERT_TRUE(rep.dlib.found());
  EXPECT_EQ(rep.dlib.views_with_face, rep.dlib.views);
  int n68 = 0;
  for (const auto& lm : lms) {
    if (lm.name.rfind("dlib68_", 0) != 0) continue;
    ++n68;
    // The face has colour: the brows are dlib's own (the ridge rule is for grey meshes).
    const int k = std::stoi(lm.name.substr(7));
    if (k >= 17 && k <= 26) {
      EXPECT_LT((lm.position - rep.dlib.points[k] * rep.frame.mm_per_unit).norm(), 1e-9) << k;
    }
  }
  EXPECT_GE(n68, 60);
  // The dlib points with a fiducial counterpart land near the ground truth.
  const std::map<std::string, int> pairs = {{"pronasale", 30},     {"exocanthion_r", 36},
                                            {"endocanthion_r", 39}, {"endocanthion_l", 42},
                                            {"exocanthion_l", 45},  {"cheilion_r", 48},
                                            {"cheilion_l", 54}};
  for (const auto& [name, k] : pairs) {
    ASSERT_GE(rep.dlib.vertex[k], 0) << name;
    const int gi = LandmarkIndex(name);
    const double e = (rep.dlib.points[k] - face.landmarks[gi].position).norm();
    std::printf("synthetic reference face: dlib68_%02d vs %s: %.2f mm\n", k, name.c_str(), e);
    EXPECT_LT(e, 6.0) << name;
  }
  // Preview: a PNG with the landmark marks drawn (red pixels where the render has none).
  const std::string path = TmpDir() + "/preview.png";
  WriteLandmarkPreview(path, face.mesh, rep.frame, lms);
  const cv::Mat img = cv::imread(path);
  ASSERT_FALSE(img.empty());
  const cv::Mat plain = RenderLandmarkPreview(face.mesh, rep.frame, {});
  cv::Mat diff;
  cv::absdiff(img, plain, diff);
  cv::Mat gray;
  cv::cvtColor(diff, gray, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(gray > 40), 500);
}

TEST(Fiducials, AllFoundOn100kTexturedVertices) {
  // The issue's speed target (100k vertices <= 3 s with the image cue) is measured by
  // bench_kernels (BM_DetectLandmarks); this checks the same input gives every landmark.
  SynthFaceOptions so;
  so.resolution = 100000;
  so.texture_size = 1024;
  const SynthFace face = GenerateSynthFace(BuiltinIdentity(0), {}, so);
  DetectLandmarksOptions opt;
  DetectLandmarksReport rep;
  const auto lms = DetectLandmarks(face.mesh, opt, &rep);
  EXPECT_GE(rep.dlib.views_with_face, 1);
  int found = 0;
  for (const auto& lm : lms) found += LandmarkIndex(lm.name) >= 0 && lm.found();
  EXPECT_EQ(found, kNumLandmarks);
}

TEST(Fiducials, MediaPipeCanonicalAgainstItsVertexTable) {
  // The MediaPipe canonical face (468 vertices): vertex i is MediaPipe landmark i, so the
  // documented MediaPipe -> dlib-68 table (tests/retarget/other_targets.h) scores the output
  // dlib68 points (fused with the fiducials) against dlib's own back-projected points.
  const std::string path =
      std::string(FACERIG_SHARED_DATA) + "/mediapipe-canonical/canonical_face_model.obj";
  if (!fs::exists(path)) GTEST_SKIP() << "MediaPipe canonical face not found";
  Mesh m = ReadMesh(path);
  m.V *= EstimateMmPerUnit(m);
  DetectLandmarksOptions opt;
  opt.mm_per_unit = 1.0;
  DetectLandmarksReport rep;
  const auto lms = DetectLandmarks(m, opt, &rep);
  const std::vector<Eigen::Vector3d> table = testing::MediaPipeTablePoints(m);
  double fused = 0, raw = 0;
  int n = 0;
  for (const auto& l : lms) {
    if (l.name.rfind("dlib68_", 0) != 0) continue;
    const int k = std::stoi(l.name.substr(7));
    if (k < 17) continue;
    fused += (l.position - table[k]).norm();
    raw += (rep.dlib.points[k] - table[k]).norm();
    ++n;
  }
  ASSERT_GE(n, 45);
  std::printf("MediaPipe dlib68 17..67 against the vertex table: fused %.2f mm, dlib alone %.2f mm "
              "(%d points)\n", fused / n, raw / n, n);
  // Fused 3.27, dlib alone 3.28 mm (without the 8 mm disagreement limit, fused 3.61).
  EXPECT_LT(fused / n, raw / n + 0.05);
}

TEST(Fiducials, LeePerrySmithDlibFindsAll68) {
  const std::string path = std::string(FACERIG_SHARED_DATA) + "/lee-perry-smith/leeperry_j3d.obj";
  if (!fs::exists(path)) GTEST_SKIP() << "Lee Perry-Smith scan not found";
  const Mesh m = ReadMesh(path);
  DetectLandmarksOptions opt;
  DetectLandmarksReport rep;
  const auto lms = DetectLandmarks(m, opt, &rep);
  std::printf("Lee Perry-Smith: mm_per_unit %.0f, dlib views with a face %d / %d\n",
              rep.frame.mm_per_unit, rep.dlib.views_with_face, rep.dlib.views);
  EXPECT_GE(rep.dlib.views_with_face, 1);
  int n68 = 0;
  for (int k = 0; k < 68; ++k) n68 += rep.dlib.vertex[k] >= 0;
  EXPECT_EQ(n68, 68);
  WriteLandmarkPreview(TmpDir() + "/lee_perry_smith.png", m, rep.frame, lms);
  for (const auto& lm : lms)
    if (LandmarkIndex(lm.name) >= 0)
      std::printf("  %-18s %s (%s)\n", lm.name.c_str(), lm.found() ? "found" : "MISSING",
                  lm.cue.c_str());
}

}  // namespace
}  // namespace facerig

namespace facerig {
namespace {

// The fiducials of a cleaned stereo scan of built-in identities (`ids`) against their truth,
// detected as the pipeline detects them on a cleaned scan.
ErrorTable ScoreStereoScans(const std::vector<int>& ids) {
  ErrorTable t;
  DetectLandmarksOptions opt;
  opt.mm_per_unit = 1.0;
  for (int id : ids) {
    std::vector<GroundTruthLandmark> truth;
    const Mesh scan = ScanOf(id, "stereo", TmpDir() + "/scans", &truth);
    const auto lms = DetectLandmarks(scan, opt);
    for (const auto& g : truth)
      for (const auto& l : lms)
        if (l.name == g.name) {
          if (l.found()) t.Add(g.name, (l.position - g.position).norm(), l.cue);
          else t.missing[g.name]++;
        }
  }
  return t;
}

// The demo actor's stereo scan: the eye corners from the sclera nearest dlib's eye, the mouth
// corners from the red lips where the scan's mouth opening is shorter than the mouth.
TEST(Fiducials, StereoScanOfTheDemoActor) {
  const ErrorTable t = ScoreStereoScans({0});
  t.Print("Stereo scan of the demo actor (identity 0), cleaned to 60k vertices");
  EXPECT_TRUE(t.missing.empty());
  EXPECT_LE(t.OverallMean(), 1.1);  // target 2 mm
  EXPECT_LE(t.OverallMax(), 3.6);   // target 5 mm
  for (const char* n : {"exocanthion_l", "exocanthion_r", "endocanthion_l", "endocanthion_r"})
    EXPECT_LE(t.Max(n), 2.0) << n;
}

}  // namespace
}  // namespace facerig
