// The closest point of a triangle to a point (Ericson, Real-Time Collision Detection 5.1.5),
// for the distance queries of capture scoring, surface location and registration.
#pragma once

#include <Eigen/Core>

namespace facerig {

/// Closest point on triangle (a, b, c) to p; a degenerate triangle (zero area) gives a vertex
/// or edge point, never a division by zero.
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

}  // namespace facerig
