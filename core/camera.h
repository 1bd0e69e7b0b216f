// Pinhole cameras with OpenCV radial-tangential distortion, and their files.
//
// Conventions (identical to OpenCV's, so cv::projectPoints, cv::stereoRectify and friends take
// these numbers unchanged):
//  - camera frame: x right, y down, z forward (the camera looks along +z); millimetres;
//  - pixel (u, v): u to the right, v down; the *centre* of the top-left pixel is (0, 0);
//  - `cam_from_world` maps world points into the camera frame (COLMAP's name; OpenCV's R, t);
//  - distortion `dist` = (k1, k2, p1, p2, k3), applied to normalized coordinates (x/z, y/z).
// COLMAP puts the centre of the top-left pixel at (0.5, 0.5); the COLMAP readers and writers
// below convert (cx_colmap = cx_opencv + 0.5), so a camera round-trips exactly.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <string>
#include <vector>

namespace cv {
class FileStorage;
}

namespace facerig {

/// Largest image side (pixels) a COLMAP camera may declare, in text and binary models.
inline constexpr int kMaxColmapImageSide = 1000000;

using Distortion5d = Eigen::Matrix<double, 5, 1>;

struct PinholeCamera {
  /// Image size in pixels.
  int width = 0;
  int height = 0;
  /// Intrinsics [fx s cx; 0 fy cy; 0 0 1] (pixels).
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  /// (k1, k2, p1, p2, k3), OpenCV radial-tangential; all zero means no distortion.
  Distortion5d dist = Distortion5d::Zero();
  /// Rigid transform from world to camera frame (mm).
  Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();

  /// Builds a camera with square pixels and the principal point at the image centre
  /// ((width - 1) / 2, (height - 1) / 2), no distortion, identity pose.
  static PinholeCamera FromFocal(int width, int height, double focal_px);

  bool HasDistortion() const { return dist.cwiseAbs().maxCoeff() > 0.0; }
  /// Camera centre in world coordinates (mm).
  Eigen::Vector3d center() const;
  /// Unit viewing direction (+z of the camera) in world coordinates.
  Eigen::Vector3d forward() const;

  /// Applies the distortion to normalized coordinates (x/z, y/z).
  Eigen::Vector2d Distort(const Eigen::Vector2d& normalized) const;
  /// Inverts Distort by Newton iterations (exact to ~1e-12 inside the image).
  Eigen::Vector2d Undistort(const Eigen::Vector2d& distorted) const;

  /// World point -> pixel (with distortion). Returns false (and leaves outputs untouched)
  /// when the point is not in front of the camera (camera z <= 1e-9 mm). `depth` receives the
  /// camera-frame z (mm), not the range. The pixel may lie outside the image.
  bool Project(const Eigen::Vector3d& point_world, Eigen::Vector2d* pixel,
               double* depth = nullptr) const;
  /// Camera-frame point -> pixel (with distortion); the point must have z > 0.
  Eigen::Vector2d ProjectCameraPoint(const Eigen::Vector3d& point_cam) const;
  /// The world point at camera-frame depth z = `depth` (mm) seen at `pixel` (undistorts).
  Eigen::Vector3d Unproject(const Eigen::Vector2d& pixel, double depth) const;
  /// Unit ray direction in world coordinates through `pixel` (from center()).
  Eigen::Vector3d RayDirection(const Eigen::Vector2d& pixel) const;

  /// True if the size is positive, K is upper triangular with positive finite focal lengths,
  /// every number is finite and the rotation is orthonormal (1e-6).
  bool Check() const;
  /// Throws InvalidInput "<what>: <reason>; ..." unless Check().
  void Validate(const std::string& what) const;
};

/// The pixel (column `u`, row `v`) nearest to image point `px`, when it lies in a
/// `width` x `height` image; false when it does not. Coordinates that are NaN, infinite or
/// far outside (a point just in front of the camera) are compared as doubles before any
/// conversion, so they are refused rather than overflowing into a valid index.
inline bool NearestPixel(const Eigen::Vector2d& px, int width, int height, int* u, int* v) {
  if (!(px.x() > -0.5 && px.y() > -0.5 && px.x() < width - 0.5 && px.y() < height - 0.5))
    return false;
  *u = static_cast<int>(std::lround(px.x()));
  *v = static_cast<int>(std::lround(px.y()));
  return *u >= 0 && *v >= 0 && *u < width && *v < height;
}

/// cam_from_world for a camera at `eye` looking at `target`, with world direction `up`
/// appearing upward in the image (image y points along -up). Throws InvalidInput if eye ==
/// target or up is parallel to the viewing direction.
Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up);

// ---------------------------------------------------------------------------------------------
// OpenCV YAML (cv::FileStorage).
//
// Single-camera file: K (3x3), D (1x5: k1 k2 p1 p2 k3), R (3x3), t (3x1) with (R, t) =
// cam_from_world, width, height.
//
// Rig files (written by fixtures/capture_rigs and read by capture/) store each camera under
// suffixed keys K<s>, D<s>, R<s>w, t<s>w (cam_from_world), plus image sizes:
//  - stereo:            image_width, image_height, K1 D1 R1w t1w, K2 D2 R2w t2w, and R, T =
//                       right_from_left (x_right = R x_left + T, as cv::stereoCalibrate).
//  - structured light:  cameras as stereo (1 = cam0, 2 = cam1, R/T = cam1_from_cam0), projector
//                       Kp Dp Rpw tpw, projector_width, projector_height, and Rp, Tp =
//                       projector_from_cam0.
//  - multi-view:        num_cameras, image_width, image_height, and for i = 0..n-1 with two
//                       digits: K_00 D_00 R_00w t_00w, names name_00 (image file name).
// Readers throw IoError if the file cannot be opened and InvalidInput naming file and key if
// a key is missing, has the wrong size or holds a non-finite number.
// ---------------------------------------------------------------------------------------------

/// Writes a single-camera YAML file atomically.
void WriteCameraYaml(const std::string& path, const PinholeCamera& camera);
/// Reads a single-camera YAML file.
PinholeCamera ReadCameraYaml(const std::string& path);

struct StereoCalibration {
  PinholeCamera left;   ///< camera 1
  PinholeCamera right;  ///< camera 2
  /// right_from_left rotation and translation (mm), consistent with the two poses.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d T = Eigen::Vector3d::Zero();
};
/// Fills R, T from the two poses.
StereoCalibration MakeStereoCalibration(const PinholeCamera& left, const PinholeCamera& right);
void WriteStereoCalibrationYaml(const std::string& path, const StereoCalibration& calib);
StereoCalibration ReadStereoCalibrationYaml(const std::string& path);

struct StructuredLightCalibration {
  PinholeCamera cam0;
  PinholeCamera cam1;
  /// The projector as a camera used in reverse (its image is the pattern).
  PinholeCamera projector;
};
void WriteStructuredLightCalibrationYaml(const std::string& path,
                                         const StructuredLightCalibration& calib);
StructuredLightCalibration ReadStructuredLightCalibrationYaml(const std::string& path);

/// A camera with the name of its image file (relative to the capture folder's images/).
struct NamedCamera {
  std::string name;
  PinholeCamera camera;
};
void WriteMultiviewCalibrationYaml(const std::string& path, const std::vector<NamedCamera>& cams);
std::vector<NamedCamera> ReadMultiviewCalibrationYaml(const std::string& path);

/// Reads the matrix under `key` from an open FileStorage, checks it is rows x cols (a vector of
/// rows*cols elements is accepted when rows or cols is 1) and finite; returns it as CV_64F-backed
/// Eigen matrix. Throws InvalidInput naming `file` and `key` otherwise.
Eigen::MatrixXd ReadYamlMatrix(const cv::FileStorage& fs, const std::string& key, int rows,
                               int cols, const std::string& file);
/// Reads an integer under `key`; throws InvalidInput naming file and key if missing.
int ReadYamlInt(const cv::FileStorage& fs, const std::string& key, const std::string& file);

// ---------------------------------------------------------------------------------------------
// COLMAP text model (cameras.txt, images.txt, points3D.txt).
// cameras.txt: CAMERA_ID MODEL WIDTH HEIGHT PARAMS... (SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL,
// RADIAL, OPENCV, FULL_OPENCV with k4..k6 = 0 are read; PINHOLE, OPENCV, or FULL_OPENCV when
// k3 != 0 are written). images.txt: IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME, then a line of
// 2D points (written empty, ignored on reading); (q, t) = cam_from_world. Ids need not be
// contiguous.
// ---------------------------------------------------------------------------------------------

struct ColmapImage {
  int image_id = 0;
  int camera_id = 0;
  std::string name;
  Eigen::Isometry3d cam_from_world = Eigen::Isometry3d::Identity();
};

/// Reads cameras.txt: camera id -> intrinsics (pose left identity). Throws InvalidInput naming
/// file and line on a malformed line or an unsupported model, IoError if unreadable.
std::map<int, PinholeCamera> ReadColmapCamerasText(const std::string& path);
/// Reads images.txt (points lines are skipped).
std::vector<ColmapImage> ReadColmapImagesText(const std::string& path);
/// Reads `dir`/cameras.txt and `dir`/images.txt and returns one posed camera per image, in
/// the order of images.txt. Throws InvalidInput if an image names an unknown camera id.
std::vector<NamedCamera> ReadColmapModelText(const std::string& dir);
/// Writes `dir`/cameras.txt (one camera per image, ids 1..n), images.txt (ids 1..n, empty
/// points lines) and an empty points3D.txt, atomically; `dir` must exist.
void WriteColmapModelText(const std::string& dir, const std::vector<NamedCamera>& cams);

}  // namespace facerig
