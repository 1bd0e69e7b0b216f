#include "retarget/motion_join.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <set>

#include "core/errors.h"
#include "core/safe_path.h"

namespace facerig {

bool MotionJoinOptions::Check() const {
  if (!(step_factor >= 1 && std::isfinite(step_factor)))
    throw InvalidInput("step factor must be at least 1, motion join options");
  if (!(floor_deg >= 0 && floor_mm >= 0 && std::isfinite(floor_deg) && std::isfinite(floor_mm)))
    throw InvalidInput("step floors must be finite and not negative, motion join options");
  return true;
}

PoseStep HeadPoseStep(const MotionHeadPose& a, const MotionHeadPose& b,
                      const Eigen::Vector3d& centre) {
  PoseStep s;
  s.deg = Eigen::AngleAxisd(b.rotation * a.rotation.transpose()).angle() * 180.0 / M_PI;
  s.mm = ((b.rotation * centre + b.translation) - (a.rotation * centre + a.translation)).norm();
  return s;
}

namespace {

void CheckSameLayout(const FeatureMotion& first, const FeatureMotion& part,
                     const std::string& where) {
  if (part.ids != first.ids || part.num_features() != first.num_features())
    throw InvalidInput("chunk's features differ from the first chunk's, " + where +
                       "; join chunks tracked with one rig");
  if (part.head_poses.empty() != first.head_poses.empty() ||
      part.fits.empty() != first.fits.empty())
    throw InvalidInput("chunk has head poses or fits where the first has none (or the reverse), " +
                       where + "; join chunks of one `facerig track` run");
}

}  // namespace

MotionJoinResult JoinMotions(const std::vector<FeatureMotion>& parts,
                             const std::vector<std::string>& where,
                             const MotionJoinOptions& options) {
  options.Check();
  if (parts.empty() || parts.size() != where.size())
    throw InvalidInput("no chunks to join, --in; give the chunks' motion files in order");
  MotionJoinResult r;
  FeatureMotion& m = r.motion;
  m.ids = parts[0].ids;
  std::vector<size_t> starts;  // first frame of each chunk in the joined motion
  std::set<std::string> names;
  for (size_t p = 0; p < parts.size(); ++p) {
    const FeatureMotion& part = parts[p];
    ValidateMotion(part, where[p]);
    CheckSameLayout(parts[0], part, where[p]);
    starts.push_back(m.frames.size());
    for (int f = 0; f < part.num_frames(); ++f) {
      if (!names.insert(part.frame_names[f]).second)
        throw InvalidInput("frame '" + PrintableName(part.frame_names[f]) +
                           "' is in two chunks, " + where[p] +
                           "; join chunks that do not overlap");
      m.frame_names.push_back(part.frame_names[f]);
      m.frames.push_back(part.frames[f]);
      if (!part.head_poses.empty()) m.head_poses.push_back(part.head_poses[f]);
      if (!part.fits.empty()) m.fits.push_back(part.fits[f]);
    }
  }
  if (m.head_poses.empty()) return r;
  const Eigen::Vector3d centre = m.frames[0].colwise().mean().transpose();
  std::vector<bool> border(m.frames.size(), false);
  for (size_t p = 1; p < starts.size(); ++p) border[starts[p]] = true;
  std::vector<PoseStep> steps(m.frames.size());
  for (size_t f = 1; f < m.frames.size(); ++f) {
    steps[f] = HeadPoseStep(m.head_poses[f - 1], m.head_poses[f], centre);
    if (border[f]) continue;
    r.max_inner.deg = std::max(r.max_inner.deg, steps[f].deg);
    r.max_inner.mm = std::max(r.max_inner.mm, steps[f].mm);
  }
  for (size_t p = 1; p < starts.size(); ++p) {
    MotionJoinBorder b;
    b.frame = m.frame_names[starts[p]];
    b.step = steps[starts[p]];
    b.flagged = b.step.deg > options.step_factor * r.max_inner.deg + options.floor_deg ||
                b.step.mm > options.step_factor * r.max_inner.mm + options.floor_mm;
    r.flagged += b.flagged ? 1 : 0;
    r.borders.push_back(b);
  }
  return r;
}

}  // namespace facerig
