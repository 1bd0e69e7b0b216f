// COLMAP workspaces: the sparse model in text and binary form (cameras, images, points3D; ids
// need not be contiguous), the dense point cloud dense/fused.ply with its visibility file
// fused.ply.vis, and COLMAP's meshes (meshed-poisson.ply, meshed-delaunay.ply).
//
// Frames and units: COLMAP's world frame and unit, unchanged (a reconstruction without known
// poses has no metric scale; `ColmapCaptureOptions::scale` multiplies positions, as
// docs/pipeline.md's --units does). Pixel centres are converted to OpenCV's (cx_ours = cx_colmap -
// 0.5), as in core/camera.h.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "capture/point_cloud_mesh.h"
#include "core/camera.h"
#include "core/mesh.h"

namespace facerig {

struct ColmapPoint3D {
  std::uint64_t id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::array<std::uint8_t, 3> rgb = {0, 0, 0};
  double error = 0.0;
  /// Image ids of the track (one per observation).
  std::vector<int> image_ids;
};

struct ColmapModel {
  /// Camera id -> intrinsics (pose identity).
  std::map<int, PinholeCamera> cameras;
  /// Registered images in file order; cam_from_world in COLMAP's world frame.
  std::vector<ColmapImage> images;
  std::vector<ColmapPoint3D> points;
  /// One posed camera per image (intrinsics of its camera id), in image order. Throws
  /// InvalidInput if an image names an unknown camera.
  std::vector<NamedCamera> PosedCameras() const;
};

/// Reads a sparse model folder: cameras/images/points3D .bin when cameras.bin exists, else
/// the .txt files. IoError if neither exists; InvalidInput naming file and line (text) or
/// record (binary) on malformed content.
ColmapModel ReadColmapModel(const std::string& dir);
ColmapModel ReadColmapModelTextFiles(const std::string& dir);
ColmapModel ReadColmapModelBinaryFiles(const std::string& dir);
/// Writes cameras.bin, images.bin, points3D.bin (COLMAP 3.x layout) into an existing folder.
/// Cameras are written as PINHOLE, or OPENCV when distorted (k3 must be 0 then).
void WriteColmapModelBinary(const std::string& dir, const ColmapModel& model);
/// Writes the three .txt files (points3D included) into an existing folder.
void WriteColmapModelTextFiles(const std::string& dir, const ColmapModel& model);

/// COLMAP's fused.ply: points (V), normals (N) and colours (C) when present, no faces; and
/// fused.ply.vis when it exists beside it: per point the indices of the images that see it.
struct ColmapFused {
  Mesh cloud;
  std::vector<std::vector<int>> visibility;
};
ColmapFused ReadColmapFused(const std::string& ply_path);
/// Writes a fused.ply.vis file (uint64 count, then per point uint32 n and n uint32 indices).
void WriteColmapVisibility(const std::string& path, const std::vector<std::vector<int>>& vis);

struct ColmapCaptureOptions {
  /// Multiplies every position (e.g. 1000 for a model in metres). > 0.
  double scale = 1.0;
  /// Meshing of fused.ply or of the sparse points when the workspace has no mesh.
  PointCloudMeshOptions points;
  /// Use meshed-poisson.ply / meshed-delaunay.ply when present (else mesh the points).
  bool use_colmap_mesh = true;
  bool Check() const;
};

/// `facerig capture --colmap DIR`: DIR is a COLMAP workspace (or its dense/ folder). Uses, in
/// order: dense/meshed-poisson.ply, dense/meshed-delaunay.ply, dense/fused.ply (Poisson with
/// normals oriented to the cameras that see each point), the sparse points (sparse/0, sparse
/// or DIR itself). Throws IoError if none is there.
Mesh CaptureColmap(const std::string& dir, const ColmapCaptureOptions& options = {});

}  // namespace facerig
