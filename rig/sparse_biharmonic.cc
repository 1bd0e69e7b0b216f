#include "rig/sparse_biharmonic.h"

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <numeric>
#include <string>
#include <thread>

#include "core/errors.h"
#include "rig/baselines.h"

namespace facerig {

bool SparseBiharmonicOptions::Check() const {
  return influences >= 1 && influences <= kMaxInfluences && candidates >= 1 &&
         candidates <= kMaxCandidates && swap_passes >= 0 && swap_passes <= 16 && num_threads >= 1 && num_threads <= 256;
}

namespace {

using SparseCol = Eigen::SparseMatrix<double>;
using SparseRow = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using Chol = Eigen::SimplicialLDLT<SparseCol>;

// The biharmonic system split into free vertices (u) and features (F).
struct Partition {
  std::vector<int> fidx;        // #V: feature index or -1
  std::vector<int> uidx;        // #V: free-vertex index or -1 (features, featureless parts)
  std::vector<int> unknown;     // free vertices
  std::vector<int> fcomponent;  // #F: mesh component of each feature
};

// Connected components over mesh edges (a representative vertex per vertex).
std::vector<int> Components(const Mesh& mesh) {
  const int nv = mesh.num_vertices();
  std::vector<int> parent(nv);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (int f = 0; f < mesh.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int a = find(mesh.F(f, k)), b = find(mesh.F(f, (k + 1) % 3));
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  for (int v = 0; v < nv; ++v) parent[v] = find(v);
  return parent;
}

Partition Split(const Mesh& mesh, const std::vector<int>& features) {
  const int nv = mesh.num_vertices();
  Partition p;
  p.fidx.assign(nv, -1);
  p.uidx.assign(nv, -1);
  for (size_t f = 0; f < features.size(); ++f) p.fidx[features[f]] = static_cast<int>(f);
  const std::vector<int> comp = Components(mesh);
  std::vector<bool> has_feature(nv, false);
  for (int v : features) has_feature[comp[v]] = true;
  for (int v : features) p.fcomponent.push_back(comp[v]);
  for (int v = 0; v < nv; ++v) {
    if (p.fidx[v] >= 0 || !has_feature[comp[v]]) continue;
    p.uidx[v] = static_cast<int>(p.unknown.size());
    p.unknown.push_back(v);
  }
  return p;
}

// Runs body(begin, end) over [0, n) in `threads` contiguous chunks; the first exception a
// chunk throws is rethrown here.
template <class Body>
void ParallelChunks(int n, int threads, const Body& body) {
  threads = std::max(1, std::min(threads, n));
  if (threads == 1) {
    if (n > 0) body(0, n);
    return;
  }
  std::vector<std::thread> pool;
  std::exception_ptr error;
  std::mutex mu;
  for (int t = 0; t < threads; ++t) {
    const int b = static_cast<int>(static_cast<long long>(n) * t / threads);
    const int e = static_cast<int>(static_cast<long long>(n) * (t + 1) / threads);
    pool.emplace_back([&, b, e] {
      try {
        body(b, e);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mu);
        if (!error) error = std::current_exception();
      }
    });
  }
  for (std::thread& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

// The Q entries among free vertices (uu), free-feature (uf) and feature-feature (ff).
struct Blocks {
  SparseCol uu, ff;
  SparseRow uf;
};

Blocks SplitQ(const SparseCol& Q, const Partition& p) {
  const int nu = static_cast<int>(p.unknown.size());
  const int nf = static_cast<int>(p.fcomponent.size());
  std::vector<Eigen::Triplet<double>> tuu, tuf, tff;
  for (int c = 0; c < Q.outerSize(); ++c) {
    for (SparseCol::InnerIterator it(Q, c); it; ++it) {
      const int r = static_cast<int>(it.row());
      if (p.uidx[r] >= 0 && p.uidx[c] >= 0) tuu.emplace_back(p.uidx[r], p.uidx[c], it.value());
      if (p.uidx[r] >= 0 && p.fidx[c] >= 0) tuf.emplace_back(p.uidx[r], p.fidx[c], it.value());
      if (p.fidx[r] >= 0 && p.fidx[c] >= 0) tff.emplace_back(p.fidx[r], p.fidx[c], it.value());
    }
  }
  Blocks b;
  b.uu.resize(nu, nu);
  b.uf.resize(nu, nf);
  b.ff.resize(nf, nf);
  b.uu.setFromTriplets(tuu.begin(), tuu.end());
  b.uf.setFromTriplets(tuf.begin(), tuf.end());
  b.ff.setFromTriplets(tff.begin(), tff.end());
  return b;
}

// X (n by nb, row-major, rows in the factor's order) <- (L D L^T)^-1 X. One pass over L per
// block of right-hand sides (Eigen's solve makes one pass per column, which is bound by the
// memory traffic of L on large meshes).
void SolveBlockInPlace(const Chol& chol, int nb, double* X) {
  const SparseCol& L = chol.matrixL().nestedExpression();
  const Eigen::VectorXd D = chol.vectorD();
  const int n = static_cast<int>(L.cols());
  const int* outer = L.outerIndexPtr();
  const int* inner = L.innerIndexPtr();
  const double* value = L.valuePtr();
  using Row = Eigen::Map<Eigen::RowVectorXd>;
  for (int j = 0; j < n; ++j) {  // L y = x, unit diagonal
    const Row xj(X + static_cast<size_t>(j) * nb, nb);
    for (int q = outer[j]; q < outer[j + 1]; ++q)
      if (inner[q] > j) Row(X + static_cast<size_t>(inner[q]) * nb, nb) -= value[q] * xj;
  }
  for (int j = 0; j < n; ++j) Row(X + static_cast<size_t>(j) * nb, nb) /= D[j];
  for (int j = n - 1; j >= 0; --j) {  // L^T x = y
    Row xj(X + static_cast<size_t>(j) * nb, nb);
    for (int q = outer[j]; q < outer[j + 1]; ++q)
      if (inner[q] > j) xj -= value[q] * Row(X + static_cast<size_t>(inner[q]) * nb, nb);
  }
}

// Conditional weights of the free vertices `tile` (indices into the free vertices; any other
// free vertex held at zero) against the features coupled to them, W_T = -Q_TT^-1 Q_TF. Rows
// with keep[tile[i]] go to `out` as (free vertex, feature, weight).
void SolveTile(const Blocks& q, const std::vector<int>& tile, const std::vector<char>& keep,
               int threads, std::vector<WeightTriplet>* out) {
  const int nt = static_cast<int>(tile.size());
  std::vector<int> local(q.uu.rows(), -1);
  for (int i = 0; i < nt; ++i) local[tile[i]] = i;
  std::vector<Eigen::Triplet<double>> tuu;
  for (int i = 0; i < nt; ++i)
    for (SparseCol::InnerIterator it(q.uu, tile[i]); it; ++it)
      if (local[it.row()] >= 0) tuu.emplace_back(local[it.row()], i, it.value());
  std::vector<int> fcol(q.uf.cols(), -1), fglobal;
  for (int i = 0; i < nt; ++i)
    for (SparseRow::InnerIterator it(q.uf, tile[i]); it; ++it)
      if (fcol[it.col()] < 0) {
        fcol[it.col()] = static_cast<int>(fglobal.size());
        fglobal.push_back(static_cast<int>(it.col()));
      }
  const int nf = static_cast<int>(fglobal.size());
  if (nt == 0 || nf == 0) return;
  SparseCol Quu(nt, nt);
  Quu.setFromTriplets(tuu.begin(), tuu.end());
  const Chol chol(Quu);
  if (chol.info() != Eigen::Success) {
    throw SolverError(
        "biharmonic system factorisation failed, fit --method sparse-biharmonic; check the mesh "
        "for degenerate triangles or add features");
  }
  const auto& perm = chol.permutationP().indices();  // tile row i -> factor row perm[i]
  const int block = 48;
  const int nblocks = (nf + block - 1) / block;
  std::mutex mu;
  ParallelChunks(nblocks, threads, [&](int b, int e) {
    std::vector<double> X;
    std::vector<WeightTriplet> mine;
    for (int k = b; k < e; ++k) {
      const int f0 = k * block, nb = std::min(block, nf - f0);
      X.assign(static_cast<size_t>(nt) * nb, 0.0);
      for (int i = 0; i < nt; ++i)
        for (SparseRow::InnerIterator it(q.uf, tile[i]); it; ++it) {
          const int c = fcol[it.col()] - f0;
          if (c >= 0 && c < nb) X[static_cast<size_t>(perm[i]) * nb + c] = -it.value();
        }
      SolveBlockInPlace(chol, nb, X.data());
      for (int i = 0; i < nt; ++i) {
        if (!keep[tile[i]]) continue;
        for (int c = 0; c < nb; ++c) {
          const double w = X[static_cast<size_t>(perm[i]) * nb + c];
          if (!std::isfinite(w)) {
            throw SolverError(
                "biharmonic solve failed, fit --method sparse-biharmonic; check the mesh");
          }
          if (w != 0.0) mine.emplace_back(tile[i], fglobal[f0 + c], w);
        }
      }
    }
    std::lock_guard<std::mutex> lock(mu);
    out->insert(out->end(), mine.begin(), mine.end());
  });
}

// Conditional weights W = -Q_uu^-1 Q_uF (#free by #F, row-major), all free vertices at once.
SparseRow ConditionalWeights(const Blocks& q, int threads) {
  const int nu = static_cast<int>(q.uu.rows());
  std::vector<int> all(nu);
  std::iota(all.begin(), all.end(), 0);
  std::vector<WeightTriplet> t;
  SolveTile(q, all, std::vector<char>(nu, 1), threads, &t);
  SparseRow W(nu, static_cast<int>(q.uf.cols()));
  W.setFromTriplets(t.begin(), t.end());
  return W;
}

// A generalised inverse of the Schur complement that is exact on combinations summing to zero
// within each component: (S + a J)^-1, J = ones within a component (S's null space).
Eigen::MatrixXd FeatureCovariance(const Eigen::MatrixXd& S, const std::vector<int>& comp) {
  const int nf = static_cast<int>(S.rows());
  std::vector<int> label(nf), seen, count;
  for (int f = 0; f < nf; ++f) {
    auto it = std::find(seen.begin(), seen.end(), comp[f]);
    label[f] = static_cast<int>(it - seen.begin());
    if (it == seen.end()) {
      seen.push_back(comp[f]);
      count.push_back(0);
    }
    ++count[label[f]];
  }
  const double scale = std::max(S.diagonal().mean(), 1e-300);
  Eigen::MatrixXd A = S;
  for (int i = 0; i < nf; ++i)
    for (int j = 0; j < nf; ++j)
      if (label[i] == label[j]) A(i, j) += scale / count[label[i]];
  Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
  Eigen::MatrixXd C = ldlt.solve(Eigen::MatrixXd::Identity(nf, nf));
  if (ldlt.info() != Eigen::Success || !C.allFinite()) {
    throw SolverError(
        "feature covariance is singular, fit --method sparse-biharmonic; features must be at "
        "distinct vertices");
  }
  return 0.5 * (C + C.transpose());
}

// Kriging weights w on the candidates `sel` from the candidates' KKT system (G, rhs; last row
// = the sum-to-one constraint); returns the kriging error up to a constant, w^T A w - 2 w^T b
// (+inf when singular).
double KrigeOnSupport(const Eigen::MatrixXd& G, const Eigen::VectorXd& rhs,
                      const std::vector<int>& sel, Eigen::VectorXd* w) {
  const int k = static_cast<int>(sel.size());
  const int last = static_cast<int>(G.rows()) - 1;
  Eigen::MatrixXd A(k + 1, k + 1);
  Eigen::VectorXd b(k + 1);
  for (int i = 0; i <= k; ++i) {
    const int gi = i < k ? sel[i] : last;
    for (int j = 0; j <= k; ++j) A(i, j) = G(gi, j < k ? sel[j] : last);
    b[i] = rhs[gi];
  }
  const Eigen::VectorXd x = A.partialPivLu().solve(b);
  if (!x.allFinite() || (A * x - b).norm() > 1e-8 * (b.norm() + 1.0))
    return std::numeric_limits<double>::infinity();
  *w = x.head(k);
  return w->dot(A.topLeftCorner(k, k) * *w) - 2.0 * w->dot(b.head(k));
}

// Swaps one support feature for one other candidate while that lowers the kriging error
// (first improvement, at most `passes` sweeps).
void SwapRefine(const Eigen::MatrixXd& G, const Eigen::VectorXd& rhs, int passes,
                std::vector<int>* sel, Eigen::VectorXd* w) {
  const int m = static_cast<int>(G.rows()) - 1;
  Eigen::VectorXd trial;
  double cur = KrigeOnSupport(G, rhs, *sel, w);
  for (int pass = 0; pass < passes; ++pass) {
    bool improved = false;
    for (size_t i = 0; i < sel->size(); ++i) {
      for (int c = 0; c < m; ++c) {
        if (std::find(sel->begin(), sel->end(), c) != sel->end()) continue;
        const int old = (*sel)[i];
        (*sel)[i] = c;
        const double e = KrigeOnSupport(G, rhs, *sel, &trial);
        if (e < cur - 1e-12 * std::abs(cur)) {
          cur = e;
          *w = trial;
          improved = true;
        } else {
          (*sel)[i] = old;
        }
      }
    }
    if (!improved) break;
  }
}

// One vertex (its row of W): candidates = the `m` largest |W_v|; backward elimination down to
// `k` (drop the candidate whose removal raises the kriging error least, x_i^2 / G^-1_ii on the
// KKT inverse, downdated in place), then swap refinement; weights = the kriging weights on what
// is left: argmin (w - W_v)^T C (w - W_v) with sum(w) = 1. Appends (feature, weight) to `out`.
void KrigeRow(const SparseRow& W, int row, const Eigen::MatrixXd& C, int k, int m,
              int swap_passes, std::vector<std::pair<int, double>>* out) {
  std::vector<std::pair<double, int>> entries;
  for (SparseRow::InnerIterator it(W, row); it; ++it)
    entries.push_back({-std::abs(it.value()), static_cast<int>(it.col())});
  m = std::min<int>(std::max(m, k), static_cast<int>(entries.size()));
  if (m == 0) return;
  std::partial_sort(entries.begin(), entries.begin() + m, entries.end());
  std::vector<int> idx(m);
  for (int i = 0; i < m; ++i) idx[i] = entries[i].second;
  // KKT system [C_SS 1; 1^T 0] [w; l] = [(C W_v)_S; 1] over the candidates.
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(m + 1, m + 1);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(m + 1);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) G(i, j) = C(idx[i], idx[j]);
    G(i, m) = G(m, i) = 1.0;
    for (SparseRow::InnerIterator it(W, row); it; ++it) rhs[i] += C(idx[i], it.col()) * it.value();
  }
  rhs[m] = 1.0;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(G);
  Eigen::MatrixXd Gi = lu.inverse();
  std::vector<int> alive(m + 1);
  std::iota(alive.begin(), alive.end(), 0);  // KKT rows still in the system (last: the constraint)
  bool ok = lu.isInvertible() && Gi.allFinite();
  while (ok && static_cast<int>(alive.size()) - 1 > k) {
    const int n = static_cast<int>(alive.size());
    Eigen::VectorXd r(n);
    for (int a = 0; a < n; ++a) r[a] = rhs[alive[a]];
    const Eigen::VectorXd x = Gi * r;
    int drop = -1;
    double best = std::numeric_limits<double>::infinity();
    for (int a = 0; a + 1 < n; ++a) {
      const double cost = x[a] * x[a] / Gi(a, a);
      if (Gi(a, a) > 0.0 && cost < best) best = cost, drop = a;
    }
    if (drop < 0) {
      ok = false;
      break;
    }
    // Inverse of the system without row/column `drop` (Schur complement of that pivot).
    Eigen::MatrixXd next(n - 1, n - 1);
    for (int a = 0, aa = 0; a < n; ++a) {
      if (a == drop) continue;
      for (int b = 0, bb = 0; b < n; ++b) {
        if (b == drop) continue;
        next(aa, bb++) = Gi(a, b) - Gi(a, drop) * Gi(drop, b) / Gi(drop, drop);
      }
      ++aa;
    }
    Gi = next;
    alive.erase(alive.begin() + drop);
  }
  std::vector<int> sel(alive.begin(), alive.end() - 1);
  Eigen::VectorXd x;
  if (!ok || !std::isfinite(KrigeOnSupport(G, rhs, sel, &x))) {
    out->emplace_back(idx[0], 1.0);  // degenerate: follow the largest weight
    return;
  }
  if (swap_passes > 0) SwapRefine(G, rhs, swap_passes, &sel, &x);
  for (size_t a = 0; a < sel.size(); ++a)
    if (x[a] != 0.0) out->emplace_back(idx[sel[a]], x[a]);
}

}  // namespace

SparseBiharmonicResult SparseBiharmonicWeights(const Mesh& mesh, const std::vector<int>& features,
                                               const SparseBiharmonicOptions& options) {
  if (!options.Check()) {
    throw InvalidInput("invalid sparse-biharmonic options (influences " +
                       std::to_string(options.influences) + "), fit; influences in 1.." +
                       std::to_string(SparseBiharmonicOptions::kMaxInfluences));
  }
  const int nv = mesh.num_vertices();
  const int nf = static_cast<int>(features.size());
  const SparseCol K = CotangentStiffness(mesh);
  const Eigen::VectorXd mass = LumpedMass(mesh);
  SparseCol Q = (K * (mass.cwiseInverse().asDiagonal() * K)).pruned();
  Q = 0.5 * (Q + SparseCol(Q.transpose()));
  const Partition p = Split(mesh, features);
  const Blocks q = SplitQ(Q, p);
  const SparseRow W = ConditionalWeights(q, options.num_threads);
  Eigen::MatrixXd S = Eigen::MatrixXd(q.ff) + Eigen::MatrixXd(SparseCol(q.uf.transpose()) * W);
  S = 0.5 * (S + S.transpose()).eval();
  const Eigen::MatrixXd C = FeatureCovariance(S, p.fcomponent);

  const int nu = static_cast<int>(p.unknown.size());
  std::vector<std::vector<std::pair<int, double>>> rows(nu);
  ParallelChunks(nu, options.num_threads, [&](int b, int e) {
    for (int i = b; i < e; ++i)
      KrigeRow(W, i, C, options.influences, options.candidates, options.swap_passes, &rows[i]);
  });
  SparseBiharmonicResult result;
  std::vector<WeightTriplet> t;
  for (int f = 0; f < nf; ++f) t.emplace_back(features[f], f, 1.0);
  for (int i = 0; i < nu; ++i)
    for (const auto& [f, w] : rows[i]) {
      t.emplace_back(p.unknown[i], f, w);
      result.negative_weights += w < 0.0;
    }
  result.weights = WeightsFromTriplets(nv, nf, t);
  return result;
}

}  // namespace facerig
