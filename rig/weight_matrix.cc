#include "rig/weight_matrix.h"

#include <algorithm>
#include <cmath>

namespace facerig {

WeightMatrix WeightsFromTriplets(int rows, int cols, const std::vector<WeightTriplet>& triplets) {
  WeightMatrix w(rows, cols);
  w.setFromTriplets(triplets.begin(), triplets.end());
  w.prune(0.0, 0.0);
  w.makeCompressed();
  return w;
}

WeightMatrix PruneAndNormalize(const WeightMatrix& weights, double threshold) {
  std::vector<WeightTriplet> out;
  out.reserve(weights.nonZeros());
  for (int r = 0; r < weights.outerSize(); ++r) {
    double big = 0.0;
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it)
      big = std::max(big, std::abs(it.value()));
    double sum = 0.0;
    const size_t first = out.size();
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it) {
      if (std::abs(it.value()) >= threshold * big && it.value() != 0.0) {
        out.emplace_back(r, static_cast<int>(it.col()), it.value());
        sum += it.value();
      }
    }
    if (out.size() > first && std::abs(sum) > 1e-12) {
      for (size_t i = first; i < out.size(); ++i)
        out[i] = WeightTriplet(out[i].row(), out[i].col(), out[i].value() / sum);
    }
  }
  return WeightsFromTriplets(static_cast<int>(weights.rows()), static_cast<int>(weights.cols()),
                             out);
}

WeightMatrix PinFeatures(const WeightMatrix& weights, const std::vector<int>& feature_vertices) {
  std::vector<int> feature_of(weights.rows(), -1);
  for (size_t f = 0; f < feature_vertices.size(); ++f) feature_of[feature_vertices[f]] = f;
  std::vector<WeightTriplet> out;
  out.reserve(weights.nonZeros());
  for (int r = 0; r < weights.outerSize(); ++r) {
    if (feature_of[r] >= 0) {
      out.emplace_back(r, feature_of[r], 1.0);
      continue;
    }
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it)
      out.emplace_back(r, static_cast<int>(it.col()), it.value());
  }
  return WeightsFromTriplets(static_cast<int>(weights.rows()), static_cast<int>(weights.cols()),
                             out);
}

InfluenceStats ComputeInfluenceStats(const WeightMatrix& weights) {
  InfluenceStats s;
  long long total = 0;
  int rows = 0;
  for (int r = 0; r < weights.outerSize(); ++r) {
    int n = 0;
    double sum = 0.0;
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it) {
      ++n;
      sum += it.value();
      s.min_weight = std::min(s.min_weight, it.value());
    }
    if (n == 0) {
      ++s.empty_rows;
      continue;
    }
    ++rows;
    total += n;
    s.max = std::max(s.max, n);
    s.max_row_sum_error = std::max(s.max_row_sum_error, std::abs(sum - 1.0));
  }
  s.mean = rows ? static_cast<double>(total) / rows : 0.0;
  return s;
}

}  // namespace facerig
