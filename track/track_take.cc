// A take into feature motion and head pose (see track/track_take.h).
#include "track/track_take.h"

#include <chrono>
#include <cmath>

#include "core/errors.h"
#include "core/landmark_names.h"
#include "core/progress.h"

namespace facerig {

bool TrackOptions::Check() const {
  return frame.Check() && solve.Check() && landmarks.Check() && flag_p95_mm > 0 &&
         flag_coverage >= 0 && flag_coverage <= 1 && fresh_pose_rounds >= 0 &&
         fresh_pose_rounds <= 1000 && dense_options.Check();
}

namespace {

const Landmark* Found(const std::vector<Landmark>& lms, std::string_view name) {
  for (const auto& l : lms)
    if (l.name == name && l.found()) return &l;
  return nullptr;
}

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The pose mapping the rest landmarks onto the frame's (fiducials both found), or none.
bool PoseFromLandmarks(const std::vector<Landmark>& rest, const std::vector<Landmark>& frame,
                       HeadPose* pose) {
  std::vector<Eigen::Vector3d> a, b;
  for (const auto& l : rest) {
    if (!l.found() || l.name.rfind("dlib68_", 0) == 0) continue;
    const Landmark* f = Found(frame, l.name);
    if (!f) continue;
    a.push_back(l.position);
    b.push_back(f->position);
  }
  if (a.size() < 4) return false;
  RowMatrixX3d A(a.size(), 3), B(b.size(), 3);
  for (size_t i = 0; i < a.size(); ++i) {
    A.row(i) = a[i].transpose();
    B.row(i) = b[i].transpose();
  }
  try {
    *pose = PoseFromPoints(A, B);
  } catch (const InvalidInput&) {
    return false;
  }
  return true;
}

// Rig landmark vertices and where the same landmarks were found on the frame (fiducials).
std::vector<FrameLandmark> LandmarkPulls(const std::vector<Landmark>& rest,
                                         const std::vector<Landmark>& frame) {
  std::vector<FrameLandmark> pulls;
  for (const auto& l : rest) {
    if (!l.found() || l.name.rfind("dlib68_", 0) == 0) continue;
    if (const Landmark* f = Found(frame, l.name)) pulls.push_back({l.vertex, f->position});
  }
  return pulls;
}

Eigen::Vector3d Centroid(const RowMatrixX3d& V) { return V.colwise().mean().transpose(); }

}  // namespace

// The upper forehead starts this many inner-eye-corner gaps above the eye line (above the
// brows, which move with expression).
constexpr double kForeheadAboveEyes = 1.0;

std::vector<double> StableRegion(const Mesh& rest, const std::vector<Landmark>& lm) {
  const int nv = rest.num_vertices();
  const Landmark *nasion = Found(lm, kNasion), *tip = Found(lm, kPronasale),
                 *sub = Found(lm, kSubnasale), *el = Found(lm, kEndocanthionL),
                 *er = Found(lm, kEndocanthionR);
  if (!nasion || !tip || !sub || !el || !er) return std::vector<double>(nv, 1.0);
  // Up: from below the nose to the nasion; the eye line through the inner eye corners.
  const Eigen::Vector3d up = (nasion->position - sub->position).normalized();
  const Eigen::Vector3d eyes = 0.5 * (el->position + er->position);
  const double eye_gap = (el->position - er->position).norm();
  const Eigen::Vector3d ridge = tip->position - nasion->position;
  std::vector<double> stable(nv, 0.0);
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d x = rest.V.row(v).transpose();
    // The upper forehead.
    if ((x - eyes).dot(up) > kForeheadAboveEyes * eye_gap) stable[v] = 1.0;
    // The nose's bridge and dorsum: near the nasion-tip segment, above the tip.
    const double s = std::clamp((x - nasion->position).dot(ridge) / ridge.squaredNorm(), 0.0, 1.0);
    const double d = (x - (nasion->position + s * ridge)).norm();
    if (s < 0.85 && d < 0.35 * eye_gap) stable[v] = 1.0;
  }
  return stable;
}

TrackResult TrackTake(const Rig& rig, const std::vector<std::string>& names,
                      const FrameLoader& load, const TrackOptions& o) {
  if (!o.Check()) throw InvalidInput("tracking options out of range, TrackOptions");
  if (names.empty())
    throw InvalidInput("the take has no frames, TrackTake; give at least one frame");
  rig.Validate("tracking rig");
  TrackResult result;
  auto t0 = std::chrono::steady_clock::now();
  try {
    result.rest_landmarks = DetectLandmarks(rig.rest, o.landmarks);
  } catch (const InvalidInput&) {
    result.rest_landmarks.clear();  // a rig without a findable face: stable region = all
  }
  result.seconds.landmarks += Seconds(t0);
  const TrackModel model(rig, StableRegion(rig.rest, result.rest_landmarks), Centroid(rig.rest.V),
                         o.solve);
  HeadPose pose, before;  // the last two frames' poses
  bool have_before = false;
  RowMatrixX3d disp = RowMatrixX3d::Zero(rig.num_features(), 3);
  bool fresh = true;
  Progress progress("track", static_cast<long long>(names.size()));
  for (size_t i = 0; i < names.size(); ++i) {
    t0 = std::chrono::steady_clock::now();
    const Mesh frame = load(static_cast<int>(i));
    result.seconds.load += Seconds(t0);
    TrackedFrame tf;
    tf.name = names[i];
    tf.start = "previous";
    // The head keeps its velocity: start from the last pose moved as it moved last.
    HeadPose start = pose;
    if (have_before && !fresh) {
      HeadPose inverse;
      inverse.rotation = before.rotation.transpose();
      inverse.translation = -(inverse.rotation * before.translation);
      start = Compose(Compose(pose, inverse), pose);
    }
    std::vector<Landmark> lm;
    if (fresh || o.landmarks_every_frame) {
      t0 = std::chrono::steady_clock::now();
      try {
        lm = DetectLandmarks(frame, o.landmarks);
      } catch (const InvalidInput& e) {
        if (fresh)
          throw InvalidInput("frame '" + names[i] + "' is not a face (" + e.what() +
                             "), TrackTake; check the take");
      }
      result.seconds.landmarks += Seconds(t0);
    }
    if (fresh) {
      HeadPose p;
      if (PoseFromLandmarks(result.rest_landmarks, lm, &p)) {
        start = p;
        tf.start = "landmarks";
      } else if (i == 0) {
        start = HeadPose();
        start.translation = Centroid(frame.V) - Centroid(rig.rest.V);
        tf.start = "centroid";
      }
      disp.setZero();
    }
    t0 = std::chrono::steady_clock::now();
    const FrameSurface surface(frame);
    result.seconds.surface += Seconds(t0);
    t0 = std::chrono::steady_clock::now();
    const RowMatrixX3d previous = disp;
    TrackFrameOptions frame_options = o.frame;
    if (fresh) {
      frame_options.iterations += o.fresh_pose_rounds;
      frame_options.pose_rounds += o.fresh_pose_rounds;
    }
    const FrameFit fit = TrackFrame(model, surface, start, disp, fresh ? nullptr : &previous,
                                    LandmarkPulls(result.rest_landmarks, lm), frame_options);
    result.seconds.fit += Seconds(t0);
    tf.pose = fit.pose;
    tf.displacements = fit.displacements;
    tf.positions = rig.FeatureRestPositions() + fit.displacements;
    tf.median_mm = fit.median_mm;
    tf.p95_mm = fit.p95_mm;
    tf.coverage = fit.coverage;
    if (fit.p95_mm > o.flag_p95_mm) tf.flags.push_back("residual");
    if (fit.coverage < o.flag_coverage) tf.flags.push_back("coverage");
    if (i == 0 && fit.coverage == 0)
      throw InvalidInput("frame '" + names[i] + "' has no surface within " +
                         std::to_string(o.frame.max_distance_mm) +
                         " mm of the rig after the start pose, TrackTake; check the take's units "
                         "and that the rig is this actor's");
    if (o.dense) {
      t0 = std::chrono::steady_clock::now();
      Mesh posed = rig.rest;
      posed.N.resize(0, 3);
      const RowMatrixX3d X = model.eval.Apply(fit.displacements);
      for (int v = 0; v < rig.num_vertices(); ++v)
        posed.V.row(v) = fit.pose.Apply(X.row(v).transpose()).transpose();
      const Registration reg = RegisterNonRigid(posed, frame, {}, {}, o.dense_options);
      tf.dense.resize(reg.V.rows(), 3);
      for (Eigen::Index v = 0; v < reg.V.rows(); ++v)
        tf.dense.row(v) = fit.pose.Inverse(reg.V.row(v).transpose()).transpose();
      result.seconds.dense += Seconds(t0);
    }
    fresh = !tf.flags.empty();
    result.flagged += fresh ? 1 : 0;
    before = pose;
    have_before = i > 0 && !fresh;
    pose = fit.pose;
    disp = fit.displacements;
    result.frames.push_back(std::move(tf));
    progress.Update(static_cast<long long>(i + 1));
  }
  progress.Finish();
  return result;
}

}  // namespace facerig
