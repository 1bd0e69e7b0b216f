// Multi-view reconstruction from a ring of cameras: the real COLMAP command-line tools (CPU)
// calibrate/pose the cameras and give sparse points (feature_extractor, exhaustive_matcher, then
// point_triangulator with the given poses or mapper without them), dense depth comes from
// rectified neighbouring pairs (SGBM, capture/stereo_capture.h) using the poses, the depth maps
// are fused with a cross-view consistency check, and the fused cloud is meshed by Poisson
// (capture/point_cloud_mesh.h) with normals oriented to the cameras.
//
// Frames: with calibration.yml (or sparse/ with poses), everything is in that world frame
// (mm). With `use_given_poses` false, COLMAP's mapper poses are aligned to the calibration's
// camera centres by a similarity (reported); without any calibration the result is in
// COLMAP's arbitrary frame and scale (see docs/pipeline.md --units).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "capture/point_cloud_mesh.h"
#include "capture/stereo_capture.h"
#include "core/camera.h"
#include "core/mesh.h"

namespace facerig {

struct MultiviewCaptureOptions {
  /// The COLMAP executable (PATH lookup unless absolute).
  std::string colmap = "colmap";
  /// Run COLMAP at all; false skips SfM and uses the given poses only.
  bool run_colmap = true;
  /// true: point_triangulator with the calibration's poses; false: mapper (poses recovered,
  /// then aligned to the calibration's camera centres when there is a calibration).
  bool use_given_poses = true;
  /// Workspace for COLMAP's database and models; empty: a fresh temporary folder, removed
  /// afterwards.
  std::string workspace;
  /// SIFT on images downscaled to at most this size (pixels, >= 200), and its peak threshold
  /// (lower finds more features on low-contrast skin; COLMAP's default is 0.0067).
  int max_image_size = 1600;
  double sift_peak_threshold = 0.002;
  /// Threads given to COLMAP (>= 1; -1 = all).
  int num_threads = -1;
  /// Camera pairs for dense stereo: the `pairs_per_camera` neighbours with the smallest angle
  /// between optical axes within [min_pair_angle_deg, max_pair_angle_deg].
  int pairs_per_camera = 2;
  double min_pair_angle_deg = 5.0;
  double max_pair_angle_deg = 40.0;
  /// Dense matching per pair (depth range is taken from the sparse points when available).
  StereoCaptureOptions stereo;
  /// Fusion: a point is kept if at least `min_consistent` other depth maps that see it agree
  /// within `fusion_tolerance_mm` + `fusion_tolerance_rel` * depth; a point that no other map
  /// has a depth for is kept when `keep_unverified` (its pair's left-right check still holds).
  int min_consistent = 1;
  bool keep_unverified = true;
  double fusion_tolerance_mm = 1.0;
  double fusion_tolerance_rel = 0.002;
  /// Fused points are averaged per voxel of this size before Poisson (mm, > 0).
  double voxel_mm = 0.6;
  PointCloudMeshOptions mesh;
  bool Check() const;
};

/// A similarity dst = scale * R * src + t.
struct Similarity3 {
  double scale = 1.0;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const { return scale * R * p + t; }
};
/// Least-squares similarity (Umeyama) mapping src onto dst (#N by 3 each, N >= 3).
Similarity3 AlignSimilarity(const std::vector<Eigen::Vector3d>& src,
                            const std::vector<Eigen::Vector3d>& dst);

struct MultiviewResult {
  Mesh mesh;
  /// The cameras used for dense stereo (calibration's, or COLMAP's aligned ones).
  std::vector<NamedCamera> cameras;
  /// COLMAP's recovered cameras in the output frame (empty if COLMAP did not run), in the
  /// order of `cameras`; with mapper: after the similarity alignment.
  std::vector<NamedCamera> colmap_cameras;
  Similarity3 alignment;
  /// After alignment: RMS and max distance of COLMAP's camera centres to the calibration's
  /// (mm); -1 when not measured.
  double centre_rms_mm = -1.0;
  double centre_max_mm = -1.0;
  int num_sparse_points = 0;
  int num_fused_points = 0;
  int num_pairs = 0;
};

/// Runs the whole chain on DIR (images/cam_XX.png, calibration.yml and/or sparse/ model).
/// Throws IoError for missing files or a COLMAP run that fails (with its log's tail),
/// InvalidInput for bad content, SolverError when COLMAP registers too few images.
MultiviewResult ReconstructMultiview(const std::string& dir,
                                     const MultiviewCaptureOptions& options = {});

/// `facerig capture --multiview DIR`.
Mesh CaptureMultiview(const std::string& dir, const MultiviewCaptureOptions& options = {});

}  // namespace facerig
