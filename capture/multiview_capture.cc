#include "capture/multiview_capture.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <unordered_map>

#include "capture/colmap_io.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/safe_path.h"

namespace facerig {
namespace fs = std::filesystem;
namespace {

std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out += c;
    }
  }
  return out + "'";
}

std::string Tail(const std::string& path, size_t n = 600) {
  std::ifstream is(path);
  std::stringstream ss;
  ss << is.rdbuf();
  std::string s = ss.str();
  if (s.size() > n) s = s.substr(s.size() - n);
  for (char& c : s)
    if (c == '\n') c = ' ';
  return s;
}

void RunTool(const std::string& command, const std::string& log, const std::string& step) {
  const std::string full = command + " >" + Quote(log) + " 2>&1";
  const int rc = std::system(full.c_str());
  if (rc != 0) {
    throw IoError("COLMAP " + step + " failed (exit " + std::to_string(rc) + "), log " + log +
                  ": ..." + Tail(log) + "; check that colmap is installed and the images overlap");
  }
}

// Image ids and camera ids COLMAP gave each image name, read back from its database with the
// sqlite3 shell when available; otherwise COLMAP's order of insertion (1..n, list order).
std::map<std::string, std::pair<int, int>> DatabaseIds(const std::string& db,
                                                       const std::vector<std::string>& names,
                                                       const std::string& workspace) {
  std::map<std::string, std::pair<int, int>> ids;
  const std::string out = workspace + "/ids.txt";
  const std::string cmd = "sqlite3 -separator ' ' " + Quote(db) +
                          " 'SELECT image_id, camera_id, name FROM images;' >" + Quote(out) +
                          " 2>/dev/null";
  if (std::system(cmd.c_str()) == 0) {
    std::ifstream is(out);
    int image_id, camera_id;
    std::string name;
    while (is >> image_id >> camera_id >> name) ids[name] = {image_id, camera_id};
  }
  if (ids.size() != names.size()) {
    ids.clear();
    for (size_t i = 0; i < names.size(); ++i) {
      ids[names[i]] = {static_cast<int>(i) + 1, static_cast<int>(i) + 1};
    }
  }
  return ids;
}

struct TempDir {
  std::string path;
  bool remove = false;
  ~TempDir() {
    if (remove && !path.empty()) {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  }
};

bool SameIntrinsics(const std::vector<NamedCamera>& cams) {
  for (const auto& c : cams) {
    if ((c.camera.K - cams[0].camera.K).norm() > 1e-9 ||
        (c.camera.dist - cams[0].camera.dist).norm() > 1e-12 ||
        c.camera.width != cams[0].camera.width || c.camera.height != cams[0].camera.height)
      return false;
  }
  return true;
}

}  // namespace

bool MultiviewCaptureOptions::Check() const {
  return !colmap.empty() && max_image_size >= 200 && sift_peak_threshold > 0 &&
         (num_threads >= 1 || num_threads == -1) && pairs_per_camera >= 1 &&
         min_pair_angle_deg >= 0 && max_pair_angle_deg > min_pair_angle_deg &&
         max_pair_angle_deg < 90 && min_consistent >= 0 && fusion_tolerance_mm >= 0 &&
         fusion_tolerance_rel >= 0 && voxel_mm > 0 && stereo.Check() && mesh.Check();
}

Similarity3 AlignSimilarity(const std::vector<Eigen::Vector3d>& src,
                            const std::vector<Eigen::Vector3d>& dst) {
  if (src.size() != dst.size() || src.size() < 3) {
    throw InvalidInput(
        "similarity alignment needs at least 3 matched points, AlignSimilarity; "
        "register more cameras");
  }
  Eigen::Matrix3Xd a(3, src.size()), b(3, dst.size());
  for (size_t i = 0; i < src.size(); ++i) {
    a.col(i) = src[i];
    b.col(i) = dst[i];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(a, b, true);
  Similarity3 s;
  const Eigen::Matrix3d sr = T.topLeftCorner<3, 3>();
  s.scale = std::cbrt(sr.determinant());
  s.R = sr / s.scale;
  s.t = T.topRightCorner<3, 1>();
  return s;
}

namespace {

// The capture folder's calibration (calibration.yml, else a COLMAP text model in sparse/), its
// image names (the calibration's, else images/ sorted) and the images.
struct MultiviewInputs {
  std::vector<NamedCamera> calib;
  std::vector<std::string> names;
  std::vector<cv::Mat> images;
  fs::path image_dir;
};

MultiviewInputs ReadMultiviewInputs(const std::string& dir_in, const MultiviewCaptureOptions& options) {
  const fs::path dir(dir_in);
  MultiviewInputs in;
  in.image_dir = dir / "images";
  if (!fs::is_directory(in.image_dir)) {
    throw IoError("multi-view images folder not found, " + in.image_dir.string() +
                  "; pass a folder with images/ and calibration.yml");
  }
  if (fs::exists(dir / "calibration.yml")) {
    in.calib = ReadMultiviewCalibrationYaml((dir / "calibration.yml").string());
  } else if (fs::exists(dir / "sparse" / "cameras.txt")) {
    in.calib = ReadColmapModelText((dir / "sparse").string());
  }
  if (!in.calib.empty()) {
    for (const auto& c : in.calib) in.names.push_back(c.name);
  } else {
    for (const auto& e : fs::directory_iterator(in.image_dir)) {
      const std::string ext = e.path().extension().string();
      if (ext == ".png" || ext == ".jpg" || ext == ".PNG" || ext == ".JPG")
        in.names.push_back(e.path().filename().string());
    }
    std::sort(in.names.begin(), in.names.end());
  }
  if (in.names.size() < 2) {
    throw InvalidInput("multi-view capture has " + std::to_string(in.names.size()) + " images, " +
                       in.image_dir.string() + "; pass at least two");
  }
  for (size_t i = 0; i < in.names.size(); ++i) {
    const std::string image = PathInside(in.image_dir.string(), in.names[i]);
    if (image.empty())
      throw InvalidInput("image name \"" + PrintableName(in.names[i]) +
                         "\" leaves the images folder, " + in.image_dir.string() +
                         "; name images by their path inside images/");
    in.images.push_back(ReadImageOrThrow(image));
    const cv::Mat& im = in.images.back();
    if (!in.calib.empty() && (im.cols != in.calib[i].camera.width || im.rows != in.calib[i].camera.height)) {
      throw InvalidInput("image " + in.names[i] + " is " + std::to_string(im.cols) + "x" +
                         std::to_string(im.rows) + " but its calibration says " +
                         std::to_string(in.calib[i].camera.width) + "x" +
                         std::to_string(in.calib[i].camera.height) + ", " + dir_in +
                         "; use the images the calibration belongs to");
    }
  }
  if (in.calib.empty() && (!options.run_colmap || options.use_given_poses)) {
    throw InvalidInput("multi-view capture has no calibration.yml and no sparse/ model, " + dir_in +
                       "; add the calibration or run COLMAP's mapper "
                       "(use_given_poses = false)");
  }
  return in;
}

// COLMAP's feature extraction and exhaustive matching into `ws`/database.db; returns whether the
// intrinsics were given (one shared calibration) and so are kept fixed.
bool ExtractAndMatch(const MultiviewInputs& in, const MultiviewCaptureOptions& options,
                     const std::string& ws, const std::string& db) {
  std::string list;
  for (const auto& n : in.names) list += n + "\n";
  WriteTextFileAtomically(ws + "/image_list.txt", list);
  const std::string threads = std::to_string(options.num_threads);
  std::ostringstream fe;
  fe << Quote(options.colmap) << " feature_extractor --database_path " << Quote(db)
     << " --image_path " << Quote(in.image_dir.string()) << " --image_list_path "
     << Quote(ws + "/image_list.txt") << " --ImageReader.single_camera 0"
     << " --SiftExtraction.use_gpu 0 --SiftExtraction.num_threads " << threads
     << " --SiftExtraction.max_image_size " << options.max_image_size
     << " --SiftExtraction.peak_threshold " << options.sift_peak_threshold;
  const bool known_intrinsics = !in.calib.empty() && SameIntrinsics(in.calib);
  if (known_intrinsics) {
    const PinholeCamera& c = in.calib[0].camera;
    char params[256];
    if (c.HasDistortion()) {
      std::snprintf(params, sizeof(params), "%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g",
                    c.K(0, 0), c.K(1, 1), c.K(0, 2) + 0.5, c.K(1, 2) + 0.5, c.dist(0), c.dist(1),
                    c.dist(2), c.dist(3));
      fe << " --ImageReader.camera_model OPENCV";
    } else {
      std::snprintf(params, sizeof(params), "%.10g,%.10g,%.10g,%.10g", c.K(0, 0), c.K(1, 1),
                    c.K(0, 2) + 0.5, c.K(1, 2) + 0.5);
      fe << " --ImageReader.camera_model PINHOLE";
    }
    fe << " --ImageReader.camera_params " << params;
  }
  RunTool(fe.str(), ws + "/feature_extractor.log", "feature_extractor");
  std::ostringstream em;
  em << Quote(options.colmap) << " exhaustive_matcher --database_path " << Quote(db)
     << " --SiftMatching.use_gpu 0 --SiftMatching.num_threads " << threads;
  RunTool(em.str(), ws + "/exhaustive_matcher.log", "exhaustive_matcher");
  return known_intrinsics;
}

const char* const kFixedIntrinsics =
    " --Mapper.ba_refine_focal_length 0 --Mapper.ba_refine_principal_point 0"
    " --Mapper.ba_refine_extra_params 0";

// COLMAP's point_triangulator with the calibration's poses.
ColmapModel TriangulateGivenPoses(const MultiviewInputs& in, const MultiviewCaptureOptions& options,
                                  const std::string& ws, const std::string& db) {
  const auto ids = DatabaseIds(db, in.names, ws);
  ColmapModel known;
  for (size_t i = 0; i < in.calib.size(); ++i) {
    const auto [image_id, camera_id] = ids.at(in.names[i]);
    PinholeCamera intr = in.calib[i].camera;
    intr.cam_from_world = Eigen::Isometry3d::Identity();
    known.cameras[camera_id] = intr;
    ColmapImage im;
    im.image_id = image_id;
    im.camera_id = camera_id;
    im.name = in.names[i];
    im.cam_from_world = in.calib[i].camera.cam_from_world;
    known.images.push_back(im);
  }
  MakeDirectories(ws + "/known");
  MakeDirectories(ws + "/triangulated");
  WriteColmapModelTextFiles(ws + "/known", known);
  std::ostringstream pt;
  pt << Quote(options.colmap) << " point_triangulator --database_path " << Quote(db)
     << " --image_path " << Quote(in.image_dir.string()) << " --input_path " << Quote(ws + "/known")
     << " --output_path " << Quote(ws + "/triangulated") << kFixedIntrinsics;
  RunTool(pt.str(), ws + "/point_triangulator.log", "point_triangulator");
  return ReadColmapModel(ws + "/triangulated");
}

// COLMAP's mapper (poses recovered); the largest of the models it wrote.
ColmapModel MapUnknownPoses(const MultiviewInputs& in, const MultiviewCaptureOptions& options,
                            const std::string& ws, const std::string& db, bool known_intrinsics,
                            const std::string& dir_in) {
  MakeDirectories(ws + "/sparse");
  std::ostringstream mp;
  mp << Quote(options.colmap) << " mapper --database_path " << Quote(db) << " --image_path "
     << Quote(in.image_dir.string()) << " --output_path " << Quote(ws + "/sparse")
     << " --Mapper.num_threads " << options.num_threads << (known_intrinsics ? kFixedIntrinsics : "");
  RunTool(mp.str(), ws + "/mapper.log", "mapper");
  ColmapModel model;
  size_t best = 0;
  for (const auto& e : fs::directory_iterator(ws + "/sparse")) {
    if (!e.is_directory()) continue;
    ColmapModel m = ReadColmapModel(e.path().string());
    if (m.images.size() > best) {
      best = m.images.size();
      model = std::move(m);
    }
  }
  if (model.images.size() < 2) {
    throw SolverError("COLMAP mapper registered " + std::to_string(model.images.size()) +
                      " images, " + dir_in + "; use more overlapping, textured images");
  }
  return model;
}

// The sparse model in a workspace (given, or a temporary folder removed afterwards).
ColmapModel RunColmapSparse(const MultiviewInputs& in, const MultiviewCaptureOptions& options,
                            const std::string& dir_in) {
  TempDir ws;
  if (options.workspace.empty()) {
    std::string templ = (fs::temp_directory_path() / "facerig_colmap_XXXXXX").string();
    if (!mkdtemp(templ.data())) {
      throw IoError("cannot create a temporary COLMAP workspace, " + templ + "; check TMPDIR");
    }
    ws.path = templ;
    ws.remove = true;
  } else {
    ws.path = options.workspace;
    MakeDirectories(ws.path);
  }
  const std::string db = ws.path + "/database.db";
  fs::remove(db);
  const bool known_intrinsics = ExtractAndMatch(in, options, ws.path, db);
  return options.use_given_poses ? TriangulateGivenPoses(in, options, ws.path, db)
                                 : MapUnknownPoses(in, options, ws.path, db, known_intrinsics, dir_in);
}

// RMS and max distance (mm) between matched camera centres.
void CentreErrors(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                  MultiviewResult* result) {
  if (a.empty()) return;
  double sum2 = 0, mx = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = (a[i] - b[i]).norm();
    sum2 += d * d;
    mx = std::max(mx, d);
  }
  result->centre_rms_mm = std::sqrt(sum2 / a.size());
  result->centre_max_mm = mx;
}

// With recovered poses: COLMAP's frame aligned to the calibration's by a similarity of the
// camera centres, and dense stereo on the images COLMAP registered, with its (aligned) poses.
// With given poses: the recovered centres scored against the calibration's.
void AdoptColmapModel(MultiviewInputs& in, const MultiviewCaptureOptions& options,
                      ColmapModel& model, std::vector<NamedCamera>* cams, MultiviewResult* result) {
  result->num_sparse_points = static_cast<int>(model.points.size());
  std::map<std::string, NamedCamera> by_name;
  for (const auto& nc : model.PosedCameras()) by_name[nc.name] = nc;
  if (!options.use_given_poses) {
    std::vector<Eigen::Vector3d> src, dst;
    for (size_t i = 0; i < in.calib.size(); ++i) {
      auto it = by_name.find(in.names[i]);
      if (it == by_name.end()) continue;
      src.push_back(it->second.camera.center());
      dst.push_back(in.calib[i].camera.center());
    }
    if (src.size() >= 3) result->alignment = AlignSimilarity(src, dst);
    const Similarity3& s = result->alignment;
    for (auto& [name, nc] : by_name) {
      const Eigen::Matrix3d Rc = nc.camera.cam_from_world.linear();
      const Eigen::Vector3d tc = nc.camera.cam_from_world.translation();
      nc.camera.cam_from_world.linear() = Rc * s.R.transpose();
      nc.camera.cam_from_world.translation() = -Rc * s.R.transpose() * s.t + s.scale * tc;
    }
    for (auto& p : model.points) p.xyz = s.Apply(p.xyz);
    if (src.size() >= 3) {
      for (auto& p : src) p = s.Apply(p);
      CentreErrors(src, dst, result);
    }
    std::vector<NamedCamera> registered;
    std::vector<cv::Mat> registered_images;
    for (size_t i = 0; i < in.names.size(); ++i) {
      auto it = by_name.find(in.names[i]);
      if (it == by_name.end()) continue;
      registered.push_back(it->second);
      registered_images.push_back(in.images[i]);
    }
    *cams = registered;
    in.images = registered_images;
  } else if (!in.calib.empty()) {
    std::vector<Eigen::Vector3d> got, want;
    for (const auto& c : in.calib) {
      auto it = by_name.find(c.name);
      if (it == by_name.end()) continue;
      got.push_back(it->second.camera.center());
      want.push_back(c.camera.center());
    }
    CentreErrors(got, want, result);
  }
  for (const auto& c : *cams) {
    auto it = by_name.find(c.name);
    if (it != by_name.end()) result->colmap_cameras.push_back(it->second);
  }
}

// Depth range per camera from the sparse points it sees (the options' range without them).
std::vector<std::pair<double, double>> DepthRanges(const std::vector<NamedCamera>& cams,
                                                   const ColmapModel& model,
                                                   const MultiviewCaptureOptions& options) {
  const int n = static_cast<int>(cams.size());
  std::vector<std::pair<double, double>> range(n, {options.stereo.min_depth_mm, options.stereo.max_depth_mm});
  if (model.points.size() < 20) return range;
  for (int i = 0; i < n; ++i) {
    std::vector<double> z;
    for (const auto& p : model.points) {
      Eigen::Vector2d px;
      double d;
      if (cams[i].camera.Project(p.xyz, &px, &d) && px.x() >= 0 && px.y() >= 0 &&
          px.x() < cams[i].camera.width && px.y() < cams[i].camera.height)
        z.push_back(d);
    }
    if (z.size() < 20) continue;
    std::sort(z.begin(), z.end());
    const double lo = z[z.size() / 50], hi = z[z.size() - 1 - z.size() / 50];
    range[i] = {std::max(1.0, lo - 0.15 * (hi - lo) - 20.0), hi + 0.15 * (hi - lo) + 20.0};
  }
  return range;
}

struct DepthMap {
  int cam = -1;
  cv::Mat depth;  // CV_32F in the reference camera, 0 = empty
  StereoPoints points;
};

// Dense stereo on each camera's nearest neighbours by the angle between optical axes.
std::vector<DepthMap> PairDepthMaps(const std::vector<NamedCamera>& cams, const std::vector<cv::Mat>& images,
                                    const std::vector<std::pair<double, double>>& range,
                                    const MultiviewCaptureOptions& options) {
  const int n = static_cast<int>(cams.size());
  std::set<std::pair<int, int>> tried;
  std::vector<DepthMap> maps;
  const double deg = M_PI / 180.0;
  for (int i = 0; i < n; ++i) {
    std::vector<std::pair<double, int>> cand;
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      const double a =
          std::acos(std::clamp(cams[i].camera.forward().dot(cams[j].camera.forward()), -1.0, 1.0));
      if (a >= options.min_pair_angle_deg * deg && a <= options.max_pair_angle_deg * deg)
        cand.push_back({a, j});
    }
    std::sort(cand.begin(), cand.end());
    int made = 0;
    for (const auto& [a, j] : cand) {
      if (made >= options.pairs_per_camera) break;
      const auto key = std::minmax(i, j);
      if (tried.count(key)) {
        ++made;
        continue;
      }
      tried.insert(key);
      StereoCaptureOptions so = options.stereo;
      so.min_depth_mm = std::min(range[i].first, range[j].first);
      so.max_depth_mm = std::max(range[i].second, range[j].second);
      try {
        DepthMap dm;
        dm.points = ComputeStereoPoints(images[i], images[j], cams[i].camera, cams[j].camera, so);
        dm.cam = (dm.points.viewpoint - cams[i].camera.center()).norm() <
                         (dm.points.viewpoint - cams[j].camera.center()).norm()
                     ? i
                     : j;
        maps.push_back(std::move(dm));
        ++made;
      } catch (const InvalidInput&) {
        // Vertical baseline or no overlap: try the next neighbour.
      }
    }
  }
  return maps;
}

// Depth of each map in its reference camera (z-buffer of its points).
void RasterizeDepth(const std::vector<NamedCamera>& cams, std::vector<DepthMap>& maps) {
  for (DepthMap& dm : maps) {
    const PinholeCamera& c = cams[dm.cam].camera;
    dm.depth = cv::Mat::zeros(c.height, c.width, CV_32F);
    for (int y = 0; y < dm.points.points.rows; ++y) {
      for (int x = 0; x < dm.points.points.cols; ++x) {
        const cv::Vec3d p = dm.points.points.at<cv::Vec3d>(y, x);
        if (!std::isfinite(p[0])) continue;
        Eigen::Vector2d px;
        double z;
        if (!c.Project(Eigen::Vector3d(p[0], p[1], p[2]), &px, &z)) continue;
        int u, v;
        if (!NearestPixel(px, c.width, c.height, &u, &v)) continue;
        float& d = dm.depth.at<float>(v, u);
        if (d == 0 || z < d) d = static_cast<float>(z);
      }
    }
  }
}

// The points of map `k` that at least `min_consistent` other maps see at the same depth (or
// that no other map sees, with keep_unverified), as a mask over its pixels.
std::vector<char> ConsistentPoints(const std::vector<NamedCamera>& cams, const std::vector<DepthMap>& maps,
                                   size_t k, const MultiviewCaptureOptions& options) {
  const cv::Mat& pts = maps[k].points.points;
  std::vector<char> keep(static_cast<size_t>(pts.rows) * pts.cols, 0);
  cv::parallel_for_(cv::Range(0, pts.rows), [&](const cv::Range& r) {
    for (int y = r.start; y < r.end; ++y) {
      for (int x = 0; x < pts.cols; ++x) {
        const cv::Vec3d p = pts.at<cv::Vec3d>(y, x);
        if (!std::isfinite(p[0])) continue;
        const Eigen::Vector3d X(p[0], p[1], p[2]);
        int agree = 0, seen = 0;
        for (size_t m = 0; m < maps.size() && agree < options.min_consistent; ++m) {
          if (m == k) continue;
          const PinholeCamera& c = cams[maps[m].cam].camera;
          Eigen::Vector2d px;
          double z;
          if (!c.Project(X, &px, &z)) continue;
          int u, v;
          if (!NearestPixel(px, c.width, c.height, &u, &v)) continue;
          const float d = maps[m].depth.at<float>(v, u);
          if (d > 0) ++seen;
          if (d > 0 && std::abs(d - z) <= options.fusion_tolerance_mm + options.fusion_tolerance_rel * z)
            ++agree;
        }
        if (agree >= options.min_consistent || (seen == 0 && options.keep_unverified))
          keep[static_cast<size_t>(y) * pts.cols + x] = 1;
      }
    }
  });
  return keep;
}

// Cross-view consistent points averaged per voxel: positions, colours and viewpoints.
Mesh FuseDepthMaps(const std::vector<NamedCamera>& cams, const std::vector<DepthMap>& maps,
                   const MultiviewCaptureOptions& options, std::vector<Eigen::Vector3d>* viewpoints) {
  struct Acc {
    Eigen::Vector3d p = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero(), view = Eigen::Vector3d::Zero();
    int n = 0;
  };
  std::unordered_map<long long, Acc> voxels;
  const double vs = options.voxel_mm;
  for (size_t k = 0; k < maps.size(); ++k) {
    const DepthMap& dm = maps[k];
    const cv::Mat& pts = dm.points.points;
    const std::vector<char> keep = ConsistentPoints(cams, maps, k, options);
    for (int y = 0; y < pts.rows; ++y) {
      for (int x = 0; x < pts.cols; ++x) {
        if (!keep[static_cast<size_t>(y) * pts.cols + x]) continue;
        const cv::Vec3d p = pts.at<cv::Vec3d>(y, x);
        const long long ix = static_cast<long long>(std::floor(p[0] / vs)) + (1 << 20);
        const long long iy = static_cast<long long>(std::floor(p[1] / vs)) + (1 << 20);
        const long long iz = static_cast<long long>(std::floor(p[2] / vs)) + (1 << 20);
        Acc& a = voxels[(ix << 42) | (iy << 21) | iz];
        a.p += Eigen::Vector3d(p[0], p[1], p[2]);
        const cv::Vec3b bgr = dm.points.colors.at<cv::Vec3b>(y, x);
        a.c += Eigen::Vector3d(bgr[2], bgr[1], bgr[0]);
        a.view += dm.points.viewpoint;
        ++a.n;
      }
    }
  }
  Mesh cloud;
  cloud.V.resize(static_cast<Eigen::Index>(voxels.size()), 3);
  cloud.C.resize(cloud.V.rows(), 3);
  viewpoints->reserve(voxels.size());
  Eigen::Index row = 0;
  for (const auto& [key, a] : voxels) {
    cloud.V.row(row) = (a.p / a.n).transpose();
    const Eigen::Vector3d c = a.c / a.n;
    cloud.C.row(row) << static_cast<std::uint8_t>(std::lround(c.x())),
        static_cast<std::uint8_t>(std::lround(c.y())), static_cast<std::uint8_t>(std::lround(c.z()));
    viewpoints->push_back(a.view / a.n);
    ++row;
  }
  return cloud;
}

}  // namespace

MultiviewResult ReconstructMultiview(const std::string& dir_in,
                                     const MultiviewCaptureOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "multi-view options are out of range, ReconstructMultiview; see "
        "MultiviewCaptureOptions for the valid ranges");
  }
  MultiviewInputs in = ReadMultiviewInputs(dir_in, options);
  MultiviewResult result;
  std::vector<NamedCamera> cams = in.calib;  // cameras used for dense stereo
  ColmapModel model;
  if (options.run_colmap) {
    model = RunColmapSparse(in, options, dir_in);
    AdoptColmapModel(in, options, model, &cams, &result);
  }
  result.cameras = cams;
  std::vector<DepthMap> maps = PairDepthMaps(cams, in.images, DepthRanges(cams, model, options), options);
  result.num_pairs = static_cast<int>(maps.size());
  if (maps.empty()) {
    throw InvalidInput(
        "no camera pair gave a depth map, ReconstructMultiview; check that "
        "neighbouring cameras overlap and sit side by side");
  }
  RasterizeDepth(cams, maps);
  std::vector<Eigen::Vector3d> viewpoints;
  const Mesh cloud = FuseDepthMaps(cams, maps, options, &viewpoints);
  result.num_fused_points = static_cast<int>(cloud.V.rows());
  result.mesh = MeshPointCloud(cloud, viewpoints, options.mesh);
  return result;
}

Mesh CaptureMultiview(const std::string& dir, const MultiviewCaptureOptions& options) {
  return ReconstructMultiview(dir, options).mesh;
}

}  // namespace facerig
