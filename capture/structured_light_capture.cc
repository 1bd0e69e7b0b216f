#include "capture/structured_light_capture.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/structured_light.hpp>

#include "capture/stereo_capture.h"
#include "core/atomic_file.h"
#include "core/errors.h"

namespace facerig {
namespace {

cv::Mat Gray8(const cv::Mat& image) {
  cv::Mat g;
  if (image.channels() == 3) {
    cv::cvtColor(image, g, cv::COLOR_BGR2GRAY);
  } else {
    g = image;
  }
  if (g.depth() != CV_8U) g.convertTo(g, CV_8U);
  return g;
}

// Code tables from the generated patterns: which pairs encode columns (vary along x) and which
// rows, and the inverse maps code -> column / row.
struct CodeTables {
  std::vector<int> col_pairs, row_pairs;
  std::vector<int> col_of_code, row_of_code;
};

CodeTables BuildTables(int pw, int ph) {
  const std::vector<cv::Mat> pat = GenerateGrayCodePatterns(pw, ph);
  CodeTables t;
  const int pairs = static_cast<int>(pat.size()) / 2;
  // GrayCodePattern puts ceil(log2(width)) column pairs first, then the row pairs.
  const int num_col = static_cast<int>(std::ceil(std::log2(static_cast<double>(pw))));
  for (int k = 0; k < pairs; ++k) (k < num_col ? t.col_pairs : t.row_pairs).push_back(k);
  t.col_of_code.assign(size_t{1} << t.col_pairs.size(), -1);
  t.row_of_code.assign(size_t{1} << t.row_pairs.size(), -1);
  for (int x = 0; x < pw; ++x) {
    int code = 0;
    for (int k : t.col_pairs) code = (code << 1) | (pat[2 * k].at<uchar>(0, x) > 127 ? 1 : 0);
    t.col_of_code[code] = x;
  }
  for (int y = 0; y < ph; ++y) {
    int code = 0;
    for (int k : t.row_pairs) code = (code << 1) | (pat[2 * k].at<uchar>(y, 0) > 127 ? 1 : 0);
    t.row_of_code[code] = y;
  }
  return t;
}

// Robust plane fit of the integer code channel `ch` around every decoded pixel.
cv::Mat RefineCodes(const cv::Mat& codes, int window) {
  cv::Mat out(codes.size(), CV_32FC2, cv::Scalar(-1, -1));
  const int r = window / 2, h = codes.rows, w = codes.cols;
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
    std::vector<double> dx, dy, val;
    for (int y = range.start; y < range.end; ++y) {
      for (int x = 0; x < w; ++x) {
        const cv::Vec2i c0 = codes.at<cv::Vec2i>(y, x);
        if (c0[0] < 0) continue;
        cv::Vec2f result;
        bool ok = true;
        for (int ch = 0; ch < 2 && ok; ++ch) {
          if (r == 0) {
            result[ch] = static_cast<float>(c0[ch]);
            continue;
          }
          dx.clear();
          dy.clear();
          val.clear();
          for (int j = -r; j <= r; ++j) {
            const int yy = y + j;
            if (yy < 0 || yy >= h) continue;
            const cv::Vec2i* row = codes.ptr<cv::Vec2i>(yy);
            for (int i = -r; i <= r; ++i) {
              const int xx = x + i;
              if (xx < 0 || xx >= w || row[xx][0] < 0) continue;
              if (std::abs(row[xx][ch] - c0[ch]) > 2 * r + 2) continue;  // another surface
              dx.push_back(i);
              dy.push_back(j);
              val.push_back(row[xx][ch]);
            }
          }
          Eigen::Vector3d sol(c0[ch], 0, 0);
          std::vector<char> use(val.size(), 1);
          for (int pass = 0; pass < 3; ++pass) {
            Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
            Eigen::Vector3d b = Eigen::Vector3d::Zero();
            int n = 0;
            for (size_t k = 0; k < val.size(); ++k) {
              if (!use[k]) continue;
              const Eigen::Vector3d a(1.0, dx[k], dy[k]);
              A += a * a.transpose();
              b += a * val[k];
              ++n;
            }
            if (n < 6 || std::abs(A.determinant()) < 1e-9) {
              ok = n >= 1;
              sol = Eigen::Vector3d(c0[ch], 0, 0);
              break;
            }
            sol = A.ldlt().solve(b);
            int dropped = 0;
            for (size_t k = 0; k < val.size(); ++k) {
              const double res = val[k] - (sol[0] + sol[1] * dx[k] + sol[2] * dy[k]);
              const char u = std::abs(res) <= 1.0 ? 1 : 0;
              if (u != use[k]) ++dropped;
              use[k] = u;
            }
            if (dropped == 0) break;
          }
          if (std::abs(sol[0] - c0[ch]) > 1.5) ok = false;  // the pixel itself is an outlier
          result[ch] = static_cast<float>(sol[0]);
        }
        if (ok) out.at<cv::Vec2f>(y, x) = result;
      }
    }
  });
  return out;
}

void CheckSameSize(const std::vector<cv::Mat>& images, const cv::Size& size,
                   const std::string& what) {
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].size() != size) {
      throw InvalidInput(what + " image " + std::to_string(i) + " is " +
                         std::to_string(images[i].cols) + "x" + std::to_string(images[i].rows) +
                         ", expected " + std::to_string(size.width) + "x" +
                         std::to_string(size.height) +
                         ", DecodeGrayCode; capture every frame with the same camera size");
    }
  }
}

}  // namespace

bool StructuredLightCaptureOptions::Check() const {
  return black_threshold >= 0 && black_threshold <= 255 && white_threshold >= 0 &&
         white_threshold <= 255 && fit_window >= 1 && fit_window <= 15 && fit_window % 2 == 1 &&
         cam1_tolerance_px > 0 && min_modulation >= 0 && phase_period_px >= 2 && mesh.Check();
}

std::vector<cv::Mat> GenerateGrayCodePatterns(int projector_width, int projector_height) {
  if (projector_width < 2 || projector_height < 2) {
    throw InvalidInput("projector size " + std::to_string(projector_width) + "x" +
                       std::to_string(projector_height) +
                       " is too small, GenerateGrayCodePatterns; calibrate a real projector");
  }
  // The patterns are projector-sized images (about 50 of them): a calibration's size is
  // bounded before they are made.
  if (projector_width > kMaxProjectorSide || projector_height > kMaxProjectorSide) {
    throw InvalidInput("projector size " + std::to_string(projector_width) + "x" +
                       std::to_string(projector_height) + " is over " +
                       std::to_string(kMaxProjectorSide) +
                       " pixels a side, GenerateGrayCodePatterns; check the calibration's "
                       "projector_width and projector_height");
  }
  cv::structured_light::GrayCodePattern::Params params;
  params.width = projector_width;
  params.height = projector_height;
  auto gray = cv::structured_light::GrayCodePattern::create(params);
  std::vector<cv::Mat> patterns;
  gray->generate(patterns);
  return patterns;
}

DecodedCodes DecodeGrayCode(const std::vector<cv::Mat>& patterns_in, const cv::Mat& white_in,
                            const cv::Mat& black_in, int pw, int ph,
                            const StructuredLightCaptureOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "structured light options are out of range, DecodeGrayCode; see "
        "StructuredLightCaptureOptions for the valid ranges");
  }
  const CodeTables tables = BuildTables(pw, ph);
  const size_t expected = 2 * (tables.col_pairs.size() + tables.row_pairs.size());
  if (patterns_in.size() != expected) {
    throw InvalidInput("structured light capture has " + std::to_string(patterns_in.size()) +
                       " pattern images, a " + std::to_string(pw) + "x" + std::to_string(ph) +
                       " projector's Gray code needs " + std::to_string(expected) +
                       ", DecodeGrayCode; capture every pattern of GrayCodePattern");
  }
  if (white_in.empty() || black_in.empty()) {
    throw InvalidInput("white or black frame is empty, DecodeGrayCode; capture both");
  }
  const cv::Mat white = Gray8(white_in), black = Gray8(black_in);
  CheckSameSize(patterns_in, white.size(), "pattern");
  CheckSameSize({black}, white.size(), "black");
  std::vector<cv::Mat> pat(patterns_in.size());
  for (size_t i = 0; i < pat.size(); ++i) pat[i] = Gray8(patterns_in[i]);
  DecodedCodes out;
  out.codes.create(white.size(), CV_32SC2);
  const int h = white.rows, w = white.cols;
  std::vector<int> count(h, 0);
  cv::parallel_for_(cv::Range(0, h), [&](const cv::Range& range) {
    for (int y = range.start; y < range.end; ++y) {
      cv::Vec2i* row = out.codes.ptr<cv::Vec2i>(y);
      const uchar* wr = white.ptr<uchar>(y);
      const uchar* br = black.ptr<uchar>(y);
      for (int x = 0; x < w; ++x) {
        row[x] = cv::Vec2i(-1, -1);
        if (wr[x] - br[x] < options.black_threshold) continue;
        bool ok = true;
        auto decode = [&](const std::vector<int>& pairs) {
          int code = 0;
          for (int k : pairs) {
            const int a = pat[2 * k].ptr<uchar>(y)[x], b = pat[2 * k + 1].ptr<uchar>(y)[x];
            if (std::abs(a - b) < options.white_threshold) ok = false;
            code = (code << 1) | (a > b ? 1 : 0);
          }
          return code;
        };
        const int cc = decode(tables.col_pairs);
        const int rc = decode(tables.row_pairs);
        if (!ok) continue;
        const int col = tables.col_of_code[cc], rr = tables.row_of_code[rc];
        if (col < 0 || rr < 0) continue;
        row[x] = cv::Vec2i(col, rr);
        ++count[y];
      }
    }
  });
  for (int c : count) out.num_decoded += c;
  return out;
}

StructuredLightFrames ReadStructuredLightFrames(const std::string& camera_dir,
                                                double phase_period_px, bool read_phase) {
  const std::filesystem::path dir(camera_dir);
  if (!std::filesystem::is_directory(dir)) {
    throw IoError("structured light camera folder not found, " + dir.string() +
                  "; expected pattern_XX.png, white.png and black.png there");
  }
  StructuredLightFrames f;
  f.phase_period_px = phase_period_px;
  auto series = [&](const char* fmt) {
    std::vector<std::string> out;
    for (int i = 0;; ++i) {
      char name[64];
      std::snprintf(name, sizeof(name), fmt, i);
      const std::filesystem::path p = dir / name;
      if (!std::filesystem::exists(p)) break;
      out.push_back(p.string());
    }
    return out;
  };
  const std::vector<std::string> pat = series("pattern_%02d.png");
  std::vector<std::string> col, row;
  if (read_phase) {
    col = series("phase_col_%02d.png");
    row = series("phase_row_%02d.png");
  }
  std::vector<std::string> files = pat;
  files.insert(files.end(), col.begin(), col.end());
  files.insert(files.end(), row.begin(), row.end());
  // PNG decoding dominates: decode in parallel, report the first failure outside the workers.
  std::vector<cv::Mat> images(files.size());
  std::vector<std::string> errors(files.size());
  cv::parallel_for_(cv::Range(0, static_cast<int>(files.size())), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      images[i] = cv::imread(files[i], cv::IMREAD_GRAYSCALE);
      if (images[i].empty()) errors[i] = files[i];
    }
  });
  for (const std::string& e : errors) {
    if (!e.empty()) throw IoError("image cannot be decoded, " + e + "; write it as PNG");
  }
  f.patterns.assign(images.begin(), images.begin() + pat.size());
  f.phase_col.assign(images.begin() + pat.size(), images.begin() + pat.size() + col.size());
  f.phase_row.assign(images.begin() + pat.size() + col.size(), images.end());
  f.white = ReadImageOrThrow((dir / "white.png").string());
  f.black = ReadImageOrThrow((dir / "black.png").string());
  return f;
}

cv::Mat DecodePhaseShift(const StructuredLightFrames& frames, const DecodedCodes& codes,
                         const StructuredLightCaptureOptions& options) {
  const cv::Size size = codes.codes.size();
  if (frames.phase_col.size() < 3 || frames.phase_row.size() < 3) {
    throw InvalidInput(
        "phase-shift decoding needs at least 3 column and 3 row frames, "
        "DecodePhaseShift; capture them or decode Gray codes only");
  }
  CheckSameSize(frames.phase_col, size, "phase_col");
  CheckSameSize(frames.phase_row, size, "phase_row");
  cv::Mat out(size, CV_32FC2, cv::Scalar(-1, -1));
  const double period = frames.phase_period_px;
  auto phase_of = [&](const std::vector<cv::Mat>& fr, int x, int y, double* mod) {
    const int n = static_cast<int>(fr.size());
    double s = 0, c = 0;
    for (int k = 0; k < n; ++k) {
      const double v = fr[k].ptr<uchar>(y)[x];
      s += v * std::sin(2 * M_PI * k / n);
      c += v * std::cos(2 * M_PI * k / n);
    }
    *mod = 2.0 / n * std::sqrt(s * s + c * c);
    double phi = std::atan2(s, c);
    if (phi < 0) phi += 2 * M_PI;
    return phi * period / (2 * M_PI);  // in [0, period)
  };
  cv::parallel_for_(cv::Range(0, size.height), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      for (int x = 0; x < size.width; ++x) {
        const cv::Vec2i g = codes.codes.at<cv::Vec2i>(y, x);
        if (g[0] < 0) continue;
        double mc, mr;
        const double fc = phase_of(frames.phase_col, x, y, &mc);
        const double fr = phase_of(frames.phase_row, x, y, &mr);
        if (mc < options.min_modulation || mr < options.min_modulation) continue;
        const double u = fc + period * std::round((g[0] - fc) / period);
        const double v = fr + period * std::round((g[1] - fr) / period);
        if (std::abs(u - g[0]) > 1.5 || std::abs(v - g[1]) > 1.5) continue;
        out.at<cv::Vec2f>(y, x) = cv::Vec2f(static_cast<float>(u), static_cast<float>(v));
      }
    }
  });
  return out;
}

Mesh ReconstructStructuredLight(const StructuredLightFrames& f0, const StructuredLightFrames& f1,
                                const StructuredLightCalibration& calib,
                                const StructuredLightCaptureOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "structured light options are out of range, ReconstructStructuredLight; "
        "see StructuredLightCaptureOptions for the valid ranges");
  }
  calib.cam0.Validate("structured light cam0");
  calib.projector.Validate("structured light projector");
  const PinholeCamera& cam = calib.cam0;
  const PinholeCamera& proj = calib.projector;
  if (f0.white.cols != cam.width || f0.white.rows != cam.height) {
    throw InvalidInput("cam0 image size " + std::to_string(f0.white.cols) + "x" +
                       std::to_string(f0.white.rows) + " differs from the calibration's " +
                       std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                       ", ReconstructStructuredLight; use the images the calibration belongs to");
  }
  const DecodedCodes d0 =
      DecodeGrayCode(f0.patterns, f0.white, f0.black, proj.width, proj.height, options);
  DecodedCodes d1;
  if (options.use_cam1) {
    calib.cam1.Validate("structured light cam1");
    if (f1.white.cols != calib.cam1.width || f1.white.rows != calib.cam1.height) {
      throw InvalidInput(
          "cam1 image size differs from the calibration's, "
          "ReconstructStructuredLight; use the images the calibration belongs to");
    }
    d1 = DecodeGrayCode(f1.patterns, f1.white, f1.black, proj.width, proj.height, options);
  }
  if (d0.num_decoded == 0) {
    throw InvalidInput(
        "no cam0 pixel could be decoded, ReconstructStructuredLight; check the "
        "pattern order, the exposure and the thresholds");
  }
  const bool phase = options.use_phase && f0.phase_col.size() >= 3 && f0.phase_row.size() >= 3;
  const cv::Mat sub =
      phase ? DecodePhaseShift(f0, d0, options) : RefineCodes(d0.codes, options.fit_window);

  const Eigen::Vector3d c0 = cam.center(), cp = proj.center();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  cv::Mat points(sub.size(), CV_64FC3, cv::Scalar(nan, nan, nan));
  cv::parallel_for_(cv::Range(0, sub.rows), [&](const cv::Range& range) {
    for (int y = range.start; y < range.end; ++y) {
      for (int x = 0; x < sub.cols; ++x) {
        const cv::Vec2f uv = sub.at<cv::Vec2f>(y, x);
        if (uv[0] < 0) continue;
        const Eigen::Vector2d obs(uv[0], uv[1]);
        const Eigen::Vector3d d = cam.RayDirection(Eigen::Vector2d(x, y));
        const Eigen::Vector3d dp = proj.RayDirection(obs);
        // Closest point of the two rays as the start, then Gauss-Newton on the depth t along
        // the camera ray minimising the reprojection error in the projector.
        const Eigen::Vector3d w0 = c0 - cp;
        const double a = d.dot(d), b = d.dot(dp), c = dp.dot(dp), dd = d.dot(w0), e = dp.dot(w0);
        const double den = a * c - b * b;
        if (std::abs(den) < 1e-12) continue;
        double t = (b * e - c * dd) / den;
        if (!(t > 0)) continue;
        bool ok = true;
        for (int it = 0; it < 5; ++it) {
          Eigen::Vector2d p, p2;
          const double h = 1e-3 * t;
          if (!proj.Project(c0 + t * d, &p) || !proj.Project(c0 + (t + h) * d, &p2)) {
            ok = false;
            break;
          }
          const Eigen::Vector2d J = (p2 - p) / h;
          const double jj = J.squaredNorm();
          if (jj < 1e-18) {
            ok = false;
            break;
          }
          const double step = -J.dot(p - obs) / jj;
          t += step;
          if (std::abs(step) < 1e-6 * t) break;
        }
        if (!ok || !(t > 0)) continue;
        const Eigen::Vector3d X = c0 + t * d;
        if (options.use_cam1) {
          Eigen::Vector2d q;
          if (calib.cam1.Project(X, &q)) {
            int qx, qy;
            if (NearestPixel(q, d1.codes.cols, d1.codes.rows, &qx, &qy)) {
              const cv::Vec2i c1 = d1.codes.at<cv::Vec2i>(qy, qx);
              if (c1[0] >= 0 && (std::abs(c1[0] - obs.x()) > options.cam1_tolerance_px ||
                                 std::abs(c1[1] - obs.y()) > options.cam1_tolerance_px)) {
                continue;
              }
            }
          }
        }
        points.at<cv::Vec3d>(y, x) = cv::Vec3d(X.x(), X.y(), X.z());
      }
    }
  });
  cv::Mat colors = f0.white.channels() == 3 ? f0.white : cv::Mat();
  if (colors.empty()) cv::cvtColor(f0.white, colors, cv::COLOR_GRAY2BGR);
  OrganizedMeshOptions mo = options.mesh;
  mo.pixel_angle = 1.0 / cam.K(0, 0);
  Mesh mesh = MeshOrganizedPoints(points, colors, c0, mo);
  if (mesh.num_faces() == 0) {
    throw InvalidInput(
        "structured light reconstruction has no surface, "
        "ReconstructStructuredLight; check the calibration and the captures");
  }
  return mesh;
}

Mesh CaptureStructuredLight(const std::string& dir, const StructuredLightCaptureOptions& options) {
  const std::filesystem::path d(dir);
  if (!std::filesystem::is_directory(d)) {
    throw IoError("structured light capture folder not found, " + dir +
                  "; pass a folder with calibration.yml, cam0/ and cam1/");
  }
  const StructuredLightCalibration calib =
      ReadStructuredLightCalibrationYaml((d / "calibration.yml").string());
  double period = options.phase_period_px;
  if (std::filesystem::exists(d / "rig.json")) {
    try {
      const auto j = nlohmann::json::parse(ReadFileToString((d / "rig.json").string()));
      if (j.contains("phase_shift") && j["phase_shift"].contains("period_px"))
        period = j["phase_shift"]["period_px"].get<double>();
    } catch (const nlohmann::json::exception& e) {
      throw InvalidInput(std::string("rig.json is not valid JSON (") + e.what() + "), " +
                         (d / "rig.json").string() + "; fix or remove it");
    }
  }
  const StructuredLightFrames f0 = ReadStructuredLightFrames((d / "cam0").string(), period);
  StructuredLightFrames f1;
  // cam1 only confirms the Gray codes: its phase frames are not needed.
  if (options.use_cam1) f1 = ReadStructuredLightFrames((d / "cam1").string(), period, false);
  return ReconstructStructuredLight(f0, f1, calib, options);
}

}  // namespace facerig
