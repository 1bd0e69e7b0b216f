// The rig's weights: a sparse #V by #F matrix, row v = influences of the features on vertex v,
// so that displacement(v) = sum_f W(v, f) * displacement(f) (eq. 6).
#pragma once

#include <Eigen/SparseCore>
#include <vector>

namespace facerig {

using WeightMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;
using WeightTriplet = Eigen::Triplet<double, int>;

/// Builds #rows by #cols from triplets (duplicates summed, exact zeros dropped).
WeightMatrix WeightsFromTriplets(int rows, int cols, const std::vector<WeightTriplet>& triplets);

/// Drops entries with |w| < threshold * (largest |w| of the row) and rescales each non-empty row
/// to sum to one (so that a rigid translation is reproduced exactly).
WeightMatrix PruneAndNormalize(const WeightMatrix& weights, double threshold);

/// Replaces the rows of feature vertices by the unit row of their own feature
/// (`feature_vertices[f]` is the vertex of column f).
WeightMatrix PinFeatures(const WeightMatrix& weights, const std::vector<int>& feature_vertices);

struct InfluenceStats {
  /// Non-zero weights per non-empty row: mean and maximum; rows with no weight.
  double mean = 0.0;
  int max = 0;
  int empty_rows = 0;
  /// Largest |sum of row - 1| over non-empty rows.
  double max_row_sum_error = 0.0;
  /// Most negative weight.
  double min_weight = 0.0;
};
InfluenceStats ComputeInfluenceStats(const WeightMatrix& weights);

}  // namespace facerig
