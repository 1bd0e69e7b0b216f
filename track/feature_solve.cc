// Feature displacements from frame correspondences (see track/feature_solve.h).
#include "track/feature_solve.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

#include "core/errors.h"

namespace facerig {

bool FeatureSolveOptions::Check() const {
  return point_weight >= 0 && point_weight <= 1 && membrane_weight >= 0 &&
         std::isfinite(membrane_weight) && rest_weight >= 0 && std::isfinite(rest_weight);
}

FeatureSolver::FeatureSolver(const Rig& rig, const FeatureSolveOptions& options,
                             std::vector<double> anchor)
    : rig_(rig), options_(options), anchor_(std::move(anchor)) {
  if (!options.Check())
    throw InvalidInput("feature solve options out of range, FeatureSolveOptions");
  if (!anchor_.empty() && static_cast<int>(anchor_.size()) != rig.num_vertices())
    throw InvalidInput("anchor weights do not match the rig's vertices, FeatureSolver");
  for (double a : anchor_)
    if (!(a >= 0) || !std::isfinite(a))
      throw InvalidInput("anchor weights must be >= 0, FeatureSolver");
  const int nf = rig.num_features(), nv = rig.num_vertices();
  std::map<std::pair<int, int>, int> id;
  auto block = [&](int r, int c) {
    auto [it, fresh] = id.emplace(std::make_pair(r, c), static_cast<int>(blocks_.size()));
    if (fresh) blocks_.push_back({r, c});
    return it->second;
  };
  diagonal_block_.resize(nf);
  for (int k = 0; k < nf; ++k) diagonal_block_[k] = block(k, k);
  vertex_pair_start_.assign(nv + 1, 0);
  const WeightMatrix& W = rig.weights;
  for (int v = 0; v < nv; ++v) {
    for (WeightMatrix::InnerIterator a(W, v); a; ++a)
      for (WeightMatrix::InnerIterator b(W, v); b; ++b)
        pair_block_.push_back(block(a.col(), b.col()));
    vertex_pair_start_[v + 1] = static_cast<int>(pair_block_.size());
  }
  std::set<std::pair<int, int>> edges;
  for (Eigen::Index s = 0; s < rig.segments.rows(); ++s)
    for (int e = 0; e < 3; ++e) {
      int a = rig.segments(s, e), b = rig.segments(s, (e + 1) % 3);
      if (a > b) std::swap(a, b);
      if (a != b) edges.insert({a, b});
    }
  for (const auto& [a, b] : edges) {
    edges_.push_back({a, b});
    edge_blocks_.push_back(block(a, b));
    edge_blocks_.push_back(block(b, a));
  }
  // The pattern: every block full 3 by 3; then each block column's offset into the values.
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(blocks_.size() * 9);
  for (const auto& bl : blocks_)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) t.emplace_back(3 * bl.row + r, 3 * bl.col + c, 1.0);
  pattern_.resize(3 * nf, 3 * nf);
  pattern_.setFromTriplets(t.begin(), t.end());
  pattern_.makeCompressed();
  block_offset_.resize(blocks_.size());
  for (size_t i = 0; i < blocks_.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const int col = 3 * blocks_[i].col + c;
      const int* begin = pattern_.innerIndexPtr() + pattern_.outerIndexPtr()[col];
      const int* end = pattern_.innerIndexPtr() + pattern_.outerIndexPtr()[col + 1];
      const int* at = std::lower_bound(begin, end, 3 * blocks_[i].row);
      block_offset_[i][c] = static_cast<int>(at - pattern_.innerIndexPtr());
    }
  solver_ = std::make_unique<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>>();
  solver_->analyzePattern(pattern_);
}

FeatureSolver::~FeatureSolver() = default;

RowMatrixX3d FeatureSolver::Solve(const VertexTargets& targets, const RowMatrixX3d* previous,
                                  double temporal) const {
  const int nf = rig_.num_features(), nv = rig_.num_vertices();
  if (targets.point.rows() != nv || targets.normal.rows() != nv || targets.weight.size() != nv)
    throw InvalidInput("vertex targets do not match the rig's vertices, FeatureSolver::Solve");
  Eigen::SparseMatrix<double> A = pattern_;
  double* val = A.valuePtr();
  std::fill(val, val + A.nonZeros(), 0.0);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(3 * nf);
  auto add = [&](int blk, const Eigen::Matrix3d& m) {
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r) val[block_offset_[blk][c] + r] += m(r, c);
  };
  const WeightMatrix& W = rig_.weights;
  const Eigen::Matrix3d I = Eigen::Matrix3d::Identity();
  for (int v = 0; v < nv; ++v) {
    const double w = targets.weight(v);
    const double anchor = anchor_.empty() ? 0.0 : anchor_[v];
    if (!(w > 0) && !(anchor > 0)) continue;
    Eigen::Matrix3d M = anchor * I;
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    if (w > 0) {
      const Eigen::Vector3d n = targets.normal.row(v).transpose();
      const Eigen::Matrix3d D = w * (n * n.transpose() + options_.point_weight * I);
      M += D;
      g = D * (targets.point.row(v) - rig_.rest.V.row(v)).transpose();
    }
    int p = vertex_pair_start_[v];
    for (WeightMatrix::InnerIterator a(W, v); a; ++a) {
      b.segment<3>(3 * a.col()) += a.value() * g;
      for (WeightMatrix::InnerIterator c(W, v); c; ++c)
        add(pair_block_[p++], a.value() * c.value() * M);
    }
  }
  for (const auto& pull : targets.pulls) {
    if (pull.vertex < 0 || pull.vertex >= nv || !(pull.weight > 0)) continue;
    const Eigen::Vector3d g = pull.weight * (pull.point - rig_.rest.V.row(pull.vertex).transpose());
    // Pulls reuse the vertex's own blocks (its support pairs are in the pattern).
    int p = vertex_pair_start_[pull.vertex];
    for (WeightMatrix::InnerIterator a(W, pull.vertex); a; ++a) {
      b.segment<3>(3 * a.col()) += a.value() * g;
      for (WeightMatrix::InnerIterator c(W, pull.vertex); c; ++c)
        add(pair_block_[p++], a.value() * c.value() * pull.weight * I);
    }
  }
  const double diag = options_.rest_weight + (previous ? temporal : 0.0);
  for (int k = 0; k < nf; ++k) {
    add(diagonal_block_[k], diag * I);
    if (previous && temporal > 0) b.segment<3>(3 * k) += temporal * previous->row(k).transpose();
  }
  const double mw = options_.membrane_weight;
  for (size_t e = 0; e < edges_.size(); ++e) {
    add(diagonal_block_[edges_[e].first], mw * I);
    add(diagonal_block_[edges_[e].second], mw * I);
    add(edge_blocks_[2 * e], -mw * I);
    add(edge_blocks_[2 * e + 1], -mw * I);
  }
  solver_->factorize(A);
  if (solver_->info() != Eigen::Success)
    throw SolverError(
        "the tracking system could not be factorised, FeatureSolver::Solve; "
        "raise rest_weight");
  const Eigen::VectorXd x = solver_->solve(b);
  if (!x.allFinite())
    throw SolverError("the tracking solve gave non-finite displacements, FeatureSolver::Solve");
  RowMatrixX3d D(nf, 3);
  for (int k = 0; k < nf; ++k) D.row(k) = x.segment<3>(3 * k).transpose();
  return D;
}

}  // namespace facerig
