// The only file of facerig that includes PCL (slow to compile; keep it that way).
#include "capture/point_cloud_mesh.h"

#include <pcl/features/normal_3d_omp.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/surface/poisson.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <thread>

#include "capture/organized_mesh.h"
#include "core/errors.h"
#include "core/mesh_io.h"

namespace facerig {
namespace {

// A viewpoint on the convex side of the cloud: along the axis of least variance, on the side
// toward which the middle of the cloud bulges.
Eigen::Vector3d GuessViewpoint(const Mesh& cloud) {
  const Eigen::Vector3d c = cloud.V.colwise().mean().transpose();
  const Eigen::MatrixXd X = cloud.V.rowwise() - c.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es((X.transpose() * X) / X.rows());
  const Eigen::Vector3d axis = es.eigenvectors().col(0);
  const Eigen::Vector3d u = es.eigenvectors().col(2), v = es.eigenvectors().col(1);
  const double ru = std::sqrt(std::max(es.eigenvalues()(2), 1e-12));
  const double rv = std::sqrt(std::max(es.eigenvalues()(1), 1e-12));
  double central = 0;
  int n = 0;
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    const Eigen::Vector3d p = X.row(i).transpose();
    const double a = p.dot(u) / ru, b = p.dot(v) / rv;
    if (a * a + b * b < 0.25) {
      central += p.dot(axis);
      ++n;
    }
  }
  const double sign = (n > 0 && central < 0) ? -1.0 : 1.0;
  const double extent = 4.0 * std::max(ru, rv) + 1.0;
  return c + sign * axis * extent;
}

}  // namespace

bool PointCloudMeshOptions::Check() const {
  return poisson_depth >= 5 && poisson_depth <= 12 && samples_per_node >= 1.0 && neighbours >= 5 &&
         trim_factor > 0 && min_component_faces >= 0 && num_threads >= 0;
}

Mesh MeshPointCloud(const Mesh& cloud, const std::vector<Eigen::Vector3d>& viewpoints,
                    const PointCloudMeshOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "point cloud meshing options are out of range, MeshPointCloud; see "
        "PointCloudMeshOptions for the valid ranges");
  }
  const int n = cloud.num_vertices();
  if (n < 20) {
    throw InvalidInput("point cloud has " + std::to_string(n) +
                       " points, MeshPointCloud; pass at least 20 points");
  }
  if (!cloud.V.allFinite()) {
    throw InvalidInput("point cloud has non-finite coordinates, MeshPointCloud; drop them");
  }
  if (!viewpoints.empty() && viewpoints.size() != 1 && static_cast<int>(viewpoints.size()) != n) {
    throw InvalidInput("point cloud has " + std::to_string(n) + " points and " +
                       std::to_string(viewpoints.size()) +
                       " viewpoints, MeshPointCloud; pass one per point, one, or none");
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr xyz(new pcl::PointCloud<pcl::PointXYZ>);
  xyz->resize(n);
  for (int i = 0; i < n; ++i) {
    (*xyz)[i] = pcl::PointXYZ(static_cast<float>(cloud.V(i, 0)), static_cast<float>(cloud.V(i, 1)),
                              static_cast<float>(cloud.V(i, 2)));
  }
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(xyz);

  // Median spacing: distance to the nearest other point.
  std::vector<float> spacing(n);
  {
    std::vector<int> idx(2);
    std::vector<float> d2(2);
    for (int i = 0; i < n; ++i) {
      spacing[i] = tree->nearestKSearch(i, 2, idx, d2) == 2 ? std::sqrt(d2[1]) : 0.f;
    }
  }
  std::nth_element(spacing.begin(), spacing.begin() + n / 2, spacing.end());
  const double median_spacing = std::max(1e-6f, spacing[n / 2]);

  // Normals, oriented toward the viewpoints.
  Eigen::MatrixX3d normals(n, 3);
  if (cloud.has_normals() && !options.recompute_normals) {
    normals = cloud.N;
  } else {
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne;
    const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
    ne.setNumberOfThreads(options.num_threads > 0 ? options.num_threads : hw);
    ne.setInputCloud(xyz);
    ne.setSearchMethod(tree);
    ne.setKSearch(options.neighbours);
    pcl::PointCloud<pcl::Normal> pn;
    ne.compute(pn);
    for (int i = 0; i < n; ++i) {
      const auto& q = pn[i];
      if (std::isfinite(q.normal_x)) {
        normals.row(i) << q.normal_x, q.normal_y, q.normal_z;
      } else {
        normals.row(i).setZero();
      }
    }
  }
  const Eigen::Vector3d guessed =
      viewpoints.empty() && !(cloud.has_normals() && !options.recompute_normals)
          ? GuessViewpoint(cloud)
          : Eigen::Vector3d::Zero();
  const bool orient = !viewpoints.empty() || !(cloud.has_normals() && !options.recompute_normals);
  pcl::PointCloud<pcl::PointNormal>::Ptr pnc(new pcl::PointCloud<pcl::PointNormal>);
  pnc->reserve(n);
  for (int i = 0; i < n; ++i) {
    Eigen::Vector3d nn = normals.row(i).transpose();
    if (!(nn.norm() > 0.5)) continue;
    if (orient) {
      const Eigen::Vector3d vp = viewpoints.empty()       ? guessed
                                 : viewpoints.size() == 1 ? viewpoints[0]
                                                          : viewpoints[i];
      if (nn.dot(vp - cloud.V.row(i).transpose()) < 0) nn = -nn;
    }
    pcl::PointNormal p;
    p.x = (*xyz)[i].x;
    p.y = (*xyz)[i].y;
    p.z = (*xyz)[i].z;
    p.normal_x = static_cast<float>(nn.x());
    p.normal_y = static_cast<float>(nn.y());
    p.normal_z = static_cast<float>(nn.z());
    pnc->push_back(p);
  }
  if (pnc->size() < 20) {
    throw InvalidInput(
        "point cloud has too few points with a normal, MeshPointCloud; pass a "
        "denser cloud");
  }

  pcl::Poisson<pcl::PointNormal> poisson;
  poisson.setDepth(options.poisson_depth);
  poisson.setSamplesPerNode(static_cast<float>(options.samples_per_node));
  poisson.setInputCloud(pnc);
  poisson.setOutputPolygons(false);
  poisson.setManifold(true);
  pcl::PointCloud<pcl::PointNormal> out_points;
  std::vector<pcl::Vertices> out_polygons;
  poisson.reconstruct(out_points, out_polygons);
  if (out_points.empty() || out_polygons.empty()) {
    throw SolverError(
        "Poisson reconstruction produced no surface, MeshPointCloud; check the "
        "normals or lower poisson_depth");
  }

  Mesh mesh;
  const int nv = static_cast<int>(out_points.size());
  mesh.V.resize(nv, 3);
  for (int i = 0; i < nv; ++i) mesh.V.row(i) << out_points[i].x, out_points[i].y, out_points[i].z;
  std::vector<Eigen::Vector3i> faces;
  for (const auto& poly : out_polygons) {
    // Fan-triangulate (Poisson gives triangles when output polygons are off).
    for (size_t k = 1; k + 1 < poly.vertices.size(); ++k) {
      faces.emplace_back(poly.vertices[0], poly.vertices[k], poly.vertices[k + 1]);
    }
  }
  mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t i = 0; i < faces.size(); ++i) mesh.F.row(i) = faces[i].transpose();

  // Trim to where input points are dense, colour from the nearest input point.
  std::vector<bool> near(nv);
  std::vector<int> nearest(nv, -1);
  const double trim = options.trim_factor * median_spacing;
  {
    std::vector<int> idx(1);
    std::vector<float> d2(1);
    for (int i = 0; i < nv; ++i) {
      pcl::PointXYZ q(out_points[i].x, out_points[i].y, out_points[i].z);
      if (tree->nearestKSearch(q, 1, idx, d2) == 1) {
        nearest[i] = idx[0];
        near[i] = std::sqrt(d2[0]) <= trim;
      }
    }
  }
  if (cloud.has_colors()) {
    mesh.C.resize(nv, 3);
    for (int i = 0; i < nv; ++i) {
      mesh.C.row(i) = nearest[i] >= 0 ? cloud.C.row(nearest[i]) : cloud.C.row(0);
    }
  }
  std::vector<bool> keep(mesh.num_faces());
  long long facing = 0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    keep[f] = near[mesh.F(f, 0)] && near[mesh.F(f, 1)] && near[mesh.F(f, 2)];
    if (!keep[f] || nearest[mesh.F(f, 0)] < 0) continue;
    // Orientation vote against the input normals.
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)), b = mesh.V.row(mesh.F(f, 1)),
                          c = mesh.V.row(mesh.F(f, 2));
    const Eigen::Vector3d fn = (b - a).cross(c - a);
    Eigen::Vector3d in = normals.row(nearest[mesh.F(f, 0)]).transpose();
    if (orient) {
      const int j = nearest[mesh.F(f, 0)];
      const Eigen::Vector3d vp = viewpoints.empty()       ? guessed
                                 : viewpoints.size() == 1 ? viewpoints[0]
                                                          : viewpoints[j];
      if (in.dot(vp - cloud.V.row(j).transpose()) < 0) in = -in;
    }
    facing += fn.dot(in) >= 0 ? 1 : -1;
  }
  if (facing < 0) mesh.F.col(1).swap(mesh.F.col(2));
  Mesh trimmed = RemoveSmallComponents(SubMesh(mesh, keep), options.min_component_faces);
  if (trimmed.num_faces() == 0) {
    throw SolverError(
        "nothing of the Poisson surface lies near the points, MeshPointCloud; "
        "raise trim_factor or check the normals");
  }
  UpdateNormals(trimmed);
  return trimmed;
}

Mesh CapturePoints(const std::string& path, const PointCloudMeshOptions& options) {
  Mesh cloud = ReadMesh(path);
  cloud.F.resize(0, 3);
  cloud.FUV.resize(0, 3);
  cloud.UV.resize(0, 2);
  return MeshPointCloud(cloud, {}, options);
}

}  // namespace facerig
