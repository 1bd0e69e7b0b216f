// Retargeting the ICT actor (tests/retarget/ict_retarget.h: the sample identity, 300 features,
// `bezier2`) onto characters of other topology from ../shared/data:
//  - the MediaPipe canonical face (468 vertices, cm): landmarks detected as for any target
//    (dlib finds the face on the renders of the 468-vertex mask); since vertex i is MediaPipe
//    landmark i, the detected dlib68 points are also scored against the documented MediaPipe ->
//    dlib-68 vertex table below;
//  - the Lee Perry-Smith head scan (6,670 vertices, scan units ~ dm, textured): units from
//    EstimateMmPerUnit, landmarks detected (DetectLandmarks with dlib on rendered views),
//    exactly as `facerig correspond` does without --target-landmarks.
// The actor's landmarks are the 68 Multi-PIE vertices (named dlib68_00..67). No ground truth
// exists on these targets: the checks are the correspondence report (placed / unplaced and
// why) and the orientation of the segments (none flipped), and the previews are for the eye.
#pragma once

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/mesh_io.h"
#include "core/preview.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/face_frame.h"
#include "tests/retarget/ict_retarget.h"

namespace facerig::testing {

// MediaPipe face-mesh vertex for each dlib/Multi-PIE 68 point (0-based dlib order: jaw 0-16
// from the subject's right, brows 17-26, nose 27-35, eyes 36-47, outer lips 48-59, inner lips
// 60-67). Where two MediaPipe points straddle a dlib point the landmark is their midpoint
// (second entry, -1 if none). After the correspondence table of PeizhiYan/
// Mediapipe_2_Dlib_Landmarks (github). Used only to score the detected landmarks.
constexpr int kMediaPipeDlib68[68][2] = {
    {127, -1}, {234, -1}, {93, -1},  {132, 58},  {58, 172},  {136, -1}, {150, -1}, {176, -1},
    {152, -1}, {400, -1}, {379, -1}, {365, -1}, {397, 288}, {361, -1}, {323, -1}, {454, -1},
    {356, -1}, {70, -1},  {63, -1},  {105, -1}, {66, -1},   {107, -1}, {336, -1}, {296, -1},
    {334, -1}, {293, -1}, {300, -1}, {168, 6},  {197, 195}, {5, -1},   {4, -1},   {75, -1},
    {97, -1},  {2, -1},   {326, -1}, {305, -1}, {33, -1},   {160, -1}, {158, -1}, {133, -1},
    {153, -1}, {144, -1}, {362, -1}, {385, -1}, {387, -1},  {263, -1}, {373, -1}, {380, -1},
    {61, -1},  {39, -1},  {37, -1},  {0, -1},   {267, -1},  {269, -1}, {291, -1}, {321, -1},
    {314, -1}, {17, -1},  {84, -1},  {91, -1},  {78, -1},   {82, -1},  {13, -1},  {312, -1},
    {308, -1}, {317, -1}, {14, -1},  {87, -1}};

struct OtherTarget {
  std::string name;
  Mesh mesh;  ///< mm
  LandmarkSet landmarks;
  std::string landmark_source;
  double mm_per_unit = 1.0;
  int landmarks_found = 0;  ///< dlib68 points found
  /// MediaPipe only: detected dlib68 points against kMediaPipeDlib68 (mm): mean, max, and the
  /// mean over points 17..67 (the jaw contour of a face mask is not well defined).
  double table_error_mean = 0, table_error_max = 0, table_error_inner_mean = 0;
};

inline std::string SharedPath(const std::string& shared_data, const std::string& rel) {
  return (std::filesystem::path(shared_data) / rel).string();
}

/// The 68 points of kMediaPipeDlib68 on a MediaPipe-topology mesh (#V = 468).
inline std::vector<Eigen::Vector3d> MediaPipeTablePoints(const Mesh& m) {
  std::vector<Eigen::Vector3d> p;
  for (const auto& e : kMediaPipeDlib68) {
    Eigen::Vector3d x = m.V.row(e[0]).transpose();
    if (e[1] >= 0) x = 0.5 * (x + m.V.row(e[1]).transpose());
    p.push_back(x);
  }
  return p;
}

/// The MediaPipe canonical face in mm (units estimated) with detected landmarks, read as
/// `facerig landmarks` reads it (its texture is a UV-layout chart; it is dropped after the
/// detection so that previews are grey). The detected dlib68 points are scored against the
/// documented vertex table (table_error_*). False when the file is absent.
inline bool LoadMediaPipeTarget(const std::string& shared_data, OtherTarget* t) {
  const std::string path = SharedPath(shared_data, "mediapipe-canonical/canonical_face_model.obj");
  if (!std::filesystem::exists(path)) return false;
  Mesh raw = ReadMesh(path);
  t->mm_per_unit = EstimateMmPerUnit(raw);
  raw.V *= t->mm_per_unit;
  t->name = "MediaPipe canonical face";
  t->mesh = std::move(raw);
  DetectLandmarksOptions o;
  o.mm_per_unit = 1.0;
  t->landmarks = MakeLandmarkSet(t->mesh, DetectLandmarks(t->mesh, o));
  t->mesh.texture = cv::Mat();
  t->mesh.texture_path.clear();
  t->landmark_source = "detected (DetectLandmarks: curvature, colour, dlib on rendered views)";
  const std::vector<Eigen::Vector3d> table = MediaPipeTablePoints(t->mesh);
  double sum = 0;
  int n = 0;
  for (const Landmark& l : t->landmarks.landmarks) {
    if (!l.found() || l.name.rfind("dlib68_", 0) != 0) continue;
    const int k = std::stoi(l.name.substr(7));
    const double e = (l.position - table[k]).norm();
    ++t->landmarks_found;
    sum += e;
    t->table_error_max = std::max(t->table_error_max, e);
    if (k >= 17) t->table_error_inner_mean += e, ++n;
  }
  t->table_error_mean = t->landmarks_found ? sum / t->landmarks_found : 0.0;
  t->table_error_inner_mean = n ? t->table_error_inner_mean / n : 0.0;
  return true;
}

/// The Lee Perry-Smith scan in mm (units estimated) with detected landmarks; false when absent.
inline bool LoadLeePerrySmithTarget(const std::string& shared_data, OtherTarget* t) {
  const std::string path = SharedPath(shared_data, "lee-perry-smith/leeperry_j3d.obj");
  if (!std::filesystem::exists(path)) return false;
  Mesh raw = ReadMesh(path);
  t->mm_per_unit = EstimateMmPerUnit(raw);
  raw.V *= t->mm_per_unit;
  t->name = "Lee Perry-Smith scan";
  t->mesh = std::move(raw);
  DetectLandmarksOptions o;
  o.mm_per_unit = 1.0;
  t->landmarks = MakeLandmarkSet(t->mesh, DetectLandmarks(t->mesh, o));
  t->landmarks_found = 0;
  for (const Landmark& l : t->landmarks.landmarks)
    t->landmarks_found += l.found() && l.name.rfind("dlib68_", 0) == 0;
  t->landmark_source = "detected (DetectLandmarks: curvature, colour, dlib on rendered views)";
  return true;
}

struct SegmentCheck {
  int actor_segments = 0;   ///< actor rig segments with all three corners placed
  int mapped_flipped = 0;   ///< ... whose placed triangle faces against the mapped actor one
  int mapped_degenerate = 0;  ///< ... whose placed triangle has < 1% of the mapped area
  int target_segments = 0;  ///< the target rig's own segments
  int target_flipped = 0;   ///< ... facing against the target surface normals at the corners
};

/// Orientation of the segments after the correspondence: none may be flipped or degenerate.
inline SegmentCheck CheckSegments(const Correspondence& c, const Rig& actor_rig,
                                  const Rig& target_rig) {
  SegmentCheck s;
  std::vector<int> placed(actor_rig.num_features(), -1);
  for (size_t k = 0; k < c.actor_index.size(); ++k) placed[c.actor_index[k]] = static_cast<int>(k);
  for (int i = 0; i < actor_rig.segments.rows(); ++i) {
    Eigen::Vector3d a[3], q[3];
    bool all = true;
    for (int k = 0; k < 3; ++k) {
      const int f = actor_rig.segments(i, k);
      all = all && placed[f] >= 0;
      if (!all) break;
      a[k] = c.Map(actor_rig.rest.V.row(actor_rig.feature_vertices[f]).transpose());
      q[k] = c.target_features.items[placed[f]].position;
    }
    if (!all) continue;
    ++s.actor_segments;
    const Eigen::Vector3d na = (a[1] - a[0]).cross(a[2] - a[0]);
    const Eigen::Vector3d nq = (q[1] - q[0]).cross(q[2] - q[0]);
    if (nq.norm() < 0.01 * na.norm()) ++s.mapped_degenerate;
    else if (na.dot(nq) < 0) ++s.mapped_flipped;
  }
  Mesh m = target_rig.rest;
  UpdateNormals(m);
  for (int i = 0; i < target_rig.segments.rows(); ++i) {
    Eigen::Vector3d q[3], n = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k) {
      const int v = target_rig.feature_vertices[target_rig.segments(i, k)];
      q[k] = m.V.row(v).transpose();
      n += m.N.row(v).transpose();
    }
    ++s.target_segments;
    if ((q[1] - q[0]).cross(q[2] - q[0]).dot(n) < 0) ++s.target_flipped;
  }
  return s;
}

struct OtherRun {
  Correspondence corr;
  Rig target_rig;
  FeatureTransfer transfer;  ///< `local`
  RowMatrixX3d first_actor_disp, first_target_disp;  ///< feature displacements, first shape
  SegmentCheck segments;
  /// Unplaced actor features among the 68 landmark-seeded ones (the inner face 17..67 and the
  /// jaw 0..16 separately).
  int unplaced_inner_landmarks = 0, unplaced_jaw_landmarks = 0;
  std::vector<std::string> names;
  std::vector<RowMatrixX3d> local_v;   ///< retargeted target positions per shape (`local`)
  std::vector<RowMatrixX3d> direct_v;  ///< ... with `direct`
  /// Over the features that move more than 1 mm in any shape: median |target| / |actor|
  /// displacement (`local`), and the mean cosine between the target displacement and the
  /// actor's rotated into the target frame (near 1: nothing flipped).
  double median_ratio = 0, mean_cosine = 0;
  /// Largest retargeted displacement per shape (mm) on the target, and on the actor.
  std::vector<double> max_target_disp, max_actor_disp;
  double seconds_correspond = 0, seconds_fit = 0;
};

/// Correspond the actor onto `t`, fit its rig and retarget `shapes` (IctActorExpression
/// names) with `local`.
inline OtherRun RetargetOntoOther(const IctData& d, const Mesh& actor,
                                  const Features& actor_features, const Rig& actor_rig,
                                  const OtherTarget& t, const std::vector<std::string>& shapes,
                                  const FitOptions& fo = {}) {
  OtherRun r;
  const auto t0 = std::chrono::steady_clock::now();
  r.corr = Correspond(actor, actor_features, IctLandmarkSet(actor, d.landmarks), t.mesh,
                      t.landmarks);
  const auto t1 = std::chrono::steady_clock::now();
  r.target_rig = FitRig(t.mesh, r.corr.target_features, nullptr, fo);
  const auto t2 = std::chrono::steady_clock::now();
  r.seconds_correspond = std::chrono::duration<double>(t1 - t0).count();
  r.seconds_fit = std::chrono::duration<double>(t2 - t1).count();
  r.segments = CheckSegments(r.corr, actor_rig, r.target_rig);
  for (int id : r.corr.unplaced_ids)
    for (const Feature& f : actor_features.items)
      if (f.id == id && f.landmark.rfind("dlib68_", 0) == 0)
        (std::stoi(f.landmark.substr(7)) >= 17 ? r.unplaced_inner_landmarks
                                               : r.unplaced_jaw_landmarks)++;
  std::vector<Mesh> frames;
  for (const std::string& s : shapes) {
    frames.push_back(IctActorExpression(d, actor, s));
    r.names.push_back(s);
    r.max_actor_disp.push_back((frames.back().V - actor.V).rowwise().norm().maxCoeff());
  }
  const FeatureMotion motion = MotionFromMeshes(actor_features, frames, r.names);
  r.transfer = BuildFeatureTransfer(r.corr, actor, actor_features, r.target_rig);
  const RetargetResult rr = RetargetMotion(r.transfer, motion, actor_features);
  r.first_actor_disp = ActorDisplacements(motion, actor_features).at(0);
  r.first_target_disp = rr.feature_displacements.at(0);
  for (const RowMatrixX3d& fd : rr.feature_displacements) {
    r.local_v.push_back(r.target_rig.Apply(fd));
    r.max_target_disp.push_back((r.local_v.back() - t.mesh.V).rowwise().norm().maxCoeff());
  }
  TransferOptions direct;
  direct.mode = TransferMode::kDirect;
  const RetargetResult rd = RetargetMotion(
      BuildFeatureTransfer(r.corr, actor, actor_features, r.target_rig, direct), motion,
      actor_features);
  for (const RowMatrixX3d& fd : rd.feature_displacements) r.direct_v.push_back(r.target_rig.Apply(fd));
  const std::vector<RowMatrixX3d> ad = ActorDisplacements(motion, actor_features);
  std::vector<double> ratios;
  double cos_sum = 0;
  for (size_t f = 0; f < ad.size(); ++f)
    for (int k = 0; k < r.transfer.num_target_features(); ++k) {
      const int ai = r.transfer.actor_index[k];
      if (ai < 0 || ad[f].row(ai).norm() <= 1.0) continue;
      const Eigen::Vector3d a = r.corr.similarity.rotation * ad[f].row(ai).transpose();
      const Eigen::Vector3d b = rr.feature_displacements[f].row(k).transpose();
      ratios.push_back(b.norm() / a.norm());
      cos_sum += b.norm() > 0 ? a.dot(b) / (a.norm() * b.norm()) : 0.0;
    }
  if (!ratios.empty()) {
    r.mean_cosine = cos_sum / ratios.size();
    std::nth_element(ratios.begin(), ratios.begin() + ratios.size() / 2, ratios.end());
    r.median_ratio = ratios[ratios.size() / 2];
  }
  return r;
}

/// "mouthSmile_L+mouthSmile_R" -> "mouthSmile L+R" (captions).
inline std::string ShortShapeName(std::string s) {
  const size_t p = s.find("_L+");
  if (p != std::string::npos) s = s.substr(0, p) + " L+R";
  return s;
}

/// Preview: the actor (top row) and the target with `local` and with `direct` (rows below),
/// neutral then each shape; the
/// target seen from the actor's front (+z) mapped through the correspondence's rotation.
inline cv::Mat OtherPreview(const Mesh& actor, const Eigen::Vector3d& actor_nose,
                            const std::vector<Mesh>& actor_frames, const OtherTarget& t,
                            const OtherRun& r, int size = 320) {
  PreviewOptions ao;
  ao.width = ao.height = size;
  PreviewOptions to = ao;
  to.view_direction = r.corr.similarity.rotation * Eigen::Vector3d::UnitZ();
  to.up = r.corr.similarity.rotation * Eigen::Vector3d::UnitY();
  // Frame every view of a row with the neutral's camera, so the motion is visible: the
  // vertices within 100 mm of the nose tip (dlib68_30), the face without the back of the head.
  auto face_part = [](const Mesh& m, const Eigen::Vector3d& nose, double radius) {
    std::vector<int> keep;
    for (int v = 0; v < m.num_vertices(); ++v)
      if ((m.V.row(v).transpose() - nose).norm() <= radius) keep.push_back(v);
    Mesh part;
    part.V.resize(keep.size(), 3);
    for (size_t i = 0; i < keep.size(); ++i) part.V.row(i) = m.V.row(keep[i]);
    return part.V.rows() >= 3 ? part : m;
  };
  const Landmark* tn = t.landmarks.Find("dlib68_30");
  const PinholeCamera ac = FramingCamera(face_part(actor, actor_nose, 100.0), ao);
  const PinholeCamera tc = FramingCamera(
      tn ? face_part(t.mesh, tn->position, 100.0 * r.corr.similarity.scale) : t.mesh, to);
  std::vector<cv::Mat> rows[3];
  std::vector<std::string> caps[3];
  rows[0].push_back(RenderPreview(actor, ao, &ac));
  caps[0].push_back("actor (ICT) neutral");
  for (int k = 1; k < 3; ++k) {
    rows[k].push_back(RenderPreview(t.mesh, to, &tc));
    caps[k].push_back(t.name);
  }
  for (size_t i = 0; i < r.names.size(); ++i) {
    rows[0].push_back(RenderPreview(actor_frames[i], ao, &ac));
    caps[0].push_back(ShortShapeName(r.names[i]));
    for (int k = 1; k < 3; ++k) {
      Mesh m = t.mesh;
      m.V = k == 1 ? r.local_v[i] : r.direct_v[i];
      m.N.resize(0, 3);
      rows[k].push_back(RenderPreview(m, to, &tc));
      caps[k].push_back(std::string(k == 1 ? "local " : "direct ") + ShortShapeName(r.names[i]));
    }
  }
  cv::Mat out = SideBySide(rows[0], caps[0]);
  for (int k = 1; k < 3; ++k) {
    cv::Mat b = SideBySide(rows[k], caps[k]);
    if (b.cols != out.cols) cv::resize(b, b, cv::Size(out.cols, b.rows * out.cols / b.cols));
    cv::vconcat(out, b, out);
  }
  return out;
}

}  // namespace facerig::testing
