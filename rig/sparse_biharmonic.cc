#include "rig/sparse_biharmonic.h"

#include <Eigen/Dense>
#include <Eigen/SparseCholesky>
#include <algorithm>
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
         candidates <= kMaxCandidates && swap_passes >= 0 && swap_passes <= 16 &&
         num_threads >= 1 && num_threads <= 256;
}

namespace {

using SparseCol = Eigen::SparseMatrix<double>;
using SparseRow = Eigen::SparseMatrix<double, Eigen::RowMajor>;
using Chol = Eigen::SimplicialLDLT<SparseCol>;
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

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

constexpr int kBlock = 16;  // right-hand sides per pass over the factor

// X (n by kBlock, row-major, rows in the factor's order) <- (L D L^T)^-1 X, one pass over L per
// block of right-hand sides (Eigen's solve passes over L once per column, bound by the memory
// traffic of L on large meshes). The same operations in the same order in both builds below,
// so the AVX2 one gives the same bits.
#define FACERIG_SOLVE_BLOCK_BODY                                                     \
  for (int j = 0; j < n; ++j) { /* L y = x, unit diagonal */                         \
    const double* xj = X + static_cast<size_t>(j) * kBlock;                          \
    for (int q = outer[j]; q < outer[j + 1]; ++q) {                                  \
      if (inner[q] <= j) continue;                                                   \
      double* xi = X + static_cast<size_t>(inner[q]) * kBlock;                       \
      const double l = value[q];                                                     \
      for (int c = 0; c < kBlock; ++c) xi[c] -= l * xj[c];                           \
    }                                                                                \
  }                                                                                  \
  for (int j = 0; j < n; ++j)                                                        \
    for (int c = 0; c < kBlock; ++c) X[static_cast<size_t>(j) * kBlock + c] /= D[j]; \
  for (int j = n - 1; j >= 0; --j) { /* L^T x = y */                                 \
    double* xj = X + static_cast<size_t>(j) * kBlock;                                \
    for (int q = outer[j]; q < outer[j + 1]; ++q) {                                  \
      if (inner[q] <= j) continue;                                                   \
      const double* xi = X + static_cast<size_t>(inner[q]) * kBlock;                 \
      const double l = value[q];                                                     \
      for (int c = 0; c < kBlock; ++c) xj[c] -= l * xi[c];                           \
    }                                                                                \
  }

void SolveBlockPortable(int n, const int* outer, const int* inner, const double* value,
                        const double* D, double* X) {
  FACERIG_SOLVE_BLOCK_BODY
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((target("avx2"))) void SolveBlockAvx2(int n, const int* outer, const int* inner,
                                                    const double* value, const double* D,
                                                    double* X) {
  FACERIG_SOLVE_BLOCK_BODY
}
#endif
#undef FACERIG_SOLVE_BLOCK_BODY

void SolveBlockInPlace(const Chol& chol, double* X) {
  const SparseCol& L = chol.matrixL().nestedExpression();
  const Eigen::VectorXd D = chol.vectorD();
  const int n = static_cast<int>(L.cols());
#if defined(__x86_64__) && defined(__GNUC__)
  if (__builtin_cpu_supports("avx2")) {
    SolveBlockAvx2(n, L.outerIndexPtr(), L.innerIndexPtr(), L.valuePtr(), D.data(), X);
    return;
  }
#endif
  SolveBlockPortable(n, L.outerIndexPtr(), L.innerIndexPtr(), L.valuePtr(), D.data(), X);
}

// Conditional weights W = -Q_uu^-1 Q_uF (#free by #F, row-major dense): the biharmonic
// weights of every free vertex, the right-hand sides in blocks shared among `threads`.
RowMatrix ConditionalWeights(const Blocks& q, int threads) {
  const int nu = static_cast<int>(q.uu.rows());
  const int nf = static_cast<int>(q.uf.cols());
  RowMatrix W = RowMatrix::Zero(nu, nf);
  if (nu == 0 || nf == 0) return W;
  const Chol chol(q.uu);
  if (chol.info() != Eigen::Success) {
    throw SolverError(
        "biharmonic system factorisation failed, fit --method sparse-biharmonic; check the mesh "
        "for degenerate triangles or add features");
  }
  const auto& perm = chol.permutationP().indices();  // row i -> factor row perm[i]
  const SparseCol uf_col = q.uf;
  const int nblocks = (nf + kBlock - 1) / kBlock;
  ParallelChunks(nblocks, threads, [&](int b, int e) {
    std::vector<double> X;
    for (int k = b; k < e; ++k) {
      const int f0 = k * kBlock, nb = std::min(kBlock, nf - f0);
      X.assign(static_cast<size_t>(nu) * kBlock, 0.0);
      for (int c = 0; c < nb; ++c)
        for (SparseCol::InnerIterator it(uf_col, f0 + c); it; ++it)
          X[static_cast<size_t>(perm[it.row()]) * kBlock + c] = -it.value();
      SolveBlockInPlace(chol, X.data());
      for (int i = 0; i < nu; ++i)
        for (int c = 0; c < nb; ++c) W(i, f0 + c) = X[static_cast<size_t>(perm[i]) * kBlock + c];
    }
  });
  if (!W.allFinite()) {
    throw SolverError("biharmonic solve failed, fit --method sparse-biharmonic; check the mesh");
  }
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

// Small matrices without heap allocation (supports <= 8, candidates <= 32, plus a constraint).
using SupportMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0,
                  SparseBiharmonicOptions::kMaxInfluences, SparseBiharmonicOptions::kMaxInfluences>;
using SupportVector =
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, SparseBiharmonicOptions::kMaxInfluences, 1>;

// Kriging weights w on the candidates `sel` (A = C on them, b = (C W_v) on them, from the
// candidates' KKT system G, rhs): w = A^-1 (b - mu 1) with mu fixing sum(w) = 1. Returns the
// kriging error up to a constant, w^T A w - 2 w^T b (+inf when A is not positive definite).
double KrigeOnSupport(const Eigen::MatrixXd& G, const Eigen::VectorXd& rhs,
                      const std::vector<int>& sel, Eigen::VectorXd* w) {
  const int k = static_cast<int>(sel.size());
  SupportMatrix A(k, k);
  SupportVector b(k);
  for (int i = 0; i < k; ++i) {
    for (int j = 0; j < k; ++j) A(i, j) = G(sel[i], sel[j]);
    b[i] = rhs[sel[i]];
  }
  const Eigen::LLT<SupportMatrix> llt(A);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  const SupportVector ab = llt.solve(b);
  const SupportVector a1 = llt.solve(SupportVector::Ones(k));
  const double mu = (ab.sum() - 1.0) / a1.sum();
  const SupportVector x = ab - mu * a1;
  if (!x.allFinite() || !std::isfinite(mu)) return std::numeric_limits<double>::infinity();
  *w = x;
  return x.dot(A * x) - 2.0 * x.dot(b);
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

// A vertex's candidates (the `m` largest |W_v|, at least `k`) and their kriging KKT system
// [C_SS 1; 1^T 0] [w; l] = [(C W_v)_S; 1]. False when the row has no weight.
bool CandidateSystem(const RowMatrix& W, int row, const Eigen::MatrixXd& C, int k, int m,
                     std::vector<int>* idx, Eigen::MatrixXd* G, Eigen::VectorXd* rhs) {
  std::vector<std::pair<double, int>> entries;
  for (int f = 0; f < W.cols(); ++f)
    if (W(row, f) != 0.0) entries.push_back({-std::abs(W(row, f)), f});
  m = std::min<int>(std::max(m, k), static_cast<int>(entries.size()));
  if (m == 0) return false;
  std::partial_sort(entries.begin(), entries.begin() + m, entries.end());
  idx->resize(m);
  for (int i = 0; i < m; ++i) (*idx)[i] = entries[i].second;
  *G = Eigen::MatrixXd::Zero(m + 1, m + 1);
  *rhs = Eigen::VectorXd::Zero(m + 1);
  for (int i = 0; i < m; ++i) {
    for (int j = 0; j < m; ++j) (*G)(i, j) = C((*idx)[i], (*idx)[j]);
    (*G)(i, m) = (*G)(m, i) = 1.0;
    (*rhs)[i] = C.col((*idx)[i]).dot(W.row(row).transpose());
  }
  (*rhs)[m] = 1.0;
  return true;
}

// One vertex (its row of W): candidates = the `m` largest |W_v|; backward elimination down to
// `k` (drop the candidate whose removal raises the kriging error least, x_i^2 / G^-1_ii on the
// KKT inverse, downdated in place), then swap refinement; weights = the kriging weights on what
// is left: argmin (w - W_v)^T C (w - W_v) with sum(w) = 1. Appends (feature, weight) to `out`.
void KrigeRow(const RowMatrix& W, int row, const Eigen::MatrixXd& C, int k, int m, int swap_passes,
              std::vector<std::pair<int, double>>* out) {
  std::vector<int> idx;
  Eigen::MatrixXd G;
  Eigen::VectorXd rhs;
  if (!CandidateSystem(W, row, C, k, m, &idx, &G, &rhs)) return;
  m = static_cast<int>(idx.size());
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

// Non-negative kriging on one vertex: argmin (w - W_v)^T C (w - W_v) over the `m` candidates with
// w >= 0, sum(w) = 1 and at most `k` non-zero, by a primal active set (Lawson-Hanson style):
// solve the equality-constrained problem on the active set, step back to feasibility when a
// weight turns negative, else add the candidate with the most negative reduced gradient.
void KrigeRowNonNegative(const RowMatrix& W, int row, const Eigen::MatrixXd& C, int k, int m,
                         std::vector<std::pair<int, double>>* out) {
  std::vector<int> idx;
  Eigen::MatrixXd G;
  Eigen::VectorXd rhs;
  if (!CandidateSystem(W, row, C, k, m, &idx, &G, &rhs)) return;
  m = static_cast<int>(idx.size());
  const Eigen::MatrixXd A = G.topLeftCorner(m, m);
  const Eigen::VectorXd b = rhs.head(m);
  int start = 0;  // the best single candidate: error A_ii - 2 b_i
  for (int i = 1; i < m; ++i)
    if (A(i, i) - 2 * b[i] < A(start, start) - 2 * b[start]) start = i;
  std::vector<int> P = {start};
  Eigen::VectorXd w = Eigen::VectorXd::Zero(m);
  w[start] = 1.0;
  for (int iter = 0; iter < 4 * m; ++iter) {
    Eigen::VectorXd x;
    if (!std::isfinite(KrigeOnSupport(G, rhs, P, &x))) break;
    bool feasible = true;
    for (double v : x) feasible = feasible && v >= 0.0;
    if (!feasible) {  // step from w toward x until the first weight reaches zero
      double alpha = 1.0;
      for (size_t a = 0; a < P.size(); ++a)
        if (x[a] < 0.0) alpha = std::min(alpha, w[P[a]] / (w[P[a]] - x[a]));
      for (size_t a = 0; a < P.size(); ++a) w[P[a]] += alpha * (x[a] - w[P[a]]);
      std::vector<int> keep;
      for (int i : P)
        if (w[i] > 1e-12) keep.push_back(i);
        else w[i] = 0.0;
      P = keep;
      continue;
    }
    for (size_t a = 0; a < P.size(); ++a) w[P[a]] = x[a];
    if (static_cast<int>(P.size()) >= k) break;
    const Eigen::VectorXd g = A * w - b;  // optimal when g_j >= g_P for every j outside P
    const double gp = g[P[0]];
    int add = -1;
    double most = -1e-12 * (std::abs(gp) + 1e-300);
    for (int j = 0; j < m; ++j)
      if (w[j] == 0.0 && std::find(P.begin(), P.end(), j) == P.end() && g[j] - gp < most)
        most = g[j] - gp, add = j;
    if (add < 0) break;
    P.push_back(add);
  }
  double sum = 0.0;
  for (int i : P) sum += w[i];
  if (!(sum > 0.0)) {
    out->emplace_back(idx[0], 1.0);
    return;
  }
  for (int i : P)
    if (w[i] > 0.0) out->emplace_back(idx[i], w[i] / sum);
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
  const RowMatrix W = ConditionalWeights(q, options.num_threads);
  Eigen::MatrixXd S = Eigen::MatrixXd(q.ff) + Eigen::MatrixXd(SparseCol(q.uf.transpose()) * W);
  S = 0.5 * (S + S.transpose()).eval();
  const Eigen::MatrixXd C = FeatureCovariance(S, p.fcomponent);

  const int nu = static_cast<int>(p.unknown.size());
  std::vector<std::vector<std::pair<int, double>>> rows(nu);
  ParallelChunks(nu, options.num_threads, [&](int b, int e) {
    for (int i = b; i < e; ++i) {
      if (options.nonnegative)
        KrigeRowNonNegative(W, i, C, options.influences, options.candidates, &rows[i]);
      else
        KrigeRow(W, i, C, options.influences, options.candidates, options.swap_passes, &rows[i]);
    }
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
