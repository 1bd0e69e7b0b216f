#include "rig/train_rig.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "core/errors.h"
#include "core/progress.h"
#include "rig/pair_folds.h"

namespace facerig {

std::vector<double> TrainOptions::DefaultStrengths() {
  std::vector<double> s;
  for (int e = -8; e <= 4; ++e) s.push_back(std::pow(10.0, 0.5 * e));
  return s;
}

bool TrainOptions::Check() const {
  if (folds < 2 || folds > 1000 || strengths.empty()) return false;
  for (double s : strengths)
    if (!(s > 0.0) || !std::isfinite(s)) return false;
  return true;
}

namespace {

constexpr int kMax = TrainOptions::kMaxInfluences;
using SupportMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMax, kMax>;
using SupportVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMax, 1>;
using SupportBy3 = Eigen::Matrix<double, Eigen::Dynamic, 3, 0, kMax, 3>;

// argmin |A^(1/2) w|^2 - 2 b^T w + lambda |w - w0|^2 subject to sum(w) = 1, lambda = strength *
// trace(A) / k: (A + lambda I) w + mu 1 = b + lambda w0, 1^T w = 1. w0 when A carries no motion.
// With `nonnegative`, the most negative weight is dropped (set to 0) and the rest re-solved
// until none is negative (an active-set descent; at most k solves).
SupportVector ConstrainedRidge(const SupportMatrix& A, const SupportVector& b,
                               const SupportVector& w0, double strength, bool nonnegative) {
  const int k = static_cast<int>(A.rows());
  const double tr = A.trace();
  if (!(tr > 0.0) || !std::isfinite(tr)) return w0;
  const double lambda = strength * tr / k;
  std::vector<int> on(k);
  for (int i = 0; i < k; ++i) on[i] = i;
  SupportVector w = SupportVector::Zero(k);
  while (!on.empty()) {
    const int m = static_cast<int>(on.size());
    SupportMatrix M(m, m);
    SupportVector r(m);
    for (int i = 0; i < m; ++i) {
      for (int j = 0; j < m; ++j) M(i, j) = A(on[i], on[j]);
      M(i, i) += lambda;
      r[i] = b[on[i]] + lambda * w0[on[i]];
    }
    const Eigen::LLT<SupportMatrix> llt(M);
    if (llt.info() != Eigen::Success) return w0;
    const SupportVector a = llt.solve(r);
    const SupportVector o = llt.solve(SupportVector::Ones(m));
    const SupportVector x = a - ((a.sum() - 1.0) / o.sum()) * o;
    if (!x.allFinite()) return w0;
    int worst = 0;
    for (int i = 1; i < m; ++i)
      if (x[i] < x[worst]) worst = i;
    if (!nonnegative || x[worst] >= 0.0) {
      w.setZero();
      for (int i = 0; i < m; ++i) w[on[i]] = x[i];
      return w;
    }
    on.erase(on.begin() + worst);
  }
  return w0;
}

// One vertex's training data: its support, geometric weights, and per shape the support
// features' displacements X_s (k by 3) and the vertex's own y_s.
struct VertexData {
  std::vector<int> idx;
  SupportVector w0;
  std::vector<SupportBy3> X;
  std::vector<Eigen::RowVector3d> y;
};

VertexData Gather(const Rig& rig, int v, const std::vector<RowMatrixX3d>& fdisp,
                  const std::vector<RowMatrixX3d>& shapes) {
  VertexData d;
  std::vector<double> w;
  for (WeightMatrix::InnerIterator it(rig.weights, v); it; ++it) {
    d.idx.push_back(static_cast<int>(it.col()));
    w.push_back(it.value());
  }
  const int k = static_cast<int>(d.idx.size());
  d.w0 = Eigen::Map<const Eigen::VectorXd>(w.data(), k);
  for (size_t s = 0; s < shapes.size(); ++s) {
    SupportBy3 X(k, 3);
    for (int i = 0; i < k; ++i) X.row(i) = fdisp[s].row(d.idx[i]);
    d.X.push_back(X);
    d.y.push_back(shapes[s].row(v) - rig.rest.V.row(v));
  }
  return d;
}

double Residual(const VertexData& d, size_t s, const SupportVector& w) {
  if (d.idx.empty()) return d.y[s].norm();
  return (d.y[s] - w.transpose() * d.X[s]).norm();
}

// Held-out errors of one vertex: err(a, s) for strength a (trained on the folds without s),
// row strengths.size() = untrained. `final_strength` > 0: *final = the fit on every shape.
Eigen::MatrixXd VertexCv(const VertexData& d, const std::vector<int>& fold, int folds,
                         const std::vector<double>& strengths, double final_strength,
                         bool nonnegative, SupportVector* final) {
  const int n = static_cast<int>(d.y.size()), ns = static_cast<int>(strengths.size());
  const int k = static_cast<int>(d.idx.size());
  Eigen::MatrixXd err(ns + 1, n);
  for (int s = 0; s < n; ++s) err(ns, s) = Residual(d, s, d.w0);
  if (k < 2) {  // one feature (or none): the sum-one constraint leaves nothing to fit
    for (int a = 0; a < ns; ++a) err.row(a) = err.row(ns);
    if (final) *final = d.w0;
    return err;
  }
  std::vector<SupportMatrix> A(folds, SupportMatrix::Zero(k, k));
  std::vector<SupportVector> b(folds, SupportVector::Zero(k));
  for (int s = 0; s < n; ++s) {
    A[fold[s]].noalias() += d.X[s] * d.X[s].transpose();
    b[fold[s]].noalias() += d.X[s] * d.y[s].transpose();
  }
  SupportMatrix At = SupportMatrix::Zero(k, k);
  SupportVector bt = SupportVector::Zero(k);
  for (int f = 0; f < folds; ++f) At += A[f], bt += b[f];
  for (int a = 0; a < ns; ++a)
    for (int f = 0; f < folds; ++f) {
      const SupportVector w =
          ConstrainedRidge(At - A[f], bt - b[f], d.w0, strengths[a], nonnegative);
      for (int s = 0; s < n; ++s)
        if (fold[s] == f) err(a, s) = Residual(d, s, w);
    }
  if (final) *final = ConstrainedRidge(At, bt, d.w0, final_strength, nonnegative);
  return err;
}

void CheckInputs(const Rig& rig, const std::vector<RowMatrixX3d>& shapes,
                 const std::vector<std::string>& names, const TrainOptions& options) {
  if (!options.Check())
    throw InvalidInput("invalid training options (folds " + std::to_string(options.folds) +
                       "), fit --train; folds >= 2, strengths > 0");
  if (shapes.size() < 2)
    throw InvalidInput(std::to_string(shapes.size()) + " training shape(s), fit --train; give " +
                       "at least 2 expressions of the actor");
  if (names.size() != shapes.size())
    throw InvalidInput("training shapes and names differ in count, fit --train; name each shape");
  for (size_t s = 0; s < shapes.size(); ++s) {
    if (shapes[s].rows() != rig.num_vertices())
      throw InvalidInput("training shape has " + std::to_string(shapes[s].rows()) +
                         " vertices, the rig's mesh " + std::to_string(rig.num_vertices()) + ", " +
                         names[s] + "; give shapes in the rig's topology");
    if (!shapes[s].allFinite())
      throw InvalidInput("training shape has a non-finite coordinate, " + names[s] +
                         "; fix or drop that shape");
  }
  for (int v = 0; v < rig.weights.rows(); ++v) {
    const int k = rig.weights.outerIndexPtr()[v + 1] - rig.weights.outerIndexPtr()[v];
    if (k > kMax)
      throw InvalidInput("the " + rig.method + " rig has " + std::to_string(k) +
                         " influences at vertex " + std::to_string(v) + ", fit --train; training " +
                         "keeps at most 8: use --method sparse-biharmonic or bezier2");
  }
}

}  // namespace

TrainResult TrainRig(const Rig& rig, const std::vector<RowMatrixX3d>& shapes,
                     const std::vector<std::string>& names, const TrainOptions& options,
                     const std::vector<bool>& region) {
  CheckInputs(rig, shapes, names, options);
  const int nv = rig.num_vertices(), n = static_cast<int>(shapes.size());
  const std::vector<bool> mask = EvaluationMask(rig, region);
  int folds = 0;
  const std::vector<int> fold = PairedFolds(names, options.folds, &folds);
  std::vector<RowMatrixX3d> fdisp(n);
  const RowMatrixX3d frest = rig.FeatureRestPositions();
  for (int s = 0; s < n; ++s) {
    fdisp[s].resize(rig.num_features(), 3);
    for (int f = 0; f < rig.num_features(); ++f)
      fdisp[s].row(f) = shapes[s].row(rig.feature_vertices[f]) - frest.row(f);
  }
  const bool nonneg = options.keep_nonnegative && rig.weights.nonZeros() > 0 &&
                      rig.weights.coeffs().minCoeff() >= 0.0;
  // Pass 1: the held-out mean error at every strength.
  const int ns = static_cast<int>(options.strengths.size());
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(ns + 1);
  long long count = 0;
  Progress progress("training: cross-validation", 2LL * nv);
  for (int v = 0; v < nv; ++v) {
    if (v % 256 == 0) progress.Update(v);
    if (!mask[v]) continue;
    const Eigen::MatrixXd e =
        VertexCv(Gather(rig, v, fdisp, shapes), fold, folds, options.strengths, 0.0, nonneg,
                 nullptr);
    sum += e.rowwise().sum();
    count += n;
  }
  TrainResult r;
  r.shapes = n;
  r.nonnegative = nonneg;
  int best = ns - 1;
  for (int a = ns - 1; a >= 0; --a)
    if (sum[a] < sum[best]) best = a;
  for (int a = 0; a < ns; ++a)
    r.curve.emplace_back(options.strengths[a], count ? sum[a] / count : 0.0);
  r.strength = options.strengths[best];
  // Pass 2: per-shape held-out errors at the chosen strength, and the fit on every shape.
  std::vector<Eigen::VectorXd> et(n, Eigen::VectorXd::Zero(nv)), eu = et;
  std::vector<WeightTriplet> t;
  for (int v = 0; v < nv; ++v) {
    if (v % 256 == 0) progress.Update(nv + v);
    const VertexData d = Gather(rig, v, fdisp, shapes);
    SupportVector w;
    const Eigen::MatrixXd e = VertexCv(d, fold, folds, {r.strength}, r.strength, nonneg, &w);
    for (int s = 0; s < n; ++s) et[s][v] = e(0, s), eu[s][v] = e(1, s);
    for (size_t i = 0; i < d.idx.size(); ++i) {
      if (w[i] != 0.0) t.emplace_back(v, d.idx[i], w[i]);
      r.negative_weights += w[i] < 0.0;
    }
  }
  progress.Finish();
  r.weights = WeightsFromTriplets(nv, rig.num_features(), t);
  r.cv_trained = PoolErrors(et, mask);
  r.cv_untrained = PoolErrors(eu, mask);
  for (int f = 0; f < folds; ++f) {
    TrainFold tf;
    std::vector<Eigen::VectorXd> a, b;
    for (int s = 0; s < n; ++s)
      if (fold[s] == f) tf.shapes.push_back(names[s]), a.push_back(et[s]), b.push_back(eu[s]);
    tf.trained = PoolErrors(a, mask);
    tf.untrained = PoolErrors(b, mask);
    r.folds.push_back(std::move(tf));
  }
  return r;
}

nlohmann::json TrainSummaryJson(const TrainResult& r) {
  return {{"shapes", r.shapes},
          {"folds", r.folds.size()},
          {"strength", r.strength},
          {"cv_mean_mm", r.cv_trained.mean_mm},
          {"cv_p95_mm", r.cv_trained.p95_mm},
          {"untrained_cv_mean_mm", r.cv_untrained.mean_mm},
          {"untrained_cv_p95_mm", r.cv_untrained.p95_mm},
          {"negative_weights", r.negative_weights},
          {"nonnegative", r.nonnegative}};
}

namespace {

nlohmann::json StatsJson(const ErrorStats& s) {
  return {{"rms_mm", s.rms_mm}, {"mean_mm", s.mean_mm}, {"p95_mm", s.p95_mm}, {"max_mm", s.max_mm}};
}

}  // namespace

nlohmann::json TrainReportJson(const TrainResult& r) {
  nlohmann::json j;
  j["shapes"] = r.shapes;
  j["strength"] = r.strength;
  j["nonnegative"] = r.nonnegative;
  for (size_t f = 0; f < r.folds.size(); ++f)
    j["folds"].push_back({{"fold", f},
                          {"shapes", r.folds[f].shapes},
                          {"trained", StatsJson(r.folds[f].trained)},
                          {"untrained", StatsJson(r.folds[f].untrained)}});
  const auto ratio = [](double a, double b) { return b > 0.0 ? a / b : 1.0; };
  j["summary"] = {{"trained", StatsJson(r.cv_trained)},
                  {"untrained", StatsJson(r.cv_untrained)},
                  {"mean_ratio", ratio(r.cv_trained.mean_mm, r.cv_untrained.mean_mm)},
                  {"p95_ratio", ratio(r.cv_trained.p95_mm, r.cv_untrained.p95_mm)}};
  for (const auto& [s, e] : r.curve) j["strengths"].push_back({{"strength", s}, {"cv_mean_mm", e}});
  return j;
}

void ApplyTraining(const TrainResult& result, Rig* rig) {
  rig->weights = PinFeatures(result.weights, rig->feature_vertices);
  nlohmann::json report = nlohmann::json::parse(rig->report_json, nullptr, false);
  if (!report.is_object()) report = nlohmann::json::object();
  report["train"] = TrainSummaryJson(result);
  const InfluenceStats is = ComputeInfluenceStats(rig->weights);  // of the trained weights
  report["influences"] = {{"mean", is.mean},
                          {"max", is.max},
                          {"empty_rows", is.empty_rows},
                          {"max_row_sum_error", is.max_row_sum_error},
                          {"min_weight", is.min_weight}};
  rig->report_json = report.dump();
}

}  // namespace facerig
