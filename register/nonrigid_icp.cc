#include "register/nonrigid_icp.h"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>

#include "core/errors.h"
#include "core/parallel_for.h"
#include "register/surface_locator.h"

namespace facerig {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Tiny pull towards the start, so a component without correspondences stays put.
constexpr double kAnchorWeight = 1e-6;

// Border of a mesh: per face, a bit per edge (k, k+1) that only this face uses, and per
// vertex whether it lies on such an edge.
struct Border {
  std::vector<unsigned char> face_edges;
  std::vector<bool> vertex;
};

Border FindBorder(const Mesh& m) {
  std::map<std::pair<int, int>, int> count;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  Border out;
  out.face_edges.assign(m.num_faces(), 0);
  out.vertex.assign(m.num_vertices(), false);
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      if (count[{std::min(a, b), std::max(a, b)}] != 1) continue;
      out.face_edges[f] |= 1u << k;
      out.vertex[a] = out.vertex[b] = true;
    }
  return out;
}

// Whether point q on face f lies on the mesh border (within tol).
bool OnBorder(const Mesh& m, const Border& border, int f, const Eigen::Vector3d& q, double tol) {
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d a = m.V.row(m.F(f, k)), b = m.V.row(m.F(f, (k + 1) % 3));
    if (border.vertex[m.F(f, k)] && (q - a).norm() <= tol) return true;
    if (!(border.face_edges[f] & (1u << k))) continue;
    const Eigen::Vector3d ab = b - a;
    const double t = std::clamp((q - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    if ((a + t * ab - q).norm() <= tol) return true;
  }
  return false;
}

Eigen::Vector3d Barycentric(const Mesh& m, int f, const Eigen::Vector3d& q) {
  const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
  const Eigen::Vector3d v0 = b - a, v1 = c - a, v2 = q - a;
  const double d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1);
  const double d20 = v2.dot(v0), d21 = v2.dot(v1), den = d00 * d11 - d01 * d01;
  if (!(std::abs(den) > 0)) return Eigen::Vector3d(1.0 / 3, 1.0 / 3, 1.0 / 3);
  const double v = (d11 * d20 - d01 * d21) / den, w = (d00 * d21 - d01 * d20) / den;
  const Eigen::Vector3d l = Eigen::Vector3d(1 - v - w, v, w).cwiseMax(0.0);
  return l / std::max(1e-300, l.sum());
}

double MeanEdge(const Mesh& m) {
  double s = 0;
  for (int f = 0; f < m.num_faces(); ++f) s += (m.V.row(m.F(f, 0)) - m.V.row(m.F(f, 1))).norm();
  return m.num_faces() ? s / m.num_faces() : 1.0;
}

// One closest-point pair of the forward (source vertex -> target) term.
struct Forward {
  int face = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance = kInf;
  bool valid = false;
  RegisterReject reject = RegisterReject::kDistance;
};

// Closest target points of the source vertices X, with the rejection tests.
std::vector<Forward> ForwardPairs(const RowMatrixX3d& X, const RowMatrixX3d& source_normals,
                                  const std::vector<bool>& source_border,
                                  const Mesh& target, const SurfaceLocator& locator,
                                  const RowMatrixX3d& target_fn, const Border& target_border,
                                  double border_tol, const RegisterOptions& o,
                                  const std::vector<Forward>& previous) {
  const double cos_limit = std::cos(o.max_normal_angle_deg * M_PI / 180.0);
  const double sign = o.target_winding_reversed ? -1.0 : 1.0;
  std::vector<Forward> out(X.rows());
  ParallelFor(static_cast<int>(X.rows()), [&](int b, int e) {
    for (int i = b; i < e; ++i) {
      const int hint = previous.empty() ? -1 : previous[i].face;
      const SurfaceLocator::Hit hit = locator.Closest(X.row(i).transpose(), o.max_distance, hint);
      Forward& p = out[i];
      if (hit.face < 0) continue;
      p.face = hit.face;
      p.point = hit.point;
      p.distance = hit.distance;
      const Eigen::Vector3d n = source_normals.row(i);
      const bool normal_ok =
          n.squaredNorm() == 0 || sign * target_fn.row(hit.face).dot(n) >= cos_limit;
      const bool border_ok =
          !o.reject_border || (o.match_borders && source_border[i]) ||
          !OnBorder(target, target_border, hit.face, hit.point, border_tol);
      p.valid = normal_ok && border_ok;
      p.reject = !normal_ok   ? RegisterReject::kNormal
                 : !border_ok ? RegisterReject::kBorder
                              : RegisterReject::kNone;
    }
  });
  return out;
}

// One pair of the backward (target vertex -> closest source point) term.
struct Backward {
  int face = -1;  ///< -1 when rejected
  int hint = -1;  ///< the closest face, accepted or not
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
};

std::vector<Backward> BackwardPairs(const Mesh& deformed, const Border& source_border,
                                    const Mesh& target, const std::vector<bool>& target_border,
                                    const RowMatrixX3d& target_vn,
                                    double border_tol, const RegisterOptions& o,
                                    const std::vector<Backward>& previous) {
  const SurfaceLocator locator(deformed);
  const RowMatrixX3d fn = ComputeFaceNormals(deformed);
  const double cos_limit = std::cos(o.max_normal_angle_deg * M_PI / 180.0);
  const double sign = o.target_winding_reversed ? -1.0 : 1.0;
  std::vector<Backward> out(target.num_vertices());
  ParallelFor(target.num_vertices(), [&](int b, int e) {
    for (int t = b; t < e; ++t) {
      const int hint = previous.empty() ? -1 : previous[t].hint;
      const SurfaceLocator::Hit hit =
          locator.Closest(target.V.row(t).transpose(), o.max_distance, hint);
      out[t].hint = hit.face;
      if (hit.face < 0) continue;
      const Eigen::Vector3d n = target_vn.row(t);
      if (n.squaredNorm() > 0 && sign * fn.row(hit.face).dot(n) < cos_limit) continue;
      if (o.reject_border && !(o.match_borders && target_border[t]) &&
          OnBorder(deformed, source_border, hit.face, hit.point, border_tol))
        continue;
      out[t].face = hit.face;
      out[t].bary = Barycentric(deformed, hit.face, hit.point);
    }
  });
  return out;
}

// Graph Laplacian (uniform weights) of the source's edges.
Eigen::SparseMatrix<double> EdgeLaplacian(const Mesh& m) {
  std::vector<Eigen::Triplet<double>> t;
  std::map<std::pair<int, int>, bool> seen;
  for (int f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = m.F(f, k), b = m.F(f, (k + 1) % 3);
      if (!seen.emplace(std::make_pair(std::min(a, b), std::max(a, b)), true).second) continue;
      t.emplace_back(a, a, 1.0);
      t.emplace_back(b, b, 1.0);
      t.emplace_back(a, b, -1.0);
      t.emplace_back(b, a, -1.0);
    }
  for (int v = 0; v < m.num_vertices(); ++v) t.emplace_back(v, v, 0.0);
  Eigen::SparseMatrix<double> L(m.num_vertices(), m.num_vertices());
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

}  // namespace

bool RegisterOptions::Check() const {
  auto finite_pos = [](double x) { return std::isfinite(x) && x > 0; };
  return finite_pos(stiffness_start) && finite_pos(stiffness_end) &&
         stiffness_end <= stiffness_start && stiffness_steps >= 1 && stiffness_steps <= 100 &&
         iterations_per_step >= 1 && iterations_per_step <= 100 &&
         std::isfinite(landmark_weight) && landmark_weight >= 0 && tangential_weight >= 0 &&

         tangential_weight <= 1 &&
         std::isfinite(symmetric_weight) && symmetric_weight >= 0 && finite_pos(max_distance) &&
         max_normal_angle_deg > 0 && max_normal_angle_deg <= 180;
}

Registration RegisterNonRigid(const Mesh& source, const Mesh& target,
                              const std::vector<RegisterLandmark>& landmarks,
                              const std::vector<double>& vertex_weights,
                              const RegisterOptions& o) {
  if (!o.Check())
    throw InvalidInput(
        "registration options out of range, RegisterNonRigid; check 0 < stiffness_end <= "
        "stiffness_start, steps and iterations 1..100, weights >= 0, max_distance > 0, "
        "0 < max_normal_angle_deg <= 180");
  ValidateMesh(source, "registration source");
  ValidateMesh(target, "registration target");
  if (source.num_faces() == 0 || target.num_faces() == 0)
    throw InvalidInput("registration needs triangle meshes on both sides, RegisterNonRigid");
  const int n = source.num_vertices();
  for (const RegisterLandmark& l : landmarks)
    if (l.source_vertex < 0 || l.source_vertex >= n || !l.target.allFinite())
      throw InvalidInput("registration landmark out of range, RegisterNonRigid");
  if (!vertex_weights.empty() && static_cast<int>(vertex_weights.size()) != n)
    throw InvalidInput("registration vertex weights: one per source vertex, RegisterNonRigid");
  for (double w : vertex_weights)
    if (!(w >= 0) || !std::isfinite(w))
      throw InvalidInput("registration vertex weights must be finite and >= 0, RegisterNonRigid");

  const SurfaceLocator target_locator(target);
  const RowMatrixX3d target_fn = ComputeFaceNormals(target);
  const RowMatrixX3d target_vn = ComputeVertexNormals(target);
  const Border target_border = FindBorder(target), source_border = FindBorder(source);
  const double tol_t = 1e-3 * MeanEdge(target), tol_s = 1e-3 * MeanEdge(source);
  const Eigen::SparseMatrix<double> L = EdgeLaplacian(source);
  const Eigen::MatrixXd X0 = source.V;
  const Eigen::MatrixXd LX0 = L * X0;

  Mesh deformed = source;
  Registration r;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  bool analysed = false;
  std::vector<Forward> fw;
  std::vector<Backward> bw;
  const int steps = o.stiffness_steps;
  for (int s = 0; s < steps; ++s) {
    const double alpha =
        steps == 1 ? o.stiffness_end
                   : o.stiffness_start *
                         std::pow(o.stiffness_end / o.stiffness_start, s / double(steps - 1));
    for (int it = 0; it < o.iterations_per_step; ++it) {
      const RowMatrixX3d sn = ComputeVertexNormals(deformed);
      fw = ForwardPairs(deformed.V, sn, source_border.vertex, target, target_locator, target_fn, target_border, tol_t,
                        o, fw);
      if (o.symmetric_weight > 0)
        bw = BackwardPairs(deformed, source_border, target, target_border.vertex, target_vn, tol_s,
                           o, bw);
      Eigen::SparseMatrix<double> A = alpha * L;
      Eigen::MatrixXd b = alpha * LX0;
      std::vector<Eigen::Triplet<double>> t;
      t.reserve(n + landmarks.size() + 9 * bw.size());
      for (int i = 0; i < n; ++i) {
        const double w = fw[i].valid ? (vertex_weights.empty() ? 1.0 : vertex_weights[i]) : 0.0;
        t.emplace_back(i, i, w + kAnchorWeight);
        Eigen::Vector3d goal = fw[i].point;
        if (w > 0) {
          // Point-to-plane with a share of point-to-point: the pull along the surface is cut.
          const Eigen::Vector3d x = deformed.V.row(i).transpose(), d = goal - x;
          const Eigen::Vector3d nt = target_fn.row(fw[i].face).transpose();
          goal = x + nt * nt.dot(d) + o.tangential_weight * (d - nt * nt.dot(d));
        }
        b.row(i) += w * goal.transpose() + kAnchorWeight * X0.row(i);
      }
      for (const RegisterLandmark& l : landmarks) {
        t.emplace_back(l.source_vertex, l.source_vertex, o.landmark_weight);
        b.row(l.source_vertex) += o.landmark_weight * l.target.transpose();
      }
      for (size_t tv = 0; tv < bw.size(); ++tv) {
        if (bw[tv].face < 0) continue;
        for (int a = 0; a < 3; ++a) {
          const int va = source.F(bw[tv].face, a);
          b.row(va) += o.symmetric_weight * bw[tv].bary[a] * target.V.row(tv);
          for (int c = 0; c < 3; ++c)
            t.emplace_back(va, source.F(bw[tv].face, c),
                           o.symmetric_weight * bw[tv].bary[a] * bw[tv].bary[c]);
        }
      }
      Eigen::SparseMatrix<double> D(n, n);
      D.setFromTriplets(t.begin(), t.end());
      A += D;
      if (!analysed) solver.analyzePattern(A), analysed = true;
      solver.factorize(A);
      if (solver.info() != Eigen::Success)
        throw SolverError("registration system could not be factorised, RegisterNonRigid");
      const Eigen::MatrixXd X = solver.solve(b);
      if (!X.allFinite()) throw SolverError("registration solution not finite, RegisterNonRigid");
      deformed.V = X;
      ++r.solves;
    }
  }
  // Final correspondences: residuals and validity of the registered surface.
  const RowMatrixX3d sn = ComputeVertexNormals(deformed);
  fw = ForwardPairs(deformed.V, sn, source_border.vertex, target, target_locator, target_fn, target_border, tol_t, o,
                    fw);
  r.V = deformed.V;
  r.residual.resize(n);
  r.valid.resize(n);
  r.reject.resize(n);
  r.target_face.resize(n);
  r.target_point = RowMatrixX3d::Zero(n, 3);
  for (int i = 0; i < n; ++i) {
    r.residual[i] = fw[i].distance;
    r.valid[i] = fw[i].valid;
    r.reject[i] = fw[i].reject;
    r.target_face[i] = fw[i].face;
    if (fw[i].face >= 0) r.target_point.row(i) = fw[i].point.transpose();
  }
  double ss = 0;
  for (const RegisterLandmark& l : landmarks)
    ss += (r.V.row(l.source_vertex).transpose() - l.target).squaredNorm();
  r.landmark_rms = landmarks.empty() ? 0.0 : std::sqrt(ss / landmarks.size());
  return r;
}

}  // namespace facerig
