// `facerig capture --colmap DIR`: a COLMAP workspace to a face mesh (see capture/colmap_io.h).
// Kept apart from the readers in colmap_io.cc so the readers build (and fuzz) without PCL.
#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>

#include "capture/colmap_io.h"
#include "core/errors.h"
#include "core/mesh_io.h"

namespace facerig {
namespace fs = std::filesystem;
namespace {

// The folders of a workspace where a sparse model may be.
std::string FindSparseDir(const fs::path& dir) {
  for (const fs::path& c : {dir / "sparse" / "0", dir / "sparse", dir, dir / "dense" / "sparse",
                            dir / "dense" / "0" / "sparse"}) {
    if (fs::exists(c / "cameras.bin") || fs::exists(c / "cameras.txt")) return c.string();
  }
  return "";
}

}  // namespace

bool ColmapCaptureOptions::Check() const {
  return scale > 0 && std::isfinite(scale) && points.Check();
}

Mesh CaptureColmap(const std::string& dir_in, const ColmapCaptureOptions& options) {
  if (!options.Check()) {
    throw InvalidInput("COLMAP capture options are out of range, CaptureColmap; use scale > 0");
  }
  const fs::path dir(dir_in);
  if (!fs::is_directory(dir)) {
    throw IoError("COLMAP workspace not found, " + dir_in + "; pass a COLMAP project folder");
  }
  auto scaled = [&](Mesh m) {
    m.V *= options.scale;
    return m;
  };
  const std::vector<fs::path> dense_dirs = {dir / "dense" / "0", dir / "dense", dir};
  if (options.use_colmap_mesh) {
    for (const char* name : {"meshed-poisson.ply", "meshed-delaunay.ply"}) {
      for (const fs::path& d : dense_dirs) {
        if (fs::exists(d / name)) {
          Mesh m = ReadMesh((d / name).string());
          if (m.num_faces() == 0) {
            throw InvalidInput("COLMAP mesh has no faces, " + (d / name).string() +
                               "; re-run the mesher");
          }
          return scaled(std::move(m));
        }
      }
    }
  }
  const std::string sparse = FindSparseDir(dir);
  ColmapModel model;
  if (!sparse.empty()) model = ReadColmapModel(sparse);
  for (const fs::path& d : dense_dirs) {
    if (!fs::exists(d / "fused.ply")) continue;
    ColmapFused fused = ReadColmapFused((d / "fused.ply").string());
    std::vector<Eigen::Vector3d> viewpoints;
    // The dense workspace's image indices follow the (undistorted) model's images in order.
    const auto cams = model.PosedCameras();
    if (!fused.visibility.empty() && !cams.empty()) {
      viewpoints.resize(fused.cloud.num_vertices());
      for (int i = 0; i < fused.cloud.num_vertices(); ++i) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int n = 0;
        for (int k : fused.visibility[i]) {
          if (k >= 0 && k < static_cast<int>(cams.size())) {
            sum += cams[k].camera.center();
            ++n;
          }
        }
        viewpoints[i] =
            n > 0 ? Eigen::Vector3d(sum / n) : Eigen::Vector3d(fused.cloud.V.row(i).transpose());
      }
    }
    for (auto& v : viewpoints) v *= options.scale;
    return MeshPointCloud(scaled(std::move(fused.cloud)), viewpoints, options.points);
  }
  if (sparse.empty()) {
    throw IoError("no COLMAP mesh, fused.ply or sparse model, " + dir_in +
                  "; pass a workspace with sparse/ or dense/");
  }
  if (model.points.size() < 20) {
    throw InvalidInput("COLMAP sparse model has only " + std::to_string(model.points.size()) +
                       " points, " + sparse + "; run the dense steps or pass a denser model");
  }
  std::map<int, Eigen::Vector3d> centre_of_image;
  for (const auto& im : model.images)
    centre_of_image[im.image_id] = im.cam_from_world.inverse().translation();
  Mesh cloud;
  cloud.V.resize(static_cast<Eigen::Index>(model.points.size()), 3);
  cloud.C.resize(cloud.V.rows(), 3);
  std::vector<Eigen::Vector3d> viewpoints(model.points.size());
  for (size_t i = 0; i < model.points.size(); ++i) {
    const auto& p = model.points[i];
    cloud.V.row(i) = p.xyz.transpose() * options.scale;
    cloud.C.row(i) << p.rgb[0], p.rgb[1], p.rgb[2];
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    int n = 0;
    for (int id : p.image_ids) {
      auto it = centre_of_image.find(id);
      if (it != centre_of_image.end()) {
        sum += it->second;
        ++n;
      }
    }
    viewpoints[i] = (n > 0 ? Eigen::Vector3d(sum / n) : p.xyz) * options.scale;
  }
  return MeshPointCloud(cloud, viewpoints, options.points);
}

}  // namespace facerig
