#include "capture/stereo_capture.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ximgproc/disparity_filter.hpp>
#include <vector>

#include "core/errors.h"

namespace facerig {
namespace {

cv::Mat ToCvMat(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

cv::Mat ToGray(const cv::Mat& image) {
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = image;
  }
  return gray;
}

cv::Ptr<cv::StereoSGBM> MakeMatcher(int min_disp, int num_disp, const StereoCaptureOptions& o) {
  const int bs = o.block_size;
  auto sgbm = cv::StereoSGBM::create(min_disp, num_disp, bs, 8 * bs * bs, 32 * bs * bs,
                                     o.disp12_max_diff, 0, o.uniqueness_ratio, o.speckle_window,
                                     o.speckle_range, cv::StereoSGBM::MODE_SGBM_3WAY);
  return sgbm;
}

// Disparities of every pixel of `left` in [min_disp, min_disp + num_disp) (CV_16S, x16;
// unmatched: below min_disp * 16). StereoSGBM leaves the first minDisparity + numDisparities
// columns of the left image unmatched, and with zero-disparity rectification that is half
// the image: shift the right image right by min_disp and pad both images on the left by
// num_disp columns, so every column gets the full search. With `options.wls_filter` the
// result is DisparityWLSFilter's, kept where its left-right confidence is high enough.
cv::Mat MatchFullWidth(const cv::Mat& left, const cv::Mat& right, int min_disp, int num_disp,
                       const StereoCaptureOptions& o) {
  const int w = left.cols, h = left.rows;
  cv::Mat shifted(right.size(), right.type(), cv::Scalar(0));
  if (min_disp < w) {
    right(cv::Rect(0, 0, w - min_disp, h)).copyTo(shifted(cv::Rect(min_disp, 0, w - min_disp, h)));
  }
  cv::Mat lp, rp;
  cv::copyMakeBorder(left, lp, 0, 0, num_disp, 0, cv::BORDER_REPLICATE);
  cv::copyMakeBorder(shifted, rp, 0, 0, num_disp, 0, cv::BORDER_REPLICATE);
  cv::Ptr<cv::StereoSGBM> matcher = MakeMatcher(0, num_disp, o);
  cv::Mat padded;
  matcher->compute(lp, rp, padded);
  if (o.wls_filter) {
    cv::Ptr<cv::StereoMatcher> right_matcher = cv::ximgproc::createRightMatcher(matcher);
    cv::Mat right_disp, filtered;
    right_matcher->compute(rp, lp, right_disp);
    cv::Ptr<cv::ximgproc::DisparityWLSFilter> wls =
        cv::ximgproc::createDisparityWLSFilter(matcher);
    wls->setLambda(o.wls_lambda);
    wls->setSigmaColor(o.wls_sigma_color);
    wls->filter(padded, lp, filtered, right_disp);
    const cv::Mat conf = wls->getConfidenceMap();
    filtered.setTo(-16, conf < o.wls_min_confidence);
    padded = filtered;
  }
  cv::Mat disp = padded(cv::Rect(num_disp, 0, w, h)).clone();
  for (int y = 0; y < h; ++y) {
    short* row = disp.ptr<short>(y);
    for (int x = 0; x < w; ++x)
      row[x] = row[x] >= 0 ? static_cast<short>(row[x] + 16 * min_disp)
                           : static_cast<short>(16 * (min_disp - 1));
  }
  return disp;
}

// Gauss-Newton refinement of the disparity of every valid pixel: minimises the sum of squared
// differences of zero-mean windows of left(x, y) and right(x - d, y) over d.
void RefineDisparity(const cv::Mat& left, const cv::Mat& right, int window, cv::Mat* disparity) {
  cv::Mat lf, rf, gx;
  left.convertTo(lf, CV_32F);
  right.convertTo(rf, CV_32F);
  cv::Sobel(rf, gx, CV_32F, 1, 0, 1, 0.5);  // central difference
  const int h = lf.rows, w = lf.cols, r = window / 2;
  cv::parallel_for_(cv::Range(r, h - r), [&](const cv::Range& range) {
    std::vector<float> lw(window * window), rv(window * window), gv(window * window);
    for (int y = range.start; y < range.end; ++y) {
      float* drow = disparity->ptr<float>(y);
      for (int x = r; x < w - r; ++x) {
        float d = drow[x];
        if (!(d > 0) || !std::isfinite(d)) continue;
        const float d0 = d;
        double lmean = 0;
        for (int j = -r, k = 0; j <= r; ++j) {
          const float* lr = lf.ptr<float>(y + j);
          for (int i = -r; i <= r; ++i, ++k) {
            lw[k] = lr[x + i];
            lmean += lw[k];
          }
        }
        lmean /= window * window;
        bool ok = true;
        for (int iter = 0; iter < 4 && ok; ++iter) {
          const float xs0 = static_cast<float>(x) - d;
          const int xi = static_cast<int>(std::floor(xs0));
          const float a = xs0 - xi;
          if (xi - r < 0 || xi + r + 1 >= w) {
            ok = false;
            break;
          }
          double rmean = 0, gmean = 0;
          for (int j = -r, k = 0; j <= r; ++j) {
            const float* rr = rf.ptr<float>(y + j);
            const float* gr = gx.ptr<float>(y + j);
            for (int i = -r; i <= r; ++i, ++k) {
              const int xx = xi + i;
              rv[k] = (1 - a) * rr[xx] + a * rr[xx + 1];
              gv[k] = (1 - a) * gr[xx] + a * gr[xx + 1];
              rmean += rv[k];
              gmean += gv[k];
            }
          }
          rmean /= window * window;
          gmean /= window * window;
          double num = 0, den = 0;
          for (int k = 0; k < window * window; ++k) {
            const double res = (lw[k] - lmean) - (rv[k] - rmean);
            const double g = gv[k] - gmean;  // d(res)/dd = +g
            num += res * g;
            den += g * g;
          }
          if (den < 1e-6) {
            ok = false;
            break;
          }
          const double step = -num / den;
          d += static_cast<float>(std::clamp(step, -0.5, 0.5));
          if (std::abs(step) < 1e-3) break;
        }
        if (ok && std::abs(d - d0) <= 1.0f) drow[x] = d;
      }
    }
  });
}

}  // namespace

bool StereoCaptureOptions::Check() const {
  return min_depth_mm > 0 && max_depth_mm > min_depth_mm && coarse_factor >= 1 && block_size >= 1 &&
         block_size <= 11 && block_size % 2 == 1 && uniqueness_ratio >= 0 &&
         uniqueness_ratio <= 100 && disp12_max_diff >= 0 && speckle_window >= 0 &&
         speckle_range >= 0 && edge_erosion >= 0 && max_step_factor > 1 && refine_window >= 3 &&
         refine_window % 2 == 1 && min_texture >= 0 && wls_lambda >= 0 && wls_sigma_color > 0 &&
         wls_min_confidence >= 0 && wls_min_confidence <= 255 && mesh.Check();
}

cv::Mat ReadImageOrThrow(const std::string& path) {
  if (!std::filesystem::exists(path)) {
    throw IoError("image not found, " + path + "; check the capture folder");
  }
  cv::Mat image = cv::imread(path, cv::IMREAD_COLOR);
  if (image.empty()) {
    throw IoError("image cannot be decoded, " + path + "; write it as PNG");
  }
  return image;
}

namespace {

// The disparity range narrowed by a coarse match at 1/coarse_factor resolution: the 1st and
// 99th percentiles of its disparities, with a margin.
void NarrowByCoarseMatch(const cv::Mat& lg, const cv::Mat& rg, const StereoCaptureOptions& options,
                         int* min_disp_io, int* max_disp_io) {
  int& min_disp = *min_disp_io;
  int& max_disp = *max_disp_io;
  const int s = options.coarse_factor;
  cv::Mat lc, rc, dc;
  cv::resize(lg, lc, cv::Size(), 1.0 / s, 1.0 / s, cv::INTER_AREA);
  cv::resize(rg, rc, cv::Size(), 1.0 / s, 1.0 / s, cv::INTER_AREA);
  const int cmin = min_disp / s;
  const int cnum = ((max_disp / s - cmin + 1 + 15) / 16) * 16;
  if (cmin + cnum >= lc.cols) {
    throw InvalidInput(
        "stereo depth range needs disparities beyond the image width, "
        "ComputeStereoPoints; raise min_depth_mm");
  }
  StereoCaptureOptions coarse = options;
  coarse.block_size = 5;
  coarse.wls_filter = false;
  dc = MatchFullWidth(lc, rc, cmin, cnum, coarse);
  std::vector<float> values;
  for (int y = 0; y < dc.rows; ++y) {
    const short* row = dc.ptr<short>(y);
    for (int x = 0; x < dc.cols; ++x)
      if (row[x] > cmin * 16) values.push_back(row[x] / 16.0f);
  }
  if (values.size() > 50) {
    std::sort(values.begin(), values.end());
    const float lo = values[values.size() / 100];
    const float hi = values[values.size() - 1 - values.size() / 100];
    min_disp = std::max(min_disp, static_cast<int>(std::floor(lo * s)) - 2 * s - 4);
    max_disp = std::min(max_disp, static_cast<int>(std::ceil(hi * s)) + 2 * s + 4);
  }
}

// Flying pixels: drops `edge_erosion` pixels on each side of a depth discontinuity, where
// matching windows straddle two surfaces. A step between neighbours p, q is a
// discontinuity when the depth step exceeds max_step_factor pixel footprints
// (|d_q - d_p| > max_step_factor * min(d) / f) and the step is inconsistent, by as much, with
// the slope on each side (p - its other neighbour, q's next - q): the sides of the face seen
// at a grazing angle change disparity steeply but smoothly and are kept.
void EraseFlyingPixels(const StereoCaptureOptions& options, double f, cv::Mat& disparity) {
  const float invalid = std::numeric_limits<float>::quiet_NaN();
  const float factor = static_cast<float>(options.max_step_factor / f);
  const int h = disparity.rows, w = disparity.cols;
  auto value = [&](int y, int x) {
    return (y < 0 || x < 0 || y >= h || x >= w) ? invalid : disparity.at<float>(y, x);
  };
  auto discontinuity = [&](int y, int x, int dy, int dx) {
    const float d0 = value(y, x), d1 = value(y + dy, x + dx);
    if (!(d1 > 0)) return false;
    const float step = d1 - d0, limit = factor * std::min(d0, d1);
    if (!(std::abs(step) > limit)) return false;
    const float before = value(y - dy, x - dx), after = value(y + 2 * dy, x + 2 * dx);
    const bool smooth_before = before > 0 && std::abs(step - (d0 - before)) <= limit;
    const bool smooth_after = after > 0 && std::abs(step - (after - d1)) <= limit;
    return !smooth_before && !smooth_after;
  };
  cv::Mat bad(disparity.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!(disparity.at<float>(y, x) > 0)) continue;
      if (discontinuity(y, x, 0, 1) || discontinuity(y, x, 1, 0)) bad.at<uchar>(y, x) = 255;
    }
  }
  const int k = 2 * options.edge_erosion + 1;
  cv::dilate(bad, bad, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(k, k)));
  disparity.setTo(invalid, bad);
}

}  // namespace

StereoPoints ComputeStereoPoints(const cv::Mat& left_in, const cv::Mat& right_in,
                                 const PinholeCamera& left_cam, const PinholeCamera& right_cam,
                                 const StereoCaptureOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "stereo options are out of range, ComputeStereoPoints; see "
        "StereoCaptureOptions for the valid ranges");
  }
  left_cam.Validate("stereo left camera");
  right_cam.Validate("stereo right camera");
  if (left_in.empty() || right_in.empty()) {
    throw InvalidInput("stereo image is empty, ComputeStereoPoints; pass two images");
  }
  if (left_in.size() != right_in.size()) {
    throw InvalidInput("stereo images differ in size (" + std::to_string(left_in.cols) + "x" +
                       std::to_string(left_in.rows) + " vs " + std::to_string(right_in.cols) + "x" +
                       std::to_string(right_in.rows) +
                       "), ComputeStereoPoints; capture both cameras at the same size");
  }
  if (left_in.cols != left_cam.width || left_in.rows != left_cam.height ||
      right_in.cols != right_cam.width || right_in.rows != right_cam.height) {
    throw InvalidInput("stereo image size " + std::to_string(left_in.cols) + "x" +
                       std::to_string(left_in.rows) + " differs from the calibration's " +
                       std::to_string(left_cam.width) + "x" + std::to_string(left_cam.height) +
                       ", ComputeStereoPoints; use the images the calibration belongs to");
  }
  const Eigen::Isometry3d right_from_left =
      right_cam.cam_from_world * left_cam.cam_from_world.inverse();
  const cv::Size size(left_cam.width, left_cam.height);
  cv::Mat R1, R2, P1, P2, Q;
  cv::stereoRectify(ToCvMat(left_cam.K), ToCvMat(left_cam.dist), ToCvMat(right_cam.K),
                    ToCvMat(right_cam.dist), size, ToCvMat(right_from_left.linear()),
                    ToCvMat(right_from_left.translation()), R1, R2, P1, P2, Q,
                    cv::CALIB_ZERO_DISPARITY, 1.0);
  if (std::abs(P2.at<double>(1, 3)) > std::abs(P2.at<double>(0, 3))) {
    throw InvalidInput(
        "stereo baseline is vertical, ComputeStereoPoints; use a pair side by "
        "side (horizontal baseline)");
  }
  if (P2.at<double>(0, 3) > 0) {
    // The second camera is on the left: swap roles so disparities are positive.
    return ComputeStereoPoints(right_in, left_in, right_cam, left_cam, options);
  }
  cv::Mat m1x, m1y, m2x, m2y;
  cv::initUndistortRectifyMap(ToCvMat(left_cam.K), ToCvMat(left_cam.dist), R1, P1, size, CV_32FC1,
                              m1x, m1y);
  cv::initUndistortRectifyMap(ToCvMat(right_cam.K), ToCvMat(right_cam.dist), R2, P2, size, CV_32FC1,
                              m2x, m2y);
  // Pixels of the rectified left image that come from inside the original image (alpha = 1
  // leaves black borders, whose edges would look like texture).
  cv::Mat inside;
  cv::remap(cv::Mat(size, CV_8U, cv::Scalar(255)), inside, m1x, m1y, cv::INTER_NEAREST,
            cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::erode(inside, inside,
            cv::getStructuringElement(
                cv::MORPH_RECT, cv::Size(2 * options.block_size + 1, 2 * options.block_size + 1)));
  cv::Mat left_rect, right_rect;
  cv::remap(left_in, left_rect, m1x, m1y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::remap(right_in, right_rect, m2x, m2y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  const cv::Mat lg = ToGray(left_rect), rg = ToGray(right_rect);

  const double f = P1.at<double>(0, 0);
  const double baseline = -P2.at<double>(0, 3) / f;  // mm, > 0
  // Disparity of a point at depth z is f * baseline / z (zero-disparity rectification).
  // Clamped to [0, width - 1] as doubles before the cast: a min_depth_mm of 1e-300 makes the
  // quotient inf, and casting that to int would be undefined behaviour (NaN gives 0).
  const auto disparity_in_image = [&size](double d) {
    return d >= size.width - 1 ? size.width - 1 : d > 0 ? static_cast<int>(d) : 0;
  };
  int min_disp = disparity_in_image(std::floor(f * baseline / options.max_depth_mm));
  int max_disp = disparity_in_image(std::ceil(f * baseline / options.min_depth_mm));
  if (options.coarse_factor > 1) NarrowByCoarseMatch(lg, rg, options, &min_disp, &max_disp);
  const int num_disp = std::max(16, ((max_disp - min_disp + 1 + 15) / 16) * 16);
  if (min_disp + num_disp >= size.width) {
    throw InvalidInput(
        "stereo depth range needs disparities beyond the image width, "
        "ComputeStereoPoints; raise min_depth_mm");
  }
  cv::Mat disp16 = MatchFullWidth(lg, rg, min_disp, num_disp, options);
  cv::Mat disparity;
  disp16.convertTo(disparity, CV_32F, 1.0 / 16.0);
  // Drop unmatched pixels, and textureless ones (background, saturated areas).
  cv::Mat mean, sq;
  cv::Mat lgf;
  lg.convertTo(lgf, CV_32F);
  cv::boxFilter(lgf, mean, CV_32F, cv::Size(5, 5));
  cv::boxFilter(lgf.mul(lgf), sq, CV_32F, cv::Size(5, 5));
  const float invalid = std::numeric_limits<float>::quiet_NaN();
  int valid_sgbm = 0, valid_inside = 0, valid_textured = 0;
  for (int y = 0; y < disparity.rows; ++y) {
    float* d = disparity.ptr<float>(y);
    const short* d16 = disp16.ptr<short>(y);
    const float* m = mean.ptr<float>(y);
    const float* q = sq.ptr<float>(y);
    for (int x = 0; x < disparity.cols; ++x) {
      const float var = q[x] - m[x] * m[x];
      const bool matched = d16[x] > min_disp * 16 && d16[x] < (min_disp + num_disp) * 16;
      const bool in = matched && inside.at<uchar>(y, x);
      const bool textured = in && var >= options.min_texture * options.min_texture;
      valid_sgbm += matched;
      valid_inside += in;
      valid_textured += textured;
      if (!textured) d[x] = invalid;
    }
  }
  if (options.edge_erosion > 0) EraseFlyingPixels(options, f, disparity);
  if (options.subpixel_refine) RefineDisparity(lg, rg, options.refine_window, &disparity);

  // Reproject: rectified-left camera frame -> left camera frame (R1^T) -> world.
  Eigen::Matrix3d r1;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r1(i, j) = R1.at<double>(i, j);
  const Eigen::Isometry3d world_from_left = left_cam.cam_from_world.inverse();
  const Eigen::Matrix3d rot = world_from_left.linear() * r1.transpose();
  const Eigen::Vector3d trans = world_from_left.translation();
  const double cx = P1.at<double>(0, 2), cy = P1.at<double>(1, 2);
  StereoPoints out;
  out.points.create(size, CV_64FC3);
  out.colors = left_rect.channels() == 3 ? left_rect : cv::Mat();
  if (out.colors.empty()) cv::cvtColor(left_rect, out.colors, cv::COLOR_GRAY2BGR);
  out.viewpoint = left_cam.center();
  out.focal_px = f;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  int valid = 0;
  for (int y = 0; y < size.height; ++y) {
    const float* d = disparity.ptr<float>(y);
    cv::Vec3d* p = out.points.ptr<cv::Vec3d>(y);
    for (int x = 0; x < size.width; ++x) {
      if (!(d[x] > 0)) {
        p[x] = cv::Vec3d(nan, nan, nan);
        continue;
      }
      const double z = f * baseline / d[x];
      const Eigen::Vector3d pr((x - cx) * z / f, (y - cy) * z / f, z);
      const Eigen::Vector3d pw = rot * pr + trans;
      p[x] = cv::Vec3d(pw.x(), pw.y(), pw.z());
      ++valid;
    }
  }
  out.num_valid = valid;
  out.valid_sgbm = valid_sgbm;
  out.valid_inside = valid_inside;
  out.valid_textured = valid_textured;
  if (valid == 0) {
    throw InvalidInput(
        "stereo disparity is empty (no pixel matched), ComputeStereoPoints; check "
        "that the images overlap, are textured, and match the calibration");
  }
  return out;
}

Mesh ReconstructStereo(const cv::Mat& left, const cv::Mat& right, const StereoCalibration& calib,
                       const StereoCaptureOptions& options) {
  const StereoPoints sp = ComputeStereoPoints(left, right, calib.left, calib.right, options);
  OrganizedMeshOptions mo = options.mesh;
  mo.pixel_angle = 1.0 / sp.focal_px;
  Mesh mesh = MeshOrganizedPoints(sp.points, sp.colors, sp.viewpoint, mo);
  if (mesh.num_faces() == 0) {
    throw InvalidInput(
        "stereo reconstruction has no surface, ReconstructStereo; check that the "
        "images see a textured surface in the depth range");
  }
  return mesh;
}

Mesh CaptureStereo(const std::string& dir, const StereoCaptureOptions& options) {
  const std::filesystem::path d(dir);
  if (!std::filesystem::is_directory(d)) {
    throw IoError("stereo capture folder not found, " + dir +
                  "; pass a folder with left.png, right.png and calibration.yml");
  }
  const StereoCalibration calib = ReadStereoCalibrationYaml((d / "calibration.yml").string());
  const cv::Mat left = ReadImageOrThrow((d / "left.png").string());
  const cv::Mat right = ReadImageOrThrow((d / "right.png").string());
  return ReconstructStereo(left, right, calib, options);
}

}  // namespace facerig
