#include "rig/segment_by_planes.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <set>

namespace facerig {

bool ApexFromPlanes(const std::array<Eigen::Vector3d, 3>& p,
                    const std::array<Eigen::Vector3d, 3>& n, Eigen::Vector3d* apex) {
  // Eq. (1): p_a = [(A.n0)(n1 x n2) + (B.n1)(n2 x n0) + (C.n2)(n0 x n1)] / det[n0 n1 n2].
  const double det = n[0].dot(n[1].cross(n[2]));
  if (!(std::abs(det) >= 1e-9)) return false;
  *apex = (p[0].dot(n[0]) * n[1].cross(n[2]) + p[1].dot(n[1]) * n[2].cross(n[0]) +
           p[2].dot(n[2]) * n[0].cross(n[1])) /
          det;
  return apex->allFinite();
}

std::vector<SegmentPlanes> ComputeSegmentPlanes(const RowMatrixX3d& corners,
                                                const RowMatrixX3i& triangles,
                                                const RowMatrixX3i& neighbors) {
  const int ns = static_cast<int>(triangles.rows());
  std::vector<SegmentPlanes> out(ns);
  for (int s = 0; s < ns; ++s) {
    const Eigen::Vector3d a = corners.row(triangles(s, 0)).transpose();
    const Eigen::Vector3d b = corners.row(triangles(s, 1)).transpose();
    const Eigen::Vector3d c = corners.row(triangles(s, 2)).transpose();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    const double scale =
        std::max({(b - a).squaredNorm(), (c - a).squaredNorm(), (c - b).squaredNorm()});
    if (!(n.norm() > 1e-9 * scale) || scale <= 0.0) {
      out[s].degenerate = true;
      continue;
    }
    out[s].normal = n.normalized();
  }
  for (int s = 0; s < ns; ++s) {
    SegmentPlanes& sp = out[s];
    if (sp.degenerate) continue;
    std::array<Eigen::Vector3d, 3> p;
    for (int k = 0; k < 3; ++k) p[k] = corners.row(triangles(s, k)).transpose();
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d e = (p[(k + 1) % 3] - p[k]).normalized();
      Eigen::Vector3d nm = sp.normal;
      const int t = neighbors.rows() ? neighbors(s, k) : -1;
      if (t >= 0 && !out[t].degenerate) {
        // Slerp at t = 1/2 of two unit vectors is their normalised sum (unless opposite).
        const Eigen::Vector3d sum = sp.normal + out[t].normal;
        if (sum.norm() > 1e-6) nm = sum.normalized();
      }
      Eigen::Vector3d m = nm.cross(e);
      if (m.norm() < 1e-9) m = sp.normal.cross(e);
      m.normalize();
      const Eigen::Vector3d third = p[(k + 2) % 3];
      if (m.dot(third - p[k]) < 0.0) m = -m;
      sp.side_normal[k] = m;
    }
    Eigen::Vector3d apex;
    sp.apex_at_infinity = !ApexFromPlanes(p, sp.side_normal, &apex);
    if (!sp.apex_at_infinity) {
      // A far apex is numerically an orthogonal projection; treat it as such.
      const double size = std::sqrt(std::max(
          {(p[1] - p[0]).squaredNorm(), (p[2] - p[0]).squaredNorm(), (p[2] - p[1]).squaredNorm()}));
      if ((apex - p[0]).norm() > 1e6 * size) {
        sp.apex_at_infinity = true;
      } else {
        sp.apex = apex;
      }
    }
  }
  return out;
}

Eigen::Vector3d ProjectToBase(const SegmentPlanes& sp, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& v) {
  const Eigen::Vector3d& n = sp.normal;
  const Eigen::Vector3d ortho = v - (v - a).dot(n) * n;
  if (sp.degenerate || sp.apex_at_infinity) return ortho;
  // Eq. (2): v' = (v - p_a) ((A - p_a).n) / ((v - p_a).n) + p_a.
  const double num = (a - sp.apex).dot(n);
  const double den = (v - sp.apex).dot(n);
  const double scale = std::max((a - sp.apex).norm(), (v - sp.apex).norm());
  if (std::abs(den) < 1e-9 * scale || num / den <= 0.0) return ortho;
  return (v - sp.apex) * (num / den) + sp.apex;
}

Eigen::Vector3d Barycentrics(const SegmentPlanes& sp, const Eigen::Vector3d& A,
                             const Eigen::Vector3d& B, const Eigen::Vector3d& C,
                             const Eigen::Vector3d& point) {
  if (sp.degenerate) {
    const double d[3] = {(point - A).squaredNorm(), (point - B).squaredNorm(),
                         (point - C).squaredNorm()};
    const int k = static_cast<int>(std::min_element(d, d + 3) - d);
    return Eigen::Vector3d::Unit(k);
  }
  // In-plane frame: x along AB, y = n x x (eq. 3 is written in such 2-D coordinates).
  const Eigen::Vector3d ex = (B - A).normalized();
  const Eigen::Vector3d ey = sp.normal.cross(ex);
  auto xy = [&](const Eigen::Vector3d& q) {
    return Eigen::Vector2d((q - A).dot(ex), (q - A).dot(ey));
  };
  const Eigen::Vector2d pa = xy(A), pb = xy(B), pc = xy(C), pv = xy(point);
  const double den = (pb.y() - pc.y()) * (pa.x() - pc.x()) + (pc.x() - pb.x()) * (pa.y() - pc.y());
  const double a =
      ((pb.y() - pc.y()) * (pv.x() - pc.x()) + (pc.x() - pb.x()) * (pv.y() - pc.y())) / den;
  const double b =
      ((pc.y() - pa.y()) * (pv.x() - pc.x()) + (pa.x() - pc.x()) * (pv.y() - pc.y())) / den;
  return Eigen::Vector3d(a, b, 1.0 - a - b);
}

double PyramidMargin(const SegmentPlanes& sp, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                     const Eigen::Vector3d& c, const Eigen::Vector3d& v) {
  if (sp.degenerate) return -std::numeric_limits<double>::infinity();
  const Eigen::Vector3d p[3] = {a, b, c};
  double m = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) m = std::min(m, sp.side_normal[k].dot(v - p[k]));
  return m;
}

PlaneSegmentation SegmentByPlanes(const Mesh& mesh, const RowMatrixX3d& corners,
                                  const RowMatrixX3i& triangles,
                                  const std::vector<SegmentPlanes>& planes,
                                  const std::vector<int>& vertex_cell,
                                  const std::vector<bool>& region) {
  const int nv = mesh.num_vertices();
  const int nf = static_cast<int>(corners.rows());
  PlaneSegmentation out;
  out.vertex_segment.assign(nv, -1);
  out.containing.assign(nv, 0);
  out.best_margin.assign(nv, -std::numeric_limits<double>::infinity());
  out.best_segment.assign(nv, -1);
  out.local_segment.assign(nv, -1);
  // Feature -> incident segments, and feature -> neighbouring features.
  std::vector<std::vector<int>> incident(nf);
  std::vector<std::set<int>> adjacent(nf);
  for (int s = 0; s < triangles.rows(); ++s) {
    for (int k = 0; k < 3; ++k) {
      incident[triangles(s, k)].push_back(s);
      adjacent[triangles(s, k)].insert(triangles(s, (k + 1) % 3));
      adjacent[triangles(s, k)].insert(triangles(s, (k + 2) % 3));
    }
  }
  std::vector<std::vector<int>> candidates(nf);
  for (int f = 0; f < nf; ++f) {
    std::set<int> c(incident[f].begin(), incident[f].end());
    for (int g : adjacent[f]) c.insert(incident[g].begin(), incident[g].end());
    candidates[f].assign(c.begin(), c.end());
  }
  for (int v = 0; v < nv; ++v) {
    if ((!region.empty() && !region[v]) || vertex_cell[v] < 0) continue;
    const Eigen::Vector3d p = mesh.V.row(v).transpose();
    for (int s : candidates[vertex_cell[v]]) {
      const double m = PyramidMargin(planes[s], corners.row(triangles(s, 0)).transpose(),
                                     corners.row(triangles(s, 1)).transpose(),
                                     corners.row(triangles(s, 2)).transpose(), p);
      if (m >= 0.0) ++out.containing[v];
      if (m > out.best_margin[v]) {
        out.best_margin[v] = m;
        out.best_segment[v] = s;
      }
    }
    if (out.best_margin[v] >= 0.0) out.vertex_segment[v] = out.best_segment[v];
    double local = -std::numeric_limits<double>::infinity();
    for (int s : incident[vertex_cell[v]]) {
      const double m = PyramidMargin(planes[s], corners.row(triangles(s, 0)).transpose(),
                                     corners.row(triangles(s, 1)).transpose(),
                                     corners.row(triangles(s, 2)).transpose(), p);
      if (m > local) {
        local = m;
        out.local_segment[v] = s;
      }
    }
  }
  return out;
}

}  // namespace facerig
