#include "capture/colmap_io.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <sstream>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"

namespace facerig {
namespace fs = std::filesystem;
namespace {

// Little-endian cursor over a whole file; every read is bounds-checked.
class BinaryReader {
 public:
  BinaryReader(std::string data, std::string path)
      : data_(std::move(data)), path_(std::move(path)) {}
  template <typename T>
  T Read(const std::string& what) {
    if (pos_ + sizeof(T) > data_.size()) {
      throw InvalidInput("COLMAP binary file is truncated (reading " + what + " at byte " +
                         std::to_string(pos_) + "), " + path_ + "; re-export the model");
    }
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  std::string ReadString(const std::string& what) {
    const size_t end = data_.find('\0', pos_);
    if (end == std::string::npos) {
      throw InvalidInput("COLMAP binary file is truncated (reading " + what + "), " + path_ +
                         "; re-export the model");
    }
    std::string s = data_.substr(pos_, end - pos_);
    pos_ = end + 1;
    return s;
  }
  void Skip(std::uint64_t bytes, const std::string& what) {
    if (bytes > data_.size() - pos_) {
      throw InvalidInput("COLMAP binary file is truncated (skipping " + what + "), " + path_ +
                         "; re-export the model");
    }
    pos_ += bytes;
  }
  size_t remaining() const { return data_.size() - pos_; }
  const std::string& path() const { return path_; }

 private:
  std::string data_;
  std::string path_;
  size_t pos_ = 0;
};

class BinaryWriter {
 public:
  template <typename T>
  void Write(T v) {
    out_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void WriteString(const std::string& s) { out_.append(s.c_str(), s.size() + 1); }
  const std::string& data() const { return out_; }

 private:
  std::string out_;
};

// COLMAP camera model ids and parameter counts (src/base/camera_models.h).
int NumParams(int model_id) {
  switch (model_id) {
    case 0:
      return 3;  // SIMPLE_PINHOLE
    case 1:
      return 4;  // PINHOLE
    case 2:
      return 4;  // SIMPLE_RADIAL
    case 3:
      return 5;  // RADIAL
    case 4:
      return 8;  // OPENCV
    case 5:
      return 8;  // OPENCV_FISHEYE
    case 6:
      return 12;  // FULL_OPENCV
    case 7:
      return 5;  // FOV
    case 8:
      return 4;  // SIMPLE_RADIAL_FISHEYE
    case 9:
      return 5;  // RADIAL_FISHEYE
    case 10:
      return 12;  // THIN_PRISM_FISHEYE
    default:
      return -1;
  }
}

PinholeCamera CameraFromParams(int model_id, int w, int h, const std::vector<double>& p,
                               const std::string& where) {
  PinholeCamera cam;
  cam.width = w;
  cam.height = h;
  double fx, fy, cx, cy;
  switch (model_id) {
    case 0:
      fx = fy = p[0], cx = p[1], cy = p[2];
      break;
    case 1:
      fx = p[0], fy = p[1], cx = p[2], cy = p[3];
      break;
    case 2:
      fx = fy = p[0], cx = p[1], cy = p[2], cam.dist(0) = p[3];
      break;
    case 3:
      fx = fy = p[0], cx = p[1], cy = p[2], cam.dist(0) = p[3], cam.dist(1) = p[4];
      break;
    case 4:
      fx = p[0], fy = p[1], cx = p[2], cy = p[3];
      for (int i = 0; i < 4; ++i) cam.dist(i) = p[4 + i];
      break;
    case 6:
      fx = p[0], fy = p[1], cx = p[2], cy = p[3];
      for (int i = 0; i < 5; ++i) cam.dist(i) = p[4 + i];
      if (p[9] != 0 || p[10] != 0 || p[11] != 0) {
        throw InvalidInput("FULL_OPENCV camera with nonzero k4..k6 is not supported, " + where +
                           "; use PINHOLE, OPENCV or FULL_OPENCV without k4..k6");
      }
      break;
    default:
      throw InvalidInput("unsupported COLMAP camera model id " + std::to_string(model_id) + ", " +
                         where + "; use a pinhole model (SIMPLE_PINHOLE .. OPENCV)");
  }
  cam.K << fx, 0, cx - 0.5, 0, fy, cy - 0.5, 0, 0, 1;
  if (!cam.Check()) {
    throw InvalidInput("invalid COLMAP camera (size or focal length), " + where +
                       "; fix the camera");
  }
  return cam;
}

std::vector<ColmapPoint3D> ReadPointsText(const std::string& path) {
  const std::string text = ReadFileToString(path);
  std::istringstream is(text);
  std::string line;
  long no = 0;
  std::vector<ColmapPoint3D> out;
  while (std::getline(is, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const size_t first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ls(line);
    ColmapPoint3D p;
    int r, g, b;
    if (!(ls >> p.id >> p.xyz.x() >> p.xyz.y() >> p.xyz.z() >> r >> g >> b >> p.error) || r < 0 ||
        r > 255 || g < 0 || g > 255 || b < 0 || b > 255 || !p.xyz.allFinite()) {
      throw InvalidInput("malformed point line (want POINT3D_ID X Y Z R G B ERROR TRACK[]), " +
                         path + ":" + std::to_string(no) + "; fix the line");
    }
    p.rgb = {static_cast<std::uint8_t>(r), static_cast<std::uint8_t>(g),
             static_cast<std::uint8_t>(b)};
    long long image_id, point2d;
    while (ls >> image_id) {
      if (!(ls >> point2d)) {
        throw InvalidInput("point track has an odd number of entries, " + path + ":" +
                           std::to_string(no) + "; write IMAGE_ID POINT2D_IDX pairs");
      }
      p.image_ids.push_back(static_cast<int>(image_id));
    }
    if (!ls.eof()) {
      throw InvalidInput("non-numeric point track entry, " + path + ":" + std::to_string(no) +
                         "; fix the line");
    }
    out.push_back(std::move(p));
  }
  return out;
}

std::string Num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

}  // namespace

std::vector<NamedCamera> ColmapModel::PosedCameras() const {
  std::vector<NamedCamera> out;
  for (const ColmapImage& im : images) {
    auto it = cameras.find(im.camera_id);
    if (it == cameras.end()) {
      throw InvalidInput("image '" + im.name + "' names unknown camera id " +
                         std::to_string(im.camera_id) +
                         ", COLMAP model; add the camera to the model");
    }
    NamedCamera nc{im.name, it->second};
    nc.camera.cam_from_world = im.cam_from_world;
    out.push_back(nc);
  }
  return out;
}

ColmapModel ReadColmapModelTextFiles(const std::string& dir) {
  ColmapModel m;
  m.cameras = ReadColmapCamerasText(dir + "/cameras.txt");
  m.images = ReadColmapImagesText(dir + "/images.txt");
  if (fs::exists(dir + "/points3D.txt")) m.points = ReadPointsText(dir + "/points3D.txt");
  m.PosedCameras();  // checks the camera ids
  return m;
}

ColmapModel ReadColmapModelBinaryFiles(const std::string& dir) {
  ColmapModel m;
  {
    const std::string path = dir + "/cameras.bin";
    BinaryReader r(ReadFileToString(path), path);
    const auto n = r.Read<std::uint64_t>("camera count");
    if (n > r.remaining() / 24 + 1) {
      throw InvalidInput("COLMAP camera count " + std::to_string(n) + " exceeds the file, " + path +
                         "; re-export the model");
    }
    for (std::uint64_t i = 0; i < n; ++i) {
      const std::string rec = "camera record " + std::to_string(i);
      const int id = r.Read<std::int32_t>(rec);
      const int model = r.Read<std::int32_t>(rec);
      const auto w = r.Read<std::uint64_t>(rec), h = r.Read<std::uint64_t>(rec);
      const int np = NumParams(model);
      const std::string where = path + " " + rec;
      if (np < 0) {
        throw InvalidInput("unknown COLMAP camera model id " + std::to_string(model) + ", " +
                           where + "; re-export the model");
      }
      if (w == 0 || h == 0 || w > kMaxColmapImageSide || h > kMaxColmapImageSide) {
        throw InvalidInput("invalid camera size, " + where + "; re-export the model");
      }
      std::vector<double> p(np);
      for (double& v : p) {
        v = r.Read<double>(rec);
        if (!std::isfinite(v)) {
          throw InvalidInput("non-finite camera parameter, " + where + "; re-export the model");
        }
      }
      if (m.cameras.count(id)) {
        throw InvalidInput("duplicate camera id " + std::to_string(id) + ", " + where +
                           "; make ids unique");
      }
      m.cameras[id] = CameraFromParams(model, static_cast<int>(w), static_cast<int>(h), p, where);
    }
  }
  {
    const std::string path = dir + "/images.bin";
    BinaryReader r(ReadFileToString(path), path);
    const auto n = r.Read<std::uint64_t>("image count");
    if (n > r.remaining() / 64 + 1) {
      throw InvalidInput("COLMAP image count " + std::to_string(n) + " exceeds the file, " + path +
                         "; re-export the model");
    }
    for (std::uint64_t i = 0; i < n; ++i) {
      const std::string rec = "image record " + std::to_string(i);
      ColmapImage im;
      im.image_id = static_cast<int>(r.Read<std::uint32_t>(rec));
      double q[4], t[3];
      for (double& v : q) v = r.Read<double>(rec);
      for (double& v : t) v = r.Read<double>(rec);
      im.camera_id = static_cast<int>(r.Read<std::uint32_t>(rec));
      im.name = r.ReadString(rec);
      const auto np = r.Read<std::uint64_t>(rec);
      r.Skip(np > (1ULL << 40) ? (1ULL << 62) : np * 24, rec + " points");
      const Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
      const Eigen::Vector3d tv(t[0], t[1], t[2]);
      if (!quat.coeffs().allFinite() || !tv.allFinite() || std::abs(quat.norm() - 1.0) > 1e-3) {
        throw InvalidInput("image pose is not finite or the quaternion is not unit, " + path + " " +
                           rec + "; re-export the model");
      }
      im.cam_from_world = Eigen::Isometry3d::Identity();
      im.cam_from_world.linear() = quat.normalized().toRotationMatrix();
      im.cam_from_world.translation() = tv;
      m.images.push_back(im);
    }
  }
  const std::string ppath = dir + "/points3D.bin";
  if (fs::exists(ppath)) {
    BinaryReader r(ReadFileToString(ppath), ppath);
    const auto n = r.Read<std::uint64_t>("point count");
    if (n > r.remaining() / 43 + 1) {
      throw InvalidInput("COLMAP point count " + std::to_string(n) + " exceeds the file, " + ppath +
                         "; re-export the model");
    }
    m.points.reserve(n);
    for (std::uint64_t i = 0; i < n; ++i) {
      const std::string rec = "point record " + std::to_string(i);
      ColmapPoint3D p;
      p.id = r.Read<std::uint64_t>(rec);
      for (int k = 0; k < 3; ++k) p.xyz[k] = r.Read<double>(rec);
      for (int k = 0; k < 3; ++k) p.rgb[k] = r.Read<std::uint8_t>(rec);
      p.error = r.Read<double>(rec);
      const auto len = r.Read<std::uint64_t>(rec);
      if (len > r.remaining() / 8) {
        throw InvalidInput("point track longer than the file, " + ppath + " " + rec +
                           "; re-export the model");
      }
      for (std::uint64_t k = 0; k < len; ++k) {
        p.image_ids.push_back(static_cast<int>(r.Read<std::uint32_t>(rec)));
        r.Read<std::uint32_t>(rec);
      }
      if (!p.xyz.allFinite()) {
        throw InvalidInput("non-finite point, " + ppath + " " + rec + "; re-export the model");
      }
      m.points.push_back(std::move(p));
    }
  }
  m.PosedCameras();
  return m;
}

ColmapModel ReadColmapModel(const std::string& dir) {
  if (fs::exists(dir + "/cameras.bin")) return ReadColmapModelBinaryFiles(dir);
  if (fs::exists(dir + "/cameras.txt")) return ReadColmapModelTextFiles(dir);
  throw IoError("no COLMAP model (cameras.bin or cameras.txt), " + dir +
                "; pass a sparse model folder");
}

void WriteColmapModelBinary(const std::string& dir, const ColmapModel& model) {
  BinaryWriter cams, imgs, pts;
  cams.Write<std::uint64_t>(model.cameras.size());
  for (const auto& [id, c] : model.cameras) {
    c.Validate("COLMAP camera " + std::to_string(id));
    const bool distorted = c.HasDistortion();
    if (distorted && c.dist(4) != 0) {
      throw InvalidInput("camera " + std::to_string(id) +
                         " has k3, WriteColmapModelBinary; "
                         "the binary writer supports k1 k2 p1 p2 only");
    }
    cams.Write<std::int32_t>(id);
    cams.Write<std::int32_t>(distorted ? 4 : 1);
    cams.Write<std::uint64_t>(c.width);
    cams.Write<std::uint64_t>(c.height);
    cams.Write<double>(c.K(0, 0));
    cams.Write<double>(c.K(1, 1));
    cams.Write<double>(c.K(0, 2) + 0.5);
    cams.Write<double>(c.K(1, 2) + 0.5);
    if (distorted)
      for (int i = 0; i < 4; ++i) cams.Write<double>(c.dist(i));
  }
  imgs.Write<std::uint64_t>(model.images.size());
  for (const ColmapImage& im : model.images) {
    const Eigen::Quaterniond q(im.cam_from_world.linear());
    imgs.Write<std::uint32_t>(im.image_id);
    imgs.Write<double>(q.w());
    imgs.Write<double>(q.x());
    imgs.Write<double>(q.y());
    imgs.Write<double>(q.z());
    for (int k = 0; k < 3; ++k) imgs.Write<double>(im.cam_from_world.translation()[k]);
    imgs.Write<std::uint32_t>(im.camera_id);
    imgs.WriteString(im.name);
    imgs.Write<std::uint64_t>(0);
  }
  pts.Write<std::uint64_t>(model.points.size());
  for (const ColmapPoint3D& p : model.points) {
    pts.Write<std::uint64_t>(p.id);
    for (int k = 0; k < 3; ++k) pts.Write<double>(p.xyz[k]);
    for (int k = 0; k < 3; ++k) pts.Write<std::uint8_t>(p.rgb[k]);
    pts.Write<double>(p.error);
    pts.Write<std::uint64_t>(p.image_ids.size());
    for (size_t k = 0; k < p.image_ids.size(); ++k) {
      pts.Write<std::uint32_t>(p.image_ids[k]);
      pts.Write<std::uint32_t>(static_cast<std::uint32_t>(k));
    }
  }
  auto write = [](const std::string& path, const std::string& data) {
    WriteFileAtomically(path, [&](std::ostream& os) { os.write(data.data(), data.size()); });
  };
  write(dir + "/cameras.bin", cams.data());
  write(dir + "/images.bin", imgs.data());
  write(dir + "/points3D.bin", pts.data());
}

void WriteColmapModelTextFiles(const std::string& dir, const ColmapModel& model) {
  std::ostringstream cs, is, ps;
  cs << "# CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  for (const auto& [id, c] : model.cameras) {
    if (c.dist(4) != 0) {
      cs << id << " FULL_OPENCV " << c.width << " " << c.height << " " << Num(c.K(0, 0)) << " "
         << Num(c.K(1, 1)) << " " << Num(c.K(0, 2) + 0.5) << " " << Num(c.K(1, 2) + 0.5);
      for (int i = 0; i < 5; ++i) cs << " " << Num(c.dist(i));
      cs << " 0 0 0\n";
    } else if (c.HasDistortion()) {
      cs << id << " OPENCV " << c.width << " " << c.height << " " << Num(c.K(0, 0)) << " "
         << Num(c.K(1, 1)) << " " << Num(c.K(0, 2) + 0.5) << " " << Num(c.K(1, 2) + 0.5);
      for (int i = 0; i < 4; ++i) cs << " " << Num(c.dist(i));
      cs << "\n";
    } else {
      cs << id << " PINHOLE " << c.width << " " << c.height << " " << Num(c.K(0, 0)) << " "
         << Num(c.K(1, 1)) << " " << Num(c.K(0, 2) + 0.5) << " " << Num(c.K(1, 2) + 0.5) << "\n";
    }
  }
  is << "# IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n# POINTS2D[]\n";
  for (const ColmapImage& im : model.images) {
    const Eigen::Quaterniond q(im.cam_from_world.linear());
    const Eigen::Vector3d t = im.cam_from_world.translation();
    is << im.image_id << " " << Num(q.w()) << " " << Num(q.x()) << " " << Num(q.y()) << " "
       << Num(q.z()) << " " << Num(t.x()) << " " << Num(t.y()) << " " << Num(t.z()) << " "
       << im.camera_id << " " << im.name << "\n\n";
  }
  ps << "# POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n";
  for (const ColmapPoint3D& p : model.points) {
    ps << p.id << " " << Num(p.xyz.x()) << " " << Num(p.xyz.y()) << " " << Num(p.xyz.z()) << " "
       << int(p.rgb[0]) << " " << int(p.rgb[1]) << " " << int(p.rgb[2]) << " " << Num(p.error);
    for (size_t k = 0; k < p.image_ids.size(); ++k) ps << " " << p.image_ids[k] << " " << k;
    ps << "\n";
  }
  WriteTextFileAtomically(dir + "/cameras.txt", cs.str());
  WriteTextFileAtomically(dir + "/images.txt", is.str());
  WriteTextFileAtomically(dir + "/points3D.txt", ps.str());
}

ColmapFused ReadColmapFused(const std::string& ply_path) {
  ColmapFused out;
  out.cloud = ReadMesh(ply_path);
  const std::string vis_path = ply_path + ".vis";
  if (fs::exists(vis_path)) {
    BinaryReader r(ReadFileToString(vis_path), vis_path);
    const auto n = r.Read<std::uint64_t>("point count");
    if (n != static_cast<std::uint64_t>(out.cloud.num_vertices())) {
      throw InvalidInput("visibility file has " + std::to_string(n) + " points, the cloud " +
                         std::to_string(out.cloud.num_vertices()) + ", " + vis_path +
                         "; use the .vis written with this fused.ply");
    }
    out.visibility.resize(n);
    for (std::uint64_t i = 0; i < n; ++i) {
      const std::string rec = "point " + std::to_string(i);
      const auto m = r.Read<std::uint32_t>(rec);
      if (m > r.remaining() / 4) {
        throw InvalidInput("visibility list longer than the file, " + vis_path + " " + rec +
                           "; re-export the dense model");
      }
      out.visibility[i].resize(m);
      for (auto& v : out.visibility[i]) v = static_cast<int>(r.Read<std::uint32_t>(rec));
    }
  }
  return out;
}

void WriteColmapVisibility(const std::string& path, const std::vector<std::vector<int>>& vis) {
  BinaryWriter w;
  w.Write<std::uint64_t>(vis.size());
  for (const auto& v : vis) {
    w.Write<std::uint32_t>(static_cast<std::uint32_t>(v.size()));
    for (int i : v) w.Write<std::uint32_t>(static_cast<std::uint32_t>(i));
  }
  WriteFileAtomically(path, [&](std::ostream& os) { os.write(w.data().data(), w.data().size()); });
}

}  // namespace facerig
