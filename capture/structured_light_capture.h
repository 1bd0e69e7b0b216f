// Structured-light reconstruction: Gray-code captures of a calibrated projector seen by two
// calibrated cameras. Each camera pixel is decoded to projector (column, row) with the code
// of OpenCV's structured_light::GrayCodePattern (the patterns it generates for the projector
// size, each followed by its inverse); the integer codes are refined to sub-pixel projector
// coordinates by a robust local plane fit (the code varies smoothly over a surface), each
// cam0 pixel is triangulated with the projector (least-squares reprojection along the
// camera ray), cam1 confirms each point (its decoded code at the point's projection must
// agree), colour comes from cam0's white frame, and the cam0 grid is meshed with cuts at depth
// discontinuities.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "capture/organized_mesh.h"
#include "core/camera.h"
#include "core/mesh.h"

namespace facerig {

struct StructuredLightCaptureOptions {
  /// A pixel is lit if white - black >= this (8-bit levels, 0..255).
  int black_threshold = 20;
  /// A bit is reliable if |pattern - inverse| >= this (8-bit levels, 0..255).
  int white_threshold = 3;
  /// Side of the window of the sub-pixel plane fit (odd, 1 = no refinement, <= 15).
  int fit_window = 7;
  /// Reject points whose code in cam1 differs by more than this (projector pixels, > 0);
  /// `use_cam1` false skips the check (cam1 images are then not read).
  bool use_cam1 = true;
  double cam1_tolerance_px = 2.0;
  /// Use phase-shift frames when present; their minimum modulation (8-bit levels, >= 0);
  /// the period used when the capture folder does not say (projector pixels, >= 2).
  bool use_phase = true;
  double min_modulation = 8.0;
  double phase_period_px = 16.0;
  /// Grid meshing; its pixel_angle is set from cam0's focal length.
  OrganizedMeshOptions mesh;
  bool Check() const;
};

/// Decoded projector coordinates of one camera.
struct DecodedCodes {
  /// H by W CV_32SC2 integer projector (column, row); (-1, -1) where undecodable.
  cv::Mat codes;
  /// Number of decoded pixels.
  int num_decoded = 0;
};

/// Largest projector side (pixels) a calibration may give: 4K projectors and below.
inline constexpr int kMaxProjectorSide = 4096;

/// The Gray-code pattern images of OpenCV's GrayCodePattern for a projector of this size, in
/// its order (pattern, inverse, pattern, inverse, ...; columns first, then rows).
std::vector<cv::Mat> GenerateGrayCodePatterns(int projector_width, int projector_height);

/// Decodes one camera's captures (`patterns` as GenerateGrayCodePatterns orders them, 8-bit
/// gray or BGR, all the same size as white and black). Throws InvalidInput on a wrong count
/// or mismatched sizes.
DecodedCodes DecodeGrayCode(const std::vector<cv::Mat>& patterns, const cv::Mat& white,
                            const cv::Mat& black, int projector_width, int projector_height,
                            const StructuredLightCaptureOptions& options = {});

/// The frames one camera captured.
struct StructuredLightFrames {
  /// The Gray-code images in GenerateGrayCodePatterns' order.
  std::vector<cv::Mat> patterns;
  cv::Mat white, black;
  /// Optional phase-shift frames I_k = 127.5 (1 + cos(2 pi u / period - 2 pi k / steps)) of the
  /// projector column u (phase_col) and row (phase_row), k = 0..steps-1; empty if none.
  std::vector<cv::Mat> phase_col, phase_row;
  double phase_period_px = 16.0;
};

/// Reads DIR/pattern_XX.png, white.png, black.png and (when `read_phase`) phase_col_KK.png /
/// phase_row_KK.png; patterns and phase frames as 8-bit gray.
StructuredLightFrames ReadStructuredLightFrames(const std::string& camera_dir,
                                                double phase_period_px = 16.0,
                                                bool read_phase = true);

/// Sub-pixel projector coordinates from phase-shift frames, unwrapped with the Gray codes:
/// H by W CV_32FC2 (column, row), -1 where either is unreliable (low modulation, or more than
/// 1.5 projector pixels from the Gray code).
cv::Mat DecodePhaseShift(const StructuredLightFrames& frames, const DecodedCodes& codes,
                         const StructuredLightCaptureOptions& options = {});

/// In-memory reconstruction (world frame of the calibration, mm). `cam1` may be empty when
/// options.use_cam1 is false. Uses the phase-shift frames when cam0 has them, else the plane
/// fit of the Gray codes.
Mesh ReconstructStructuredLight(const StructuredLightFrames& cam0,
                                const StructuredLightFrames& cam1,
                                const StructuredLightCalibration& calib,
                                const StructuredLightCaptureOptions& options = {});

/// `facerig capture --structured-light DIR`: DIR/calibration.yml, DIR/cam0/pattern_XX.png
/// (XX = 00, 01, ...), DIR/cam0/white.png, DIR/cam0/black.png, optional phase frames, and the
/// same under DIR/cam1; the phase period comes from DIR/rig.json (phase_shift.period_px) when
/// present, else options.phase_period_px.
Mesh CaptureStructuredLight(const std::string& dir,
                            const StructuredLightCaptureOptions& options = {});

}  // namespace facerig
