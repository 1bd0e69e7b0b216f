// Accuracy of a reconstruction against a ground-truth mesh: distances from the reconstruction
// to the truth (median, 95th percentile) and coverage (share of the visible ground-truth area
// within a threshold of the reconstruction). Both meshes in the same frame, millimetres.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/camera.h"
#include "core/closest_point.h"
#include "core/mesh.h"

namespace facerig {

/// Exact point-to-triangle-mesh distance queries over a uniform grid of triangle buckets.
class MeshDistanceQuery {
 public:
  /// `mesh` must outlive the query. Distances beyond `max_distance_mm` are not searched:
  /// Distance() returns max_distance_mm (and no closest face) for farther points.
  MeshDistanceQuery(const Mesh& mesh, double max_distance_mm);
  /// Distance (mm) from `point` to the nearest face; `face` receives its index or -1.
  double Distance(const Eigen::Vector3d& point, int* face = nullptr,
                  Eigen::Vector3d* closest = nullptr) const;
  /// True if some face lies within `radius` (mm) of `point`; stops at the first one found.
  bool AnyWithin(const Eigen::Vector3d& point, double radius) const;

 private:
  const Mesh& mesh_;
  double max_distance_;
  double cell_;
  Eigen::Vector3d origin_;
  Eigen::Vector3i dims_;
  std::vector<int> cell_start_;  // CSR over cells, size prod(dims) + 1
  std::vector<int> cell_faces_;
};

struct SurfaceDistanceOptions {
  /// Coverage counts ground-truth area within this distance of the reconstruction (mm). > 0.
  double coverage_threshold_mm = 2.0;
  /// Distances are searched up to this (mm) and clamped to it. > coverage_threshold_mm.
  double max_distance_mm = 20.0;
  /// Ground-truth faces are sampled with about this spacing for coverage (mm). > 0.
  double sample_spacing_mm = 1.0;
  bool Check() const;
};

struct SurfaceDistanceReport {
  /// Over the reconstruction's vertices whose nearest ground-truth face is in the region (mm).
  double median_mm = 0.0;
  double p95_mm = 0.0;
  double mean_mm = 0.0;
  double max_mm = 0.0;
  int num_points = 0;
  /// Share (0..1) of the region's ground-truth area within coverage_threshold_mm.
  double coverage = 0.0;
  /// Area of the ground-truth region (mm^2).
  double region_area_mm2 = 0.0;
};

/// Measures `reconstruction` against `truth`.
/// @param truth_region  #F(truth) flags of the faces to evaluate (the face region seen by the
///                      cameras, e.g. from FacesVisibleFrom), or empty for all faces.
/// Throws InvalidInput on empty meshes, a region of the wrong size or bad options.
SurfaceDistanceReport MeasureSurfaceDistance(const Mesh& reconstruction, const Mesh& truth,
                                             const std::vector<bool>& truth_region,
                                             const SurfaceDistanceOptions& options = {});

/// #F flags: true for faces of `mesh` that cover at least `min_pixels` pixels in at least
/// `min_views` of the cameras' renders (z-buffered, so occluded faces are false), seen at most
/// `max_view_angle_deg` from their normal (90: any front or back side).
std::vector<bool> FacesVisibleFrom(const Mesh& mesh, const std::vector<PinholeCamera>& cameras,
                                   int min_views = 1, int min_pixels = 1,
                                   double max_view_angle_deg = 90.0);

}  // namespace facerig
