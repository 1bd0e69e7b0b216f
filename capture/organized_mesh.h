// Meshing of an organised point grid (one 3D point per pixel of a depth map or per projector
// pixel), with cuts at depth discontinuities. Our own grid triangulation in the spirit of PCL's
// OrganizedFastMesh (TRIANGLE_ADAPTIVE_CUT): each 2x2 cell of valid points gives two triangles
// unless an edge is too long for its depth (a jump between foreground and background).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "core/mesh.h"

namespace facerig {

struct OrganizedMeshOptions {
  /// An edge between neighbouring grid points is cut when its length exceeds
  /// `max_edge_factor` times the expected spacing at that depth (depth * pixel angle), i.e. it
  /// is seen this many times more obliquely than a surface facing the camera. >= 1.
  double max_edge_factor = 8.0;
  /// ... and always cut above this absolute length (mm). > 0.
  double max_edge_mm = 5.0;
  /// Angular size of one grid step (radians), typically 1 / focal length in pixels. > 0.
  double pixel_angle = 1.0 / 1500.0;
  /// Drop connected pieces with fewer faces than this (floating specks). >= 0.
  int min_component_faces = 50;
  bool Check() const;
};

/// Triangulates a grid of points.
/// @param points   H by W CV_64FC3 or CV_32FC3, world coordinates (mm); NaN marks missing.
/// @param colors   empty, or H by W CV_8UC3 (BGR) colour per grid point.
/// @param viewpoint  world position of the camera the grid was seen from; faces are wound
///                   counter-clockwise seen from it (normals toward the viewer).
/// Returns a mesh with only the used vertices (colours RGB when given).
Mesh MeshOrganizedPoints(const cv::Mat& points, const cv::Mat& colors,
                         const Eigen::Vector3d& viewpoint,
                         const OrganizedMeshOptions& options = OrganizedMeshOptions());

/// Keeps only the faces of connected pieces (sharing vertices) with at least `min_faces`
/// faces; unused vertices are dropped.
Mesh RemoveSmallComponents(const Mesh& mesh, int min_faces);

}  // namespace facerig
