// Geometric segmentation (the paper's "geometric method") and the per-segment geometry that
// the fit reuses: base plane, splitting planes from the slerp of neighbouring normals, the
// pyramid apex of eq. (1), the apex projection of eq. (2) and the barycentrics of eq. (3).
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <vector>

#include "core/mesh.h"

namespace facerig {

/// Planes of one segment (triangle of features A, B, C = corners 0, 1, 2).
struct SegmentPlanes {
  /// Unit normal of the base plane (through A, B, C), oriented like the mesh faces.
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  /// Unit inward normal of the splitting plane through side k (corners k, k+1); the plane
  /// contains the side and the slerp (t = 1/2) of this segment's and the neighbour's normals
  /// (this segment's normal alone on the border).
  std::array<Eigen::Vector3d, 3> side_normal;
  /// Apex of the pyramid (eq. 1), meaningful when !apex_at_infinity.
  Eigen::Vector3d apex = Eigen::Vector3d::Zero();
  /// The three splitting planes are (nearly) parallel to one line (flat surface): eq. (1)
  /// has no solution and the projection of eq. (2) becomes orthogonal along `normal`.
  bool apex_at_infinity = true;
  /// Corners are (nearly) collinear or coincide: no plane, no barycentrics.
  bool degenerate = false;
};

/// Eq. (1): the point common to the planes through points p[i] with normals n[i]. Returns
/// false (and leaves *apex) when the planes do not meet in one point
/// (|n0 . (n1 x n2)| < 1e-9).
bool ApexFromPlanes(const std::array<Eigen::Vector3d, 3>& p,
                    const std::array<Eigen::Vector3d, 3>& n, Eigen::Vector3d* apex);

/// Planes of every segment. `corners` #F by 3 feature positions (mm); `triangles` #S by 3
/// feature indices; `neighbors` #S by 3 from ComputeTriangleNeighbors().
std::vector<SegmentPlanes> ComputeSegmentPlanes(const RowMatrixX3d& corners,
                                                const RowMatrixX3i& triangles,
                                                const RowMatrixX3i& neighbors);

/// Eq. (2): projects v from the apex onto the base plane (orthogonally when the apex is at
/// infinity, v lies on the apex-parallel plane, or v is behind the apex).
Eigen::Vector3d ProjectToBase(const SegmentPlanes& planes, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& v);

/// Eq. (3): barycentrics (a, b, c), a + b + c = 1, of a point of the base plane, computed in
/// the plane's own 2-D frame. Degenerate triangles return the corner nearest to the point.
Eigen::Vector3d Barycentrics(const SegmentPlanes& planes, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                             const Eigen::Vector3d& point);

/// Smallest signed distance (mm) from v to the three splitting planes, positive inside the
/// pyramid (v belongs to the segment when >= 0).
double PyramidMargin(const SegmentPlanes& planes, const Eigen::Vector3d& a,
                     const Eigen::Vector3d& b, const Eigen::Vector3d& c, const Eigen::Vector3d& v);

struct PlaneSegmentation {
  /// #V segment whose pyramid contains the vertex (-1: none of the candidates').
  std::vector<int> vertex_segment;
  /// #V number of candidate pyramids containing the vertex (ambiguity when > 1).
  std::vector<int> containing;
  /// #V best pyramid margin (mm) over the candidates, and the segment giving it.
  std::vector<double> best_margin;
  std::vector<int> best_segment;
  /// #V segment of least violation among those with the vertex's own Voronoi feature as a
  /// corner (-1: none). (SegmentMesh no longer uses it as the fallback for vertices outside
  /// every pyramid: near a mouth corner the corner feature's segments lie on both lips, so it
  /// picked the other lip; those vertices are grown over the surface instead.)
  std::vector<int> local_segment;
};

/// Geometric assignment. Candidates for a vertex are the segments around its Voronoi cell's
/// feature (`vertex_cell`, #V) and that feature's segmentation neighbours (a pyramid test is
/// only meaningful near its segment; this also keeps the cost linear). Among several
/// containing pyramids the deepest wins here; SegmentMesh() resolves them topologically.
PlaneSegmentation SegmentByPlanes(const Mesh& mesh, const RowMatrixX3d& corners,
                                  const RowMatrixX3i& triangles,
                                  const std::vector<SegmentPlanes>& planes,
                                  const std::vector<int>& vertex_cell,
                                  const std::vector<bool>& region);

}  // namespace facerig
