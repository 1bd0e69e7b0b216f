// The actor's head motion carried onto an exported character.
//
// A tracked take gives, per frame, the head pose take = R_k * rig + t_k (retarget/motion_io.h).
// An exported character keeps its own frame, so it receives the motion relative to the take's
// first frame, as a rotation about its own pivot: per frame k, with D_k = R_0^T R_k,
//   actor:  x -> D_k (x - a) + a + s_k,   s_k = R_0^T (R_k a + t_k - R_0 a - t_0)
//   target: y -> D_k (y - b) + b + s_k
// where a and b are the actor's and the target's pivots (their rest bounding-box centres). The
// first frame is the identity. Units: the rig frames' (mm).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/mesh.h"
#include "retarget/motion_io.h"

namespace facerig {

/// The centre of `V`'s bounding box (the pivot of the head motion).
Eigen::Vector3d BoundingBoxCentre(const RowMatrixX3d& V);

/// Per frame the rigid motion (x -> rotation * x + translation) of the target's frame that
/// carries the actor's head motion relative to frame 0, about the pivots above. Empty when
/// `poses` is empty.
std::vector<MotionHeadPose> TransferHeadMotion(const std::vector<MotionHeadPose>& poses,
                                               const Eigen::Vector3d& actor_pivot,
                                               const Eigen::Vector3d& target_pivot);

}  // namespace facerig
