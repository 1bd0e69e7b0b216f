#include "rig/baselines.h"

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace facerig {

Eigen::SparseMatrix<double> CotangentStiffness(const Mesh& mesh) {
  const int nv = mesh.num_vertices();
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(mesh.num_faces() * 12);
  for (int f = 0; f < mesh.num_faces(); ++f) {
    for (int k = 0; k < 3; ++k) {
      const int i = mesh.F(f, k), j = mesh.F(f, (k + 1) % 3), o = mesh.F(f, (k + 2) % 3);
      const Eigen::Vector3d u = (mesh.V.row(i) - mesh.V.row(o)).transpose();
      const Eigen::Vector3d w = (mesh.V.row(j) - mesh.V.row(o)).transpose();
      const double cr = u.cross(w).norm();
      if (cr <= 0.0) continue;
      const double cot = std::clamp(u.dot(w) / cr, -1e3, 1e3);
      const double c = 0.5 * cot;
      t.emplace_back(i, j, -c);
      t.emplace_back(j, i, -c);
      t.emplace_back(i, i, c);
      t.emplace_back(j, j, c);
    }
  }
  Eigen::SparseMatrix<double> K(nv, nv);
  K.setFromTriplets(t.begin(), t.end());
  return K;
}

Eigen::VectorXd LumpedMass(const Mesh& mesh) {
  Eigen::VectorXd m = Eigen::VectorXd::Zero(mesh.num_vertices());
  for (int f = 0; f < mesh.num_faces(); ++f) {
    const Eigen::Vector3d a = mesh.V.row(mesh.F(f, 0)).transpose();
    const Eigen::Vector3d b = mesh.V.row(mesh.F(f, 1)).transpose();
    const Eigen::Vector3d c = mesh.V.row(mesh.F(f, 2)).transpose();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    for (int k = 0; k < 3; ++k) m[mesh.F(f, k)] += area / 3.0;
  }
  const double floor = 1e-12 * std::max(m.mean(), 1e-300);
  for (int i = 0; i < m.size(); ++i) m[i] = std::max(m[i], floor);
  return m;
}

WeightMatrix NearestWeights(const std::vector<int>& vertex_cell, int num_features) {
  std::vector<WeightTriplet> t;
  for (size_t v = 0; v < vertex_cell.size(); ++v)
    if (vertex_cell[v] >= 0) t.emplace_back(static_cast<int>(v), vertex_cell[v], 1.0);
  return WeightsFromTriplets(static_cast<int>(vertex_cell.size()), num_features, t);
}

WeightMatrix BarycentricWeights(const std::vector<VertexParameter>& params,
                                const RowMatrixX3i& triangles, int num_features) {
  std::vector<WeightTriplet> t;
  for (size_t v = 0; v < params.size(); ++v) {
    if (params[v].segment < 0) continue;
    for (int k = 0; k < 3; ++k)
      t.emplace_back(static_cast<int>(v), triangles(params[v].segment, k), params[v].bary[k]);
  }
  return WeightsFromTriplets(static_cast<int>(params.size()), num_features, t);
}

WeightMatrix RbfWeights(const Mesh& mesh, const RowMatrixX3d& X, const std::vector<bool>& rows,
                        double prune) {
  const int nf = static_cast<int>(X.rows());
  const int nv = mesh.num_vertices();
  auto phi = [](double r) { return r > 0.0 ? r * r * std::log(r) : 0.0; };
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(nf + 4, nf + 4);
  for (int i = 0; i < nf; ++i) {
    for (int j = 0; j < nf; ++j) A(i, j) = phi((X.row(i) - X.row(j)).norm());
    A(i, nf) = 1.0;
    A.block(i, nf + 1, 1, 3) = X.row(i);
    A(nf, i) = 1.0;
    A.block(nf + 1, i, 3, 1) = X.row(i).transpose();
  }
  // Columns of A^-1 for the feature values (the polynomial constraints are zero).
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(nf + 4, nf);
  rhs.topRows(nf).setIdentity();
  Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
  if (lu.rank() < nf + 4) {
    throw SolverError("thin-plate RBF system is singular (rank " + std::to_string(lu.rank()) +
                      " of " + std::to_string(nf + 4) +
                      "), fit --method rbf; features must not all lie on one plane");
  }
  const Eigen::MatrixXd coef = lu.solve(rhs);  // (nf+4) by nf
  std::vector<int> vrows;
  for (int v = 0; v < nv; ++v)
    if (rows.empty() || rows[v]) vrows.push_back(v);
  std::vector<WeightTriplet> t;
  // Blocks of vertices: basis (block by nf+4) times coef, one matrix product per block.
  const int block = 2048;
  for (size_t start = 0; start < vrows.size(); start += block) {
    const int nb = static_cast<int>(std::min<size_t>(block, vrows.size() - start));
    Eigen::MatrixXd basis(nb, nf + 4);
    for (int r = 0; r < nb; ++r) {
      const int v = vrows[start + r];
      for (int i = 0; i < nf; ++i) basis(r, i) = phi((mesh.V.row(v) - X.row(i)).norm());
      basis(r, nf) = 1.0;
      basis.block(r, nf + 1, 1, 3) = mesh.V.row(v);
    }
    const Eigen::MatrixXd w = basis * coef;  // nb by nf
    for (int r = 0; r < nb; ++r) {
      const int v = vrows[start + r];
      const double big = w.row(r).cwiseAbs().maxCoeff();
      for (int i = 0; i < nf; ++i)
        if (w(r, i) != 0.0 && std::abs(w(r, i)) >= prune * big) t.emplace_back(v, i, w(r, i));
    }
  }
  return PruneAndNormalize(WeightsFromTriplets(nv, nf, t), 0.0);
}

WeightMatrix HarmonicWeights(const Mesh& mesh, const std::vector<int>& features, int order,
                             double prune) {
  const int nv = mesh.num_vertices();
  const int nf = static_cast<int>(features.size());
  const Eigen::SparseMatrix<double> K = CotangentStiffness(mesh);
  const Eigen::VectorXd m = LumpedMass(mesh);
  Eigen::SparseMatrix<double> Q = K;
  Eigen::VectorXd minv = m.cwiseInverse();
  for (int o = 1; o < order; ++o) {
    Eigen::SparseMatrix<double> t = minv.asDiagonal() * Q;
    Q = (K * t).pruned();
  }
  Q = 0.5 * (Q + Eigen::SparseMatrix<double>(Q.transpose()));
  // Partition into known (features) and unknown vertices; vertices unreachable from any
  // feature (other components, isolated vertices) are left out.
  std::vector<int> fidx(nv, -1);
  for (int f = 0; f < nf; ++f) fidx[features[f]] = f;
  std::vector<int> comp(nv, -1);
  {
    std::vector<std::vector<int>> adj(nv);
    for (int f = 0; f < mesh.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) adj[mesh.F(f, k)].push_back(mesh.F(f, (k + 1) % 3)),
                                  adj[mesh.F(f, (k + 1) % 3)].push_back(mesh.F(f, k));
    std::vector<int> stack(features.begin(), features.end());
    for (int v : features) comp[v] = 0;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      for (int w : adj[u])
        if (comp[w] < 0) comp[w] = 0, stack.push_back(w);
    }
  }
  std::vector<int> uidx(nv, -1);
  std::vector<int> unknown;
  for (int v = 0; v < nv; ++v)
    if (fidx[v] < 0 && comp[v] == 0) uidx[v] = static_cast<int>(unknown.size()),
                                     unknown.push_back(v);
  const int nu = static_cast<int>(unknown.size());
  std::vector<Eigen::Triplet<double>> tuu, tuk;
  for (int c = 0; c < Q.outerSize(); ++c) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(Q, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      if (uidx[r] < 0) continue;
      if (uidx[c] >= 0) tuu.emplace_back(uidx[r], uidx[c], it.value());
      if (fidx[c] >= 0) tuk.emplace_back(uidx[r], fidx[c], it.value());
    }
  }
  std::vector<WeightTriplet> out;
  for (int f = 0; f < nf; ++f) out.emplace_back(features[f], f, 1.0);
  if (nu > 0) {
    Eigen::SparseMatrix<double> Quu(nu, nu), Quk(nu, nf);
    Quu.setFromTriplets(tuu.begin(), tuu.end());
    Quk.setFromTriplets(tuk.begin(), tuk.end());
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> chol(Quu);
    if (chol.info() != Eigen::Success) {
      throw SolverError("harmonic system factorisation failed, fit; check the mesh for "
                        "degenerate triangles or add features");
    }
    const Eigen::MatrixXd B = -Eigen::MatrixXd(Quk);
    const Eigen::MatrixXd W = chol.solve(B);  // nu by nf
    if (chol.info() != Eigen::Success || !W.allFinite()) {
      throw SolverError("harmonic system solve failed, fit; check the mesh");
    }
    for (int i = 0; i < nu; ++i) {
      const double big = W.row(i).cwiseAbs().maxCoeff();
      for (int f = 0; f < nf; ++f)
        if (W(i, f) != 0.0 && std::abs(W(i, f)) >= prune * big)
          out.emplace_back(unknown[i], f, W(i, f));
    }
  }
  return PruneAndNormalize(WeightsFromTriplets(nv, nf, out), 0.0);
}

}  // namespace facerig
