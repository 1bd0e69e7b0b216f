#include "landmarks/curvature.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <thread>

#include "core/errors.h"

namespace facerig {

bool CurvatureOptions::Check() const {
  return radius_mm > 0.0 && radius_mm <= 100.0 && std::isfinite(radius_mm) &&
         mm_per_unit > 0.0 && std::isfinite(mm_per_unit) && min_neighbors >= 6;
}

Curvature ComputeCurvature(const Mesh& mesh, const CurvatureOptions& options,
                           const std::vector<int>* subset) {
  if (!options.Check()) {
    throw InvalidInput(
        "invalid curvature options, ComputeCurvature; radius_mm must be in (0, 100], "
        "mm_per_unit > 0, min_neighbors >= 6");
  }
  if (mesh.num_faces() == 0) {
    throw InvalidInput("mesh has no faces, ComputeCurvature; pass a triangle mesh");
  }
  const int nv = mesh.num_vertices();
  const RowMatrixX3d normals = mesh.has_normals() ? mesh.N : ComputeVertexNormals(mesh);
  const double r = options.radius_mm / options.mm_per_unit;  // in mesh units
  const double s = options.mm_per_unit;                      // mesh units -> mm
  PointGrid grid(mesh.V, r);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  Curvature c;
  c.k1 = Eigen::VectorXd::Constant(nv, nan);
  c.k2 = c.k1;
  c.shape_index = c.k1;
  c.curvedness = c.k1;
  c.mean = c.k1;
  std::vector<int> all;
  if (!subset) {
    all.resize(nv);
    std::iota(all.begin(), all.end(), 0);
  }
  const std::vector<int>& todo = subset ? *subset : all;
  for (int v : todo) {
    if (v < 0 || v >= nv) {
      throw InvalidInput("curvature subset vertex " + std::to_string(v) +
                         " out of range, ComputeCurvature; pass vertex indices of the mesh");
    }
  }
  auto work = [&](size_t begin, size_t end) {
    std::vector<int> nb;
    for (size_t t = begin; t < end; ++t) {
      const int v = todo[t];
      const Eigen::Vector3d p = mesh.V.row(v).transpose();
      const Eigen::Vector3d n = normals.row(v).transpose();
      if (n.squaredNorm() < 0.5) continue;
      grid.Radius(p, r, &nb);
      if (static_cast<int>(nb.size()) < options.min_neighbors) continue;
      // Local frame (e1, e2, n).
      Eigen::Vector3d e1 = std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX().cross(n)
                                                 : Eigen::Vector3d::UnitY().cross(n);
      e1.normalize();
      const Eigen::Vector3d e2 = n.cross(e1);
      Eigen::Matrix<double, 6, 6> AtA = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> Atb = Eigen::Matrix<double, 6, 1>::Zero();
      int used = 0;
      for (int q : nb) {
        if (normals.row(q).dot(n) < 0.26) continue;
        const Eigen::Vector3d d = (mesh.V.row(q).transpose() - p) * s;  // mm
        const double u = d.dot(e1), w2 = d.dot(e2), h = d.dot(n);
        const double rr = (u * u + w2 * w2) / (options.radius_mm * options.radius_mm);
        const double wt = std::max(0.05, 1.0 - rr);
        Eigen::Matrix<double, 6, 1> a;
        a << u * u, u * w2, w2 * w2, u, w2, 1.0;
        AtA += wt * a * a.transpose();
        Atb += wt * a * h;
        ++used;
      }
      if (used < options.min_neighbors) continue;
      AtA.diagonal().array() += 1e-9;
      const Eigen::Matrix<double, 6, 1> x = AtA.ldlt().solve(Atb);
      if (!x.allFinite()) continue;
      const double qa = x[0], qb = x[1], qc = x[2], qd = x[3], qe = x[4];
      const double g = std::sqrt(1.0 + qd * qd + qe * qe);
      Eigen::Matrix2d I, II;
      I << 1.0 + qd * qd, qd * qe, qd * qe, 1.0 + qe * qe;
      II << 2.0 * qa / g, qb / g, qb / g, 2.0 * qc / g;
      const Eigen::Matrix2d S = I.inverse() * II;
      // Eigenvalues of the (generally non-symmetric) 2x2 shape operator.
      const double tr = S.trace(), det = S.determinant();
      const double disc = std::sqrt(std::max(0.0, tr * tr / 4.0 - det));
      // Height h grows along the normal; a cap bends away from it (negative second form),
      // so curvature = -eigenvalue gives caps positive curvature.
      const double ka = -(tr / 2.0 - disc), kb = -(tr / 2.0 + disc);
      const double k1 = std::max(ka, kb), k2 = std::min(ka, kb);
      c.k1[v] = k1;
      c.k2[v] = k2;
      c.mean[v] = 0.5 * (k1 + k2);
      c.curvedness[v] = std::sqrt(0.5 * (k1 * k1 + k2 * k2));
      c.shape_index[v] = (k1 - k2) < 1e-12 ? (k1 + k2 > 0 ? 1.0 : (k1 + k2 < 0 ? -1.0 : 0.0))
                                           : (2.0 / M_PI) * std::atan((k1 + k2) / (k1 - k2));
    }
  };
  const size_t total = todo.size();
  const int nthreads =
      std::max(1, std::min<int>(4, static_cast<int>(std::thread::hardware_concurrency())));
  if (total < 2000 || nthreads == 1) {
    work(0, total);
  } else {
    std::vector<std::thread> threads;
    for (int t = 0; t < nthreads; ++t) {
      threads.emplace_back(work, total * t / nthreads, total * (t + 1) / nthreads);
    }
    for (auto& th : threads) th.join();
  }
  return c;
}

}  // namespace facerig
