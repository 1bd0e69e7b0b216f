#include "core/camera.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iomanip>
#include <limits>
#include <opencv2/core.hpp>
#include <sstream>

#include "core/atomic_file.h"
#include "core/errors.h"

namespace facerig {
namespace {

bool AllFinite(const Eigen::MatrixXd& m) { return m.allFinite(); }

std::string YamlFromStorage(cv::FileStorage& fs) { return fs.releaseAndGetString(); }

cv::Mat ToCv(const Eigen::MatrixXd& m) {
  cv::Mat out(static_cast<int>(m.rows()), static_cast<int>(m.cols()), CV_64F);
  for (int r = 0; r < out.rows; ++r)
    for (int c = 0; c < out.cols; ++c) out.at<double>(r, c) = m(r, c);
  return out;
}

cv::FileStorage OpenYamlForReading(const std::string& path) {
  {
    std::ifstream probe(path);
    if (!probe)
      throw IoError("cannot open calibration file, " + path +
                    "; check that the file exists and is readable");
  }
  // OpenCV's YAML parser can run away on some malformed files (a fuzzer found "cols:Rp"
  // making it allocate 2 GB, and a NUL byte making FileStorage::open loop forever): refuse
  // what YAML itself forbids first, control characters other than tab, CR and LF, a mapping
  // key followed by ':' and no space, and files far larger than any calibration.
  {
    const std::string text = ReadFileToString(path, 16LL << 20);
    for (size_t i = 0; i < text.size(); ++i) {
      const unsigned char ch = static_cast<unsigned char>(text[i]);
      if ((ch < 0x20 && ch != '\t' && ch != '\n' && ch != '\r') || ch == 0x7f) {
        const long line = 1 + static_cast<long>(std::count(text.begin(), text.begin() + i, '\n'));
        throw InvalidInput("malformed OpenCV YAML (control character " + std::to_string(ch) +
                           "), " + path + ":" + std::to_string(line) +
                           "; write the file with cv::FileStorage");
      }
    }
    long line_no = 1;
    for (size_t at = 0; at < text.size(); ++line_no) {
      const size_t end = std::min(text.find('\n', at), text.size());
      size_t i = at;
      while (i < end && (text[i] == ' ' || text[i] == '\t')) ++i;
      size_t k = i;
      while (k < end && (std::isalnum(static_cast<unsigned char>(text[k])) || text[k] == '_')) ++k;
      if (k > i && k + 1 < end && text[k] == ':' && text[k + 1] != ' ' && text[k + 1] != '\t' &&
          text[k + 1] != '\r') {
        throw InvalidInput("malformed OpenCV YAML (a space must follow ':'), " + path + ":" +
                           std::to_string(line_no) + "; write the file with cv::FileStorage");
      }
      at = end + 1;
    }
  }
  cv::FileStorage fs;
  try {
    fs.open(path, cv::FileStorage::READ);
  } catch (const std::exception& e) {  // cv::Exception, or std errors OpenCV rethrows
    throw InvalidInput("malformed OpenCV YAML (" + std::string(e.what()) + "), " + path +
                       "; write the file with cv::FileStorage");
  }
  if (!fs.isOpened())
    throw InvalidInput("malformed OpenCV YAML, " + path + "; write the file with cv::FileStorage");
  return fs;
}

cv::FileStorage OpenYamlForWriting() {
  return cv::FileStorage(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
}

void WriteCameraKeys(cv::FileStorage& fs, const PinholeCamera& cam, const std::string& k_key,
                     const std::string& d_key, const std::string& r_key, const std::string& t_key) {
  fs << k_key << ToCv(cam.K);
  fs << d_key << ToCv(cam.dist.transpose());
  fs << r_key << ToCv(cam.cam_from_world.linear());
  fs << t_key << ToCv(cam.cam_from_world.translation());
}

// The element count an opencv-matrix node declares (rows x cols), or -1 when `rows` or `cols`
// is missing, not an integer or below 1.
long long DeclaredTotal(const cv::FileNode& node) {
  const auto declared = [&node](const char* k) {
    const cv::FileNode n = node[k];
    return n.isInt() ? static_cast<long long>(static_cast<int>(n)) : -1LL;
  };
  const long long r = declared("rows"), c = declared("cols");
  return r >= 1 && c >= 1 ? r * c : -1;
}

// Whether `node` is an opencv-matrix of at most `max_total` elements whose data holds exactly
// the declared count. Checked before OpenCV reads it: `>>` allocates the declared shape first,
// so `rows: 100000 cols: 100000`, or a `cols` that is not a number, must be refused here, not
// become a multi-gigabyte allocation (a fuzzer found `cols: u` taking seconds under ASan).
bool DeclaresSmallMatrix(const cv::FileNode& node, long long max_total) {
  if (!node.isMap() || !node["data"].isSeq() || !node["dt"].isString()) return false;
  const long long total = DeclaredTotal(node);
  return total >= 1 && total <= max_total &&
         static_cast<long long>(node["data"].size()) == total;
}

Distortion5d ReadDistortion(const cv::FileStorage& fs, const std::string& key,
                            const std::string& file) {
  cv::FileNode node = fs[key];
  if (node.empty())
    throw InvalidInput("missing key '" + key + "', " + file + "; add the distortion vector");
  cv::Mat m;
  if (DeclaresSmallMatrix(node, 14)) {
    try {
      node >> m;
    } catch (const std::exception&) {
      m = cv::Mat();
    }
  }
  const int n = static_cast<int>(m.total());
  if (m.empty() || (m.rows != 1 && m.cols != 1) ||
      !(n == 4 || n == 5 || n == 8 || n == 12 || n == 14))
    throw InvalidInput("key '" + key + "' must be a 1x4 or 1x5 distortion vector, " + file +
                       "; write (k1 k2 p1 p2 k3)");
  m.convertTo(m, CV_64F);
  Distortion5d d = Distortion5d::Zero();
  for (int i = 0; i < n; ++i) {
    const double v = m.at<double>(i);
    if (!std::isfinite(v))
      throw InvalidInput("key '" + key + "' holds a non-finite number, " + file +
                         "; fix the calibration");
    if (i < 5)
      d(i) = v;
    else if (v != 0.0)
      throw InvalidInput("key '" + key + "' has nonzero coefficients beyond k3, " + file +
                         "; only (k1 k2 p1 p2 k3) are supported");
  }
  return d;
}

PinholeCamera ReadCameraKeys(const cv::FileStorage& fs, const std::string& file,
                             const std::string& k_key, const std::string& d_key,
                             const std::string& r_key, const std::string& t_key,
                             const std::string& w_key, const std::string& h_key) {
  PinholeCamera cam;
  cam.width = ReadYamlInt(fs, w_key, file);
  cam.height = ReadYamlInt(fs, h_key, file);
  cam.K = ReadYamlMatrix(fs, k_key, 3, 3, file);
  cam.dist = ReadDistortion(fs, d_key, file);
  const Eigen::Matrix3d R = ReadYamlMatrix(fs, r_key, 3, 3, file);
  const Eigen::Vector3d t = ReadYamlMatrix(fs, t_key, 3, 1, file);
  cam.cam_from_world.linear() = R;
  cam.cam_from_world.translation() = t;
  if (!cam.Check())
    throw InvalidInput("camera (" + k_key + ", " + r_key + ", " + w_key +
                       ") is invalid (non-positive size or focal length, or " + r_key +
                       " not a rotation), " + file + "; fix the calibration");
  return cam;
}

std::string TwoDigits(int i) {
  char buf[16];
  std::snprintf(buf, sizeof(buf), "%02d", i);
  return buf;
}

std::string ColmapNumber(double v) {
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

}  // namespace

// ------------------------------------------------------------------------------ PinholeCamera

PinholeCamera PinholeCamera::FromFocal(int width, int height, double focal_px) {
  PinholeCamera cam;
  cam.width = width;
  cam.height = height;
  cam.K << focal_px, 0, (width - 1) * 0.5, 0, focal_px, (height - 1) * 0.5, 0, 0, 1;
  return cam;
}

Eigen::Vector3d PinholeCamera::center() const {
  return -cam_from_world.linear().transpose() * cam_from_world.translation();
}

Eigen::Vector3d PinholeCamera::forward() const {
  return cam_from_world.linear().row(2).transpose();
}

Eigen::Vector2d PinholeCamera::Distort(const Eigen::Vector2d& p) const {
  const double k1 = dist(0), k2 = dist(1), p1 = dist(2), p2 = dist(3), k3 = dist(4);
  const double x = p.x(), y = p.y();
  const double r2 = x * x + y * y;
  const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
  return {x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
          y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y};
}

Eigen::Vector2d PinholeCamera::Undistort(const Eigen::Vector2d& target) const {
  if (!HasDistortion()) return target;
  const double k1 = dist(0), k2 = dist(1), p1 = dist(2), p2 = dist(3), k3 = dist(4);
  Eigen::Vector2d p = target;
  for (int it = 0; it < 30; ++it) {
    const double x = p.x(), y = p.y();
    const double r2 = x * x + y * y;
    const double radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double drad = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d radial / d r2
    Eigen::Matrix2d J;
    J(0, 0) = radial + 2 * x * x * drad + 2 * p1 * y + 6 * p2 * x;
    J(0, 1) = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y;
    J(1, 0) = 2 * x * y * drad + 2 * p1 * x + 2 * p2 * y;
    J(1, 1) = radial + 2 * y * y * drad + 6 * p1 * y + 2 * p2 * x;
    const Eigen::Vector2d r = Distort(p) - target;
    if (r.norm() < 1e-15) break;
    const Eigen::Vector2d step = J.partialPivLu().solve(r);
    if (!step.allFinite()) break;
    p -= step;
    if (step.norm() < 1e-15) break;
  }
  return p;
}

Eigen::Vector2d PinholeCamera::ProjectCameraPoint(const Eigen::Vector3d& pc) const {
  Eigen::Vector2d n(pc.x() / pc.z(), pc.y() / pc.z());
  if (HasDistortion()) n = Distort(n);
  return {K(0, 0) * n.x() + K(0, 1) * n.y() + K(0, 2), K(1, 1) * n.y() + K(1, 2)};
}

bool PinholeCamera::Project(const Eigen::Vector3d& point_world, Eigen::Vector2d* pixel,
                            double* depth) const {
  const Eigen::Vector3d pc = cam_from_world * point_world;
  if (!(pc.z() > 1e-9)) return false;
  if (pixel) *pixel = ProjectCameraPoint(pc);
  if (depth) *depth = pc.z();
  return true;
}

Eigen::Vector3d PinholeCamera::Unproject(const Eigen::Vector2d& pixel, double depth) const {
  const double y = (pixel.y() - K(1, 2)) / K(1, 1);
  const double x = (pixel.x() - K(0, 2) - K(0, 1) * y) / K(0, 0);
  const Eigen::Vector2d n = Undistort(Eigen::Vector2d(x, y));
  const Eigen::Vector3d pc(n.x() * depth, n.y() * depth, depth);
  return cam_from_world.inverse() * pc;
}

Eigen::Vector3d PinholeCamera::RayDirection(const Eigen::Vector2d& pixel) const {
  return (Unproject(pixel, 1.0) - center()).normalized();
}

bool PinholeCamera::Check() const {
  if (width <= 0 || height <= 0) return false;
  if (!K.allFinite() || !dist.allFinite() || !cam_from_world.matrix().allFinite()) return false;
  if (!(K(0, 0) > 0) || !(K(1, 1) > 0) || K(1, 0) != 0 || K(2, 0) != 0 || K(2, 1) != 0 ||
      K(2, 2) != 1)
    return false;
  const Eigen::Matrix3d R = cam_from_world.linear();
  if ((R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6) return false;
  if (R.determinant() < 0) return false;
  return true;
}

void PinholeCamera::Validate(const std::string& what) const {
  if (!Check())
    throw InvalidInput(what +
                       ": invalid camera (size must be positive, K upper triangular with "
                       "positive focal lengths and K(2,2) = 1, pose a finite rotation); fix the "
                       "camera parameters");
}

Eigen::Isometry3d LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                         const Eigen::Vector3d& up) {
  const Eigen::Vector3d d = target - eye;
  if (!(d.norm() > 1e-12) || !eye.allFinite() || !target.allFinite())
    throw InvalidInput("LookAt: eye and target coincide or are not finite; move the camera");
  const Eigen::Vector3d z = d.normalized();
  Eigen::Vector3d y = -(up - up.dot(z) * z);
  if (!(y.norm() > 1e-9 * std::max(1.0, up.norm())))
    throw InvalidInput("LookAt: up is parallel to the viewing direction; choose another up");
  y.normalize();
  const Eigen::Vector3d x = y.cross(z);
  Eigen::Matrix3d R;
  R.row(0) = x.transpose();
  R.row(1) = y.transpose();
  R.row(2) = z.transpose();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = -R * eye;
  return T;
}

// ------------------------------------------------------------------------------ YAML helpers

Eigen::MatrixXd ReadYamlMatrix(const cv::FileStorage& fs, const std::string& key, int rows,
                               int cols, const std::string& file) {
  cv::FileNode node = fs[key];
  if (node.empty())
    throw InvalidInput("missing key '" + key + "', " + file + "; add the " + std::to_string(rows) +
                       "x" + std::to_string(cols) + " matrix");
  cv::Mat m;
  if (DeclaresSmallMatrix(node, rows * cols) && DeclaredTotal(node) == rows * cols) {
    try {
      node >> m;
    } catch (const std::exception&) {
      m = cv::Mat();
    }
  }
  const bool vector_ok = (rows == 1 || cols == 1) && (m.rows == 1 || m.cols == 1) &&
                         static_cast<int>(m.total()) == rows * cols;
  if (m.empty() || m.channels() != 1 || !((m.rows == rows && m.cols == cols) || vector_ok))
    throw InvalidInput("key '" + key + "' must be a " + std::to_string(rows) + "x" +
                       std::to_string(cols) + " matrix, " + file +
                       "; write it with cv::FileStorage as an opencv-matrix");
  m.convertTo(m, CV_64F);
  Eigen::MatrixXd out(rows, cols);
  for (int i = 0; i < rows * cols; ++i) out(i / cols, i % cols) = m.at<double>(i);
  if (!AllFinite(out))
    throw InvalidInput("key '" + key + "' holds a non-finite number, " + file +
                       "; fix the calibration");
  return out;
}

int ReadYamlInt(const cv::FileStorage& fs, const std::string& key, const std::string& file) {
  cv::FileNode node = fs[key];
  if (node.empty() || !(node.isInt() || node.isReal()))
    throw InvalidInput("missing or non-numeric key '" + key + "', " + file +
                       "; add it as an integer");
  const double v = node.real();
  if (!std::isfinite(v) || v != std::floor(v) || std::abs(v) > 1e9)
    throw InvalidInput("key '" + key + "' must be an integer, " + file + "; fix the value");
  return static_cast<int>(v);
}

void WriteCameraYaml(const std::string& path, const PinholeCamera& camera) {
  camera.Validate("WriteCameraYaml " + path);
  cv::FileStorage fs = OpenYamlForWriting();
  fs << "width" << camera.width << "height" << camera.height;
  WriteCameraKeys(fs, camera, "K", "D", "R", "t");
  WriteTextFileAtomically(path, YamlFromStorage(fs));
}

// Runs a YAML reader: OpenCV's parser can throw std errors (not cv::Exception) on bad input;
// they become InvalidInput naming the file, facerig errors pass through.
template <typename F>
auto GuardYaml(const std::string& path, F&& read) -> decltype(read()) {
  try {
    return read();
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw InvalidInput("malformed OpenCV YAML (" + std::string(e.what()) + "), " + path +
                       "; write the file with cv::FileStorage");
  }
}

static PinholeCamera ReadCameraYamlImpl(const std::string& path) {
  cv::FileStorage fs = OpenYamlForReading(path);
  return ReadCameraKeys(fs, path, "K", "D", "R", "t", "width", "height");
}

PinholeCamera ReadCameraYaml(const std::string& path) {
  return GuardYaml(path, [&] { return ReadCameraYamlImpl(path); });
}

StereoCalibration MakeStereoCalibration(const PinholeCamera& left, const PinholeCamera& right) {
  StereoCalibration c;
  c.left = left;
  c.right = right;
  const Eigen::Isometry3d right_from_left = right.cam_from_world * left.cam_from_world.inverse();
  c.R = right_from_left.linear();
  c.T = right_from_left.translation();
  return c;
}

void WriteStereoCalibrationYaml(const std::string& path, const StereoCalibration& calib) {
  calib.left.Validate("stereo left camera for " + path);
  calib.right.Validate("stereo right camera for " + path);
  if (calib.left.width != calib.right.width || calib.left.height != calib.right.height)
    throw InvalidInput("stereo cameras differ in image size, " + path + "; use one size for both");
  cv::FileStorage fs = OpenYamlForWriting();
  fs << "image_width" << calib.left.width << "image_height" << calib.left.height;
  WriteCameraKeys(fs, calib.left, "K1", "D1", "R1w", "t1w");
  WriteCameraKeys(fs, calib.right, "K2", "D2", "R2w", "t2w");
  fs << "R" << ToCv(calib.R) << "T" << ToCv(calib.T);
  WriteTextFileAtomically(path, YamlFromStorage(fs));
}

static StereoCalibration ReadStereoCalibrationYamlImpl(const std::string& path) {
  cv::FileStorage fs = OpenYamlForReading(path);
  StereoCalibration c;
  c.left = ReadCameraKeys(fs, path, "K1", "D1", "R1w", "t1w", "image_width", "image_height");
  c.right = ReadCameraKeys(fs, path, "K2", "D2", "R2w", "t2w", "image_width", "image_height");
  c.R = ReadYamlMatrix(fs, "R", 3, 3, path);
  c.T = ReadYamlMatrix(fs, "T", 3, 1, path);
  return c;
}

StereoCalibration ReadStereoCalibrationYaml(const std::string& path) {
  return GuardYaml(path, [&] { return ReadStereoCalibrationYamlImpl(path); });
}

void WriteStructuredLightCalibrationYaml(const std::string& path,
                                         const StructuredLightCalibration& calib) {
  calib.cam0.Validate("structured-light cam0 for " + path);
  calib.cam1.Validate("structured-light cam1 for " + path);
  calib.projector.Validate("structured-light projector for " + path);
  if (calib.cam0.width != calib.cam1.width || calib.cam0.height != calib.cam1.height)
    throw InvalidInput("structured-light cameras differ in image size, " + path +
                       "; use one size for both");
  cv::FileStorage fs = OpenYamlForWriting();
  fs << "image_width" << calib.cam0.width << "image_height" << calib.cam0.height;
  WriteCameraKeys(fs, calib.cam0, "K1", "D1", "R1w", "t1w");
  WriteCameraKeys(fs, calib.cam1, "K2", "D2", "R2w", "t2w");
  const Eigen::Isometry3d c1_from_c0 =
      calib.cam1.cam_from_world * calib.cam0.cam_from_world.inverse();
  fs << "R" << ToCv(c1_from_c0.linear()) << "T" << ToCv(c1_from_c0.translation());
  fs << "projector_width" << calib.projector.width << "projector_height" << calib.projector.height;
  WriteCameraKeys(fs, calib.projector, "Kp", "Dp", "Rpw", "tpw");
  const Eigen::Isometry3d p_from_c0 =
      calib.projector.cam_from_world * calib.cam0.cam_from_world.inverse();
  fs << "Rp" << ToCv(p_from_c0.linear()) << "Tp" << ToCv(p_from_c0.translation());
  WriteTextFileAtomically(path, YamlFromStorage(fs));
}

static StructuredLightCalibration ReadStructuredLightCalibrationYamlImpl(const std::string& path) {
  cv::FileStorage fs = OpenYamlForReading(path);
  StructuredLightCalibration c;
  c.cam0 = ReadCameraKeys(fs, path, "K1", "D1", "R1w", "t1w", "image_width", "image_height");
  c.cam1 = ReadCameraKeys(fs, path, "K2", "D2", "R2w", "t2w", "image_width", "image_height");
  c.projector =
      ReadCameraKeys(fs, path, "Kp", "Dp", "Rpw", "tpw", "projector_width", "projector_height");
  return c;
}

StructuredLightCalibration ReadStructuredLightCalibrationYaml(const std::string& path) {
  return GuardYaml(path, [&] { return ReadStructuredLightCalibrationYamlImpl(path); });
}

void WriteMultiviewCalibrationYaml(const std::string& path, const std::vector<NamedCamera>& cams) {
  if (cams.empty())
    throw InvalidInput("no cameras to write, " + path + "; pass at least one camera");
  for (const NamedCamera& c : cams) {
    c.camera.Validate("multi-view camera '" + c.name + "' for " + path);
    if (c.camera.width != cams[0].camera.width || c.camera.height != cams[0].camera.height)
      throw InvalidInput("multi-view cameras differ in image size, " + path +
                         "; use one size for all");
  }
  cv::FileStorage fs = OpenYamlForWriting();
  fs << "num_cameras" << static_cast<int>(cams.size());
  fs << "image_width" << cams[0].camera.width << "image_height" << cams[0].camera.height;
  for (size_t i = 0; i < cams.size(); ++i) {
    const std::string s = TwoDigits(static_cast<int>(i));
    fs << "name_" + s << cams[i].name;
    WriteCameraKeys(fs, cams[i].camera, "K_" + s, "D_" + s, "R_" + s + "w", "t_" + s + "w");
  }
  WriteTextFileAtomically(path, YamlFromStorage(fs));
}

static std::vector<NamedCamera> ReadMultiviewCalibrationYamlImpl(const std::string& path) {
  cv::FileStorage fs = OpenYamlForReading(path);
  const int n = ReadYamlInt(fs, "num_cameras", path);
  if (n <= 0 || n > 10000)
    throw InvalidInput("key 'num_cameras' must be in [1, 10000], " + path + "; fix the value");
  std::vector<NamedCamera> cams(n);
  for (int i = 0; i < n; ++i) {
    const std::string s = TwoDigits(i);
    cv::FileNode name = fs["name_" + s];
    if (name.empty() || !name.isString())
      throw InvalidInput("missing key 'name_" + s + "', " + path + "; add the image file name");
    cams[i].name = name.string();
    cams[i].camera = ReadCameraKeys(fs, path, "K_" + s, "D_" + s, "R_" + s + "w", "t_" + s + "w",
                                    "image_width", "image_height");
  }
  return cams;
}

std::vector<NamedCamera> ReadMultiviewCalibrationYaml(const std::string& path) {
  return GuardYaml(path, [&] { return ReadMultiviewCalibrationYamlImpl(path); });
}

// ------------------------------------------------------------------------------ COLMAP text

namespace {

// Splits non-comment, non-empty lines; keeps line numbers (1-based). Blank lines are kept in
// images.txt because the points line may be empty, so `keep_blank` controls that.
std::vector<std::pair<long, std::string>> ReadLines(const std::string& path, bool keep_blank) {
  const std::string text = ReadFileToString(path);
  std::vector<std::pair<long, std::string>> lines;
  std::istringstream is(text);
  std::string line;
  long no = 0;
  while (std::getline(is, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first != std::string::npos && line[first] == '#') continue;
    if (first == std::string::npos && !keep_blank) continue;
    lines.emplace_back(no, line);
  }
  return lines;
}

std::string At(const std::string& path, long line) { return path + ":" + std::to_string(line); }

}  // namespace

std::map<int, PinholeCamera> ReadColmapCamerasText(const std::string& path) {
  std::map<int, PinholeCamera> out;
  for (const auto& [no, line] : ReadLines(path, false)) {
    std::istringstream ls(line);
    int id = 0, w = 0, h = 0;
    std::string model;
    if (!(ls >> id >> model >> w >> h))
      throw InvalidInput("malformed camera line (want CAMERA_ID MODEL WIDTH HEIGHT PARAMS), " +
                         At(path, no) + "; fix the line");
    std::vector<double> p;
    double v;
    while (ls >> v) p.push_back(v);
    if (!ls.eof())
      throw InvalidInput("non-numeric camera parameter, " + At(path, no) + "; fix the line");
    for (double x : p)
      if (!std::isfinite(x))
        throw InvalidInput("non-finite camera parameter, " + At(path, no) + "; fix the line");
    if (w > kMaxColmapImageSide || h > kMaxColmapImageSide)
      throw InvalidInput("camera size " + std::to_string(w) + "x" + std::to_string(h) +
                         " is over " + std::to_string(kMaxColmapImageSide) + " pixels a side, " +
                         At(path, no) + "; fix the line");
    PinholeCamera cam;
    cam.width = w;
    cam.height = h;
    double fx = 0, fy = 0, cx = 0, cy = 0;
    const auto line_no = no;  // (a structured binding cannot be captured in C++17)
    auto need = [&](size_t n) {
      if (p.size() != n)
        throw InvalidInput("camera model " + model + " needs " + std::to_string(n) +
                           " parameters, got " + std::to_string(p.size()) + ", " + At(path, line_no) +
                           "; fix the line");
    };
    if (model == "SIMPLE_PINHOLE") {
      need(3);
      fx = fy = p[0], cx = p[1], cy = p[2];
    } else if (model == "PINHOLE") {
      need(4);
      fx = p[0], fy = p[1], cx = p[2], cy = p[3];
    } else if (model == "SIMPLE_RADIAL") {
      need(4);
      fx = fy = p[0], cx = p[1], cy = p[2], cam.dist(0) = p[3];
    } else if (model == "RADIAL") {
      need(5);
      fx = fy = p[0], cx = p[1], cy = p[2], cam.dist(0) = p[3], cam.dist(1) = p[4];
    } else if (model == "OPENCV") {
      need(8);
      fx = p[0], fy = p[1], cx = p[2], cy = p[3];
      for (int i = 0; i < 4; ++i) cam.dist(i) = p[4 + i];
    } else if (model == "FULL_OPENCV") {
      need(12);
      fx = p[0], fy = p[1], cx = p[2], cy = p[3];
      for (int i = 0; i < 5; ++i) cam.dist(i) = p[4 + i];
      if (p[9] != 0 || p[10] != 0 || p[11] != 0)
        throw InvalidInput("FULL_OPENCV with nonzero k4..k6 is not supported, " + At(path, no) +
                           "; use k1 k2 p1 p2 k3 only");
    } else {
      throw InvalidInput("unsupported COLMAP camera model '" + model + "', " + At(path, no) +
                         "; use PINHOLE or OPENCV");
    }
    // COLMAP's top-left pixel centre is (0.5, 0.5); ours (OpenCV's) is (0, 0).
    cam.K << fx, 0, cx - 0.5, 0, fy, cy - 0.5, 0, 0, 1;
    if (!cam.Check())
      throw InvalidInput("invalid camera (size or focal length not positive), " + At(path, no) +
                         "; fix the line");
    if (out.count(id))
      throw InvalidInput("duplicate camera id " + std::to_string(id) + ", " + At(path, no) +
                         "; make ids unique");
    out[id] = cam;
  }
  return out;
}

std::vector<ColmapImage> ReadColmapImagesText(const std::string& path) {
  std::vector<ColmapImage> out;
  const auto lines = ReadLines(path, true);
  size_t i = 0;
  while (i < lines.size()) {
    const auto& [no, line] = lines[i];
    if (line.find_first_not_of(" \t") == std::string::npos) {  // stray blank line
      ++i;
      continue;
    }
    std::istringstream ls(line);
    ColmapImage im;
    double qw, qx, qy, qz, tx, ty, tz;
    if (!(ls >> im.image_id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> im.camera_id >> im.name))
      throw InvalidInput(
          "malformed image line (want IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME), " +
          At(path, no) + "; fix the line");
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    const Eigen::Vector3d t(tx, ty, tz);
    if (!q.coeffs().allFinite() || !t.allFinite() || std::abs(q.norm() - 1.0) > 1e-3)
      throw InvalidInput("image pose is not finite or the quaternion is not unit, " + At(path, no) +
                         "; fix the line");
    im.cam_from_world = Eigen::Isometry3d::Identity();
    im.cam_from_world.linear() = q.normalized().toRotationMatrix();
    im.cam_from_world.translation() = t;
    out.push_back(im);
    ++i;
    // Skip the POINTS2D line: blank or all numbers (x y point3D_id triples). A line whose last
    // token is not a number is the next image (a writer that left the points line out).
    if (i < lines.size()) {
      std::istringstream ps(lines[i].second);
      std::string tok, last;
      while (ps >> tok) last = tok;
      char* end = nullptr;
      std::strtod(last.c_str(), &end);
      if (last.empty() || (end && *end == '\0')) ++i;
    }
  }
  return out;
}

std::vector<NamedCamera> ReadColmapModelText(const std::string& dir) {
  const std::string cam_path = dir + "/cameras.txt";
  const std::string img_path = dir + "/images.txt";
  const auto cameras = ReadColmapCamerasText(cam_path);
  const auto images = ReadColmapImagesText(img_path);
  std::vector<NamedCamera> out;
  for (const ColmapImage& im : images) {
    auto it = cameras.find(im.camera_id);
    if (it == cameras.end())
      throw InvalidInput("image '" + im.name + "' names unknown camera id " +
                         std::to_string(im.camera_id) + ", " + img_path +
                         "; add the camera to cameras.txt");
    NamedCamera nc{im.name, it->second};
    nc.camera.cam_from_world = im.cam_from_world;
    out.push_back(nc);
  }
  return out;
}

void WriteColmapModelText(const std::string& dir, const std::vector<NamedCamera>& cams) {
  std::ostringstream cs, is;
  cs << "# Camera list with one line of data per camera:\n"
     << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
     << "# Number of cameras: " << cams.size() << "\n";
  is << "# Image list with two lines of data per image:\n"
     << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
     << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
     << "# Number of images: " << cams.size() << ", mean observations per image: 0\n";
  for (size_t i = 0; i < cams.size(); ++i) {
    const PinholeCamera& c = cams[i].camera;
    c.Validate("COLMAP camera '" + cams[i].name + "' for " + dir);
    if (c.K(0, 1) != 0)
      throw InvalidInput("COLMAP cannot store a skewed K, camera '" + cams[i].name +
                         "'; use zero skew");
    if (cams[i].name.empty() || cams[i].name.find_first_of(" \t\n") != std::string::npos)
      throw InvalidInput("COLMAP image name '" + cams[i].name +
                         "' is empty or has white space; rename the image");
    const int id = static_cast<int>(i) + 1;
    const double fx = c.K(0, 0), fy = c.K(1, 1), cx = c.K(0, 2) + 0.5, cy = c.K(1, 2) + 0.5;
    cs << id << " ";
    if (!c.HasDistortion()) {
      cs << "PINHOLE " << c.width << " " << c.height;
      for (double v : {fx, fy, cx, cy}) cs << " " << ColmapNumber(v);
    } else if (c.dist(4) == 0.0) {
      cs << "OPENCV " << c.width << " " << c.height;
      for (double v : {fx, fy, cx, cy, c.dist(0), c.dist(1), c.dist(2), c.dist(3)})
        cs << " " << ColmapNumber(v);
    } else {
      cs << "FULL_OPENCV " << c.width << " " << c.height;
      for (double v : {fx, fy, cx, cy, c.dist(0), c.dist(1), c.dist(2), c.dist(3), c.dist(4)})
        cs << " " << ColmapNumber(v);
      cs << " 0 0 0";
    }
    cs << "\n";
    const Eigen::Quaterniond q(c.cam_from_world.linear());
    const Eigen::Vector3d t = c.cam_from_world.translation();
    is << id;
    for (double v : {q.w(), q.x(), q.y(), q.z(), t.x(), t.y(), t.z()}) is << " " << ColmapNumber(v);
    is << " " << id << " " << cams[i].name << "\n\n";
  }
  WriteTextFileAtomically(dir + "/cameras.txt", cs.str());
  WriteTextFileAtomically(dir + "/images.txt", is.str());
  WriteTextFileAtomically(dir + "/points3D.txt",
                          "# 3D point list with one line of data per point:\n"
                          "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, "
                          "POINT2D_IDX)\n# Number of points: 0, mean track length: 0\n");
}

}  // namespace facerig
