#include "retarget/head_motion.h"

namespace facerig {

Eigen::Vector3d BoundingBoxCentre(const RowMatrixX3d& V) {
  if (V.rows() == 0) return Eigen::Vector3d::Zero();
  return 0.5 * (V.colwise().minCoeff() + V.colwise().maxCoeff()).transpose();
}

std::vector<MotionHeadPose> TransferHeadMotion(const std::vector<MotionHeadPose>& poses,
                                               const Eigen::Vector3d& a,
                                               const Eigen::Vector3d& b) {
  std::vector<MotionHeadPose> out;
  if (poses.empty()) return out;
  const Eigen::Matrix3d R0t = poses[0].rotation.transpose();
  const Eigen::Vector3d a0 = poses[0].rotation * a + poses[0].translation;
  for (const auto& p : poses) {
    MotionHeadPose m;
    m.rotation = R0t * p.rotation;
    const Eigen::Vector3d s = R0t * (p.rotation * a + p.translation - a0);
    m.translation = b + s - m.rotation * b;
    out.push_back(m);
  }
  return out;
}

}  // namespace facerig
