#include "capture/surface_distance.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>

#include "core/errors.h"
#include "core/render.h"

namespace facerig {

MeshDistanceQuery::MeshDistanceQuery(const Mesh& mesh, double max_distance_mm)
    : mesh_(mesh), max_distance_(max_distance_mm) {
  if (mesh.num_faces() == 0) {
    throw InvalidInput("mesh has no faces, MeshDistanceQuery; pass a triangle mesh");
  }
  const auto box = BoundingBox(mesh);
  double mean_edge = 0.0;
  for (int f = 0; f < mesh.num_faces(); ++f) {
    mean_edge += (mesh.V.row(mesh.F(f, 0)) - mesh.V.row(mesh.F(f, 1))).norm();
  }
  mean_edge /= mesh.num_faces();
  cell_ = std::max(1.5 * mean_edge, 0.3);
  const Eigen::Vector3d extent = box.second - box.first;
  for (;;) {
    dims_ = ((extent / cell_).array().floor().cast<int>() + 1).matrix();
    if (static_cast<double>(dims_.x()) * dims_.y() * dims_.z() <= 4e6) break;
    cell_ *= 1.5;
  }
  origin_ = box.first;
  const long long num_cells = static_cast<long long>(dims_.x()) * dims_.y() * dims_.z();
  auto cell_range = [&](int f, Eigen::Vector3i* lo, Eigen::Vector3i* hi) {
    Eigen::Vector3d mn = mesh.V.row(mesh.F(f, 0)).transpose(), mx = mn;
    for (int k = 1; k < 3; ++k) {
      mn = mn.cwiseMin(mesh.V.row(mesh.F(f, k)).transpose());
      mx = mx.cwiseMax(mesh.V.row(mesh.F(f, k)).transpose());
    }
    *lo = ((mn - origin_) / cell_).array().floor().cast<int>().max(0).min(dims_.array() - 1);
    *hi = ((mx - origin_) / cell_).array().floor().cast<int>().max(0).min(dims_.array() - 1);
  };
  cell_start_.assign(num_cells + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<int> fill;
    if (pass == 1) {
      for (long long i = 0; i < num_cells; ++i) cell_start_[i + 1] += cell_start_[i];
      cell_faces_.resize(cell_start_[num_cells]);
      fill.assign(cell_start_.begin(), cell_start_.end() - 1);
    }
    for (int f = 0; f < mesh.num_faces(); ++f) {
      Eigen::Vector3i lo, hi;
      cell_range(f, &lo, &hi);
      for (int z = lo.z(); z <= hi.z(); ++z)
        for (int y = lo.y(); y <= hi.y(); ++y)
          for (int x = lo.x(); x <= hi.x(); ++x) {
            const long long c = (static_cast<long long>(z) * dims_.y() + y) * dims_.x() + x;
            if (pass == 0) {
              ++cell_start_[c + 1];
            } else {
              cell_faces_[fill[c]++] = f;
            }
          }
    }
  }
}

double MeshDistanceQuery::Distance(const Eigen::Vector3d& p, int* face,
                                   Eigen::Vector3d* closest) const {
  // Distance from p to the grid's box; rings of cells around p's (clamped) cell are searched
  // until the best distance is certainly found.
  const Eigen::Vector3d rel = (p - origin_) / cell_;
  Eigen::Vector3i c0 = rel.array().floor().cast<int>().max(0).min(dims_.array() - 1);
  double best2 = max_distance_ * max_distance_;
  int best_face = -1;
  Eigen::Vector3d best_point = p;
  const Eigen::Vector3d box_hi = origin_ + dims_.cast<double>() * cell_;
  const double outside = (origin_ - p).cwiseMax(p - box_hi).cwiseMax(0.0).norm();
  if (outside > max_distance_) {
    if (face) *face = -1;
    return max_distance_;
  }
  const int max_ring = static_cast<int>(std::ceil((max_distance_ + outside) / cell_)) + 1;
  for (int r = 0; r <= max_ring; ++r) {
    // Every face not yet visited lies at least (r - 1) cells + p's offset away.
    const double reach = std::max(0.0, (r - 1) * cell_);
    if (best_face >= 0 && reach * reach > best2) break;
    for (int z = c0.z() - r; z <= c0.z() + r; ++z) {
      if (z < 0 || z >= dims_.z()) continue;
      for (int y = c0.y() - r; y <= c0.y() + r; ++y) {
        if (y < 0 || y >= dims_.y()) continue;
        for (int x = c0.x() - r; x <= c0.x() + r; ++x) {
          if (x < 0 || x >= dims_.x()) continue;
          if (std::max({std::abs(x - c0.x()), std::abs(y - c0.y()), std::abs(z - c0.z())}) != r)
            continue;
          const long long c = (static_cast<long long>(z) * dims_.y() + y) * dims_.x() + x;
          for (int i = cell_start_[c]; i < cell_start_[c + 1]; ++i) {
            const int f = cell_faces_[i];
            const Eigen::Vector3d q = ClosestPointOnTriangle(
                p, mesh_.V.row(mesh_.F(f, 0)).transpose(), mesh_.V.row(mesh_.F(f, 1)).transpose(),
                mesh_.V.row(mesh_.F(f, 2)).transpose());
            const double d2 = (q - p).squaredNorm();
            if (d2 < best2) {
              best2 = d2;
              best_face = f;
              best_point = q;
            }
          }
        }
      }
    }
  }
  if (face) *face = best_face;
  if (closest) *closest = best_point;
  return best_face >= 0 ? std::sqrt(best2) : max_distance_;
}

bool MeshDistanceQuery::AnyWithin(const Eigen::Vector3d& p, double radius) const {
  const Eigen::Vector3i lo = ((p.array() - radius - origin_.array()) / cell_)
                                 .floor()
                                 .cast<int>()
                                 .max(0)
                                 .min(dims_.array() - 1);
  const Eigen::Vector3i hi = ((p.array() + radius - origin_.array()) / cell_)
                                 .floor()
                                 .cast<int>()
                                 .max(0)
                                 .min(dims_.array() - 1);
  const double r2 = radius * radius;
  for (int z = lo.z(); z <= hi.z(); ++z)
    for (int y = lo.y(); y <= hi.y(); ++y)
      for (int x = lo.x(); x <= hi.x(); ++x) {
        const long long c = (static_cast<long long>(z) * dims_.y() + y) * dims_.x() + x;
        for (int i = cell_start_[c]; i < cell_start_[c + 1]; ++i) {
          const int f = cell_faces_[i];
          const Eigen::Vector3d q = ClosestPointOnTriangle(
              p, mesh_.V.row(mesh_.F(f, 0)).transpose(), mesh_.V.row(mesh_.F(f, 1)).transpose(),
              mesh_.V.row(mesh_.F(f, 2)).transpose());
          if ((q - p).squaredNorm() <= r2) return true;
        }
      }
  return false;
}

bool SurfaceDistanceOptions::Check() const {
  return coverage_threshold_mm > 0 && max_distance_mm > coverage_threshold_mm &&
         sample_spacing_mm > 0 && std::isfinite(max_distance_mm);
}

SurfaceDistanceReport MeasureSurfaceDistance(const Mesh& reconstruction, const Mesh& truth,
                                             const std::vector<bool>& truth_region,
                                             const SurfaceDistanceOptions& options) {
  if (!options.Check()) {
    throw InvalidInput(
        "surface distance options are out of range, MeasureSurfaceDistance; use "
        "0 < coverage_threshold_mm < max_distance_mm, sample_spacing_mm > 0");
  }
  if (reconstruction.num_faces() == 0 || truth.num_faces() == 0) {
    throw InvalidInput(
        "reconstruction or ground truth has no faces, MeasureSurfaceDistance; "
        "pass two triangle meshes");
  }
  if (!truth_region.empty() && static_cast<int>(truth_region.size()) != truth.num_faces()) {
    throw InvalidInput("truth region has " + std::to_string(truth_region.size()) + " flags for " +
                       std::to_string(truth.num_faces()) +
                       " faces, MeasureSurfaceDistance; pass one flag per face or none");
  }
  auto in_region = [&](int f) { return truth_region.empty() || truth_region[f]; };
  SurfaceDistanceReport report;

  // Accuracy: reconstruction vertices -> truth.
  const MeshDistanceQuery to_truth(truth, options.max_distance_mm);
  const int nv = reconstruction.num_vertices();
  std::vector<double> dist(nv, -1.0);
  cv::parallel_for_(cv::Range(0, nv), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      int f = -1;
      const double d = to_truth.Distance(reconstruction.V.row(i).transpose(), &f);
      if (f < 0 || in_region(f)) dist[i] = d;
    }
  });
  std::vector<double> kept;
  kept.reserve(nv);
  for (double d : dist)
    if (d >= 0) kept.push_back(d);
  report.num_points = static_cast<int>(kept.size());
  if (!kept.empty()) {
    auto quantile = [&](double q) {
      const size_t k = std::min(kept.size() - 1, static_cast<size_t>(q * (kept.size() - 1) + 0.5));
      std::nth_element(kept.begin(), kept.begin() + k, kept.end());
      return kept[k];
    };
    report.median_mm = quantile(0.5);
    report.p95_mm = quantile(0.95);
    double sum = 0, mx = 0;
    for (double d : kept) {
      sum += d;
      mx = std::max(mx, d);
    }
    report.mean_mm = sum / kept.size();
    report.max_mm = mx;
  }

  // Coverage: area samples of the truth region -> reconstruction.
  const MeshDistanceQuery to_recon(reconstruction, options.coverage_threshold_mm);
  std::vector<int> region_faces;
  for (int f = 0; f < truth.num_faces(); ++f)
    if (in_region(f)) region_faces.push_back(f);
  std::vector<double> covered(region_faces.size(), 0.0), area(region_faces.size(), 0.0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(region_faces.size())), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i) {
      const int f = region_faces[i];
      const Eigen::Vector3d a = truth.V.row(truth.F(f, 0)), b = truth.V.row(truth.F(f, 1)),
                            c = truth.V.row(truth.F(f, 2));
      const double A = 0.5 * (b - a).cross(c - a).norm();
      area[i] = A;
      if (!(A > 0)) continue;
      const int k = std::max(
          1, std::min(20,
                      static_cast<int>(std::ceil(std::sqrt(2.0 * A) / options.sample_spacing_mm))));
      // Centroids of the k^2 sub-triangles of a regular subdivision, equal area each.
      int hits = 0, total = 0;
      for (int u = 0; u < k; ++u) {
        for (int v = 0; u + v < k; ++v) {
          for (int up = 0; up < 2; ++up) {
            double s, t;
            if (up == 0) {
              s = (u + 1.0 / 3.0) / k;
              t = (v + 1.0 / 3.0) / k;
            } else {
              if (u + v + 1 >= k) continue;
              s = (u + 2.0 / 3.0) / k;
              t = (v + 2.0 / 3.0) / k;
            }
            const Eigen::Vector3d p = a + s * (b - a) + t * (c - a);
            ++total;
            if (to_recon.AnyWithin(p, options.coverage_threshold_mm)) ++hits;
          }
        }
      }
      covered[i] = A * hits / std::max(1, total);
    }
  });
  double total_area = 0, covered_area = 0;
  for (size_t i = 0; i < area.size(); ++i) {
    total_area += area[i];
    covered_area += covered[i];
  }
  report.region_area_mm2 = total_area;
  report.coverage = total_area > 0 ? covered_area / total_area : 0.0;
  return report;
}

std::vector<bool> FacesVisibleFrom(const Mesh& mesh, const std::vector<PinholeCamera>& cameras,
                                   int min_views, int min_pixels, double max_view_angle_deg) {
  std::vector<int> views(mesh.num_faces(), 0);
  const RowMatrixX3d fn = ComputeFaceNormals(mesh);
  const double min_cos = std::cos(max_view_angle_deg * M_PI / 180.0);
  RenderOptions ro;
  ro.compute_color = false;
  for (const PinholeCamera& cam : cameras) {
    const RenderResult r = Render(mesh, cam, ro);
    std::vector<int> pixels(mesh.num_faces(), 0);
    for (int y = 0; y < r.triangle_id.rows; ++y) {
      const int* row = r.triangle_id.ptr<int>(y);
      for (int x = 0; x < r.triangle_id.cols; ++x)
        if (row[x] >= 0) ++pixels[row[x]];
    }
    const Eigen::Vector3d eye = cam.center();
    for (int f = 0; f < mesh.num_faces(); ++f) {
      if (pixels[f] < min_pixels) continue;
      const Eigen::Vector3d to_eye = (eye - mesh.V.row(mesh.F(f, 0)).transpose()).normalized();
      if (max_view_angle_deg < 90.0 && std::abs(fn.row(f).dot(to_eye)) < min_cos) continue;
      ++views[f];
    }
  }
  std::vector<bool> visible(mesh.num_faces());
  for (int f = 0; f < mesh.num_faces(); ++f) visible[f] = views[f] >= min_views;
  return visible;
}

}  // namespace facerig
