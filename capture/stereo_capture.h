// Dense two-view stereo: rectify (cv::stereoRectify), disparity by semi-global matching
// (cv::StereoSGBM, with its left-right check), sub-pixel refinement, reprojection to the
// calibration's world frame (mm), colour from the left image, and a mesh of the organised grid
// cut at depth discontinuities (capture/organized_mesh.h).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>

#include "capture/organized_mesh.h"
#include "core/camera.h"
#include "core/mesh.h"

namespace facerig {

struct StereoCaptureOptions {
  /// Depth range searched for the disparity (mm along the rectified axis). 0 < min < max.
  double min_depth_mm = 250.0;
  double max_depth_mm = 1500.0;
  /// The disparity range is first found on images downscaled by this factor (>= 1; 1 searches
  /// the whole depth range at full resolution).
  int coarse_factor = 4;
  /// SGBM matching block size (odd, 1..11). Small blocks keep matching on surfaces the two
  /// cameras see foreshortened differently (the sides of the face, 70..85 degrees from the
  /// normal), where a 5x5 block no longer fits both views.
  int block_size = 3;
  /// SGBM uniqueness margin (percent, 0..100) and left-right check tolerance (pixels, >= 0).
  int uniqueness_ratio = 5;
  int disp12_max_diff = 1;
  /// Speckle filter: regions under this many pixels whose disparity varies by more than
  /// speckle_range pixels between neighbours are removed (0 = off). A surface seen at a
  /// grazing angle changes disparity by 2..3 pixels per pixel: a range of 2 breaks it up.
  int speckle_window = 400;
  int speckle_range = 4;
  /// Optional ximgproc DisparityWLSFilter (edge-aware smoothing guided by the left image, with
  /// the left-right confidence of a right-view matcher); pixels whose confidence (0..255) is
  /// below `wls_min_confidence` are dropped. Off by default: on the synthetic fixture it
  /// lowers coverage and does not improve accuracy (docs/accuracy/capture.md).
  bool wls_filter = false;
  double wls_lambda = 8000.0;
  double wls_sigma_color = 1.5;
  double wls_min_confidence = 128.0;
  /// Refine each disparity to sub-pixel precision by a Gauss-Newton (Lucas-Kanade) fit of a
  /// window of `refine_window` pixels (odd, >= 3); off when false.
  bool subpixel_refine = true;
  int refine_window = 9;
  /// Pixels whose local intensity standard deviation (5x5 box, 8-bit levels) is below this are
  /// dropped as unreliable (no texture, e.g. the background). >= 0.
  double min_texture = 3.0;
  /// Flying pixels at depth discontinuities: pixels within `edge_erosion` pixels (>= 0) of a
  /// disparity step are dropped. A step between neighbours is a discontinuity when it implies
  /// a surface seen more obliquely than `max_step_factor` times its facing spacing (> 1; the
  /// step exceeds max_step_factor * d / f pixels, i.e. the depth step exceeds that many pixel
  /// footprints: 64 is about 89 degrees from the normal, 16 mm at 500 mm) and it disagrees by
  /// as much with the disparity slope on both sides (a steep but smooth surface is not a
  /// discontinuity).
  int edge_erosion = 1;
  double max_step_factor = 64.0;
  /// Grid meshing; its pixel_angle is set from the rectified focal length. Edges up to 24
  /// footprints (surfaces seen up to about 87.5 degrees from the normal) and 8 mm are kept.
  OrganizedMeshOptions mesh = [] {
    OrganizedMeshOptions m;
    m.max_edge_factor = 24.0;
    m.max_edge_mm = 8.0;
    return m;
  }();
  bool Check() const;
};

/// A dense stereo result on the rectified left image grid.
struct StereoPoints {
  /// H by W CV_64FC3 world coordinates (mm), NaN where no reliable disparity.
  cv::Mat points;
  /// H by W CV_8UC3 (BGR) colour of the rectified left image.
  cv::Mat colors;
  /// World position of the left camera centre.
  Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
  /// Focal length of the rectified cameras (pixels).
  double focal_px = 0.0;
  /// Number of valid points.
  int num_valid = 0;
  /// Valid pixels after each step (of the rectified left image): SGBM (with its uniqueness,
  /// left-right and speckle checks; after WLS when on), inside the original image, textured,
  /// and after the discontinuity erosion (= num_valid).
  int valid_sgbm = 0, valid_inside = 0, valid_textured = 0;
};

/// Dense points from two images (same size as the cameras) of two calibrated cameras (world
/// poses in the cameras). If `right` is actually left of `left` the roles are swapped
/// internally; the points are on the grid of whichever camera is rectified left.
/// Throws InvalidInput on mismatched sizes, bad options or an empty disparity map.
StereoPoints ComputeStereoPoints(const cv::Mat& left, const cv::Mat& right,
                                 const PinholeCamera& left_camera,
                                 const PinholeCamera& right_camera,
                                 const StereoCaptureOptions& options = {});

/// Reconstructs a coloured mesh (world frame of the calibration, mm) from in-memory images.
Mesh ReconstructStereo(const cv::Mat& left, const cv::Mat& right, const StereoCalibration& calib,
                       const StereoCaptureOptions& options = {});

/// `facerig capture --stereo DIR`: reads DIR/left.png, DIR/right.png and DIR/calibration.yml
/// (core/camera.h rig layout). IoError for missing files, InvalidInput for bad content.
Mesh CaptureStereo(const std::string& dir, const StereoCaptureOptions& options = {});

/// Reads an image (colour), throwing IoError naming the file if it cannot be read.
cv::Mat ReadImageOrThrow(const std::string& path);

}  // namespace facerig
