// The rig's weights: a sparse #V by #F matrix, row v = influences of the features on vertex v,
// so that displacement(v) = sum_f W(v, f) * displacement(f) (eq. 6).
#pragma once

#include <Eigen/SparseCore>
#include <cstddef>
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

struct SkinWeightStats {
  int negative_weights = 0;     ///< negative weights dropped
  int truncated_rows = 0;       ///< rows that had more than max_influences influences
  double max_dropped_weight = 0.0;  ///< largest |weight| dropped (negative or truncated)
};

/// The weights a glTF skin of the rig applies (retarget/export_gltf.h, skin mode): per row the
/// non-negative weights, a static root joint taking 1 - their sum when positive, the
/// `max_influences` largest of those kept (the root counts as one) and renormalised to sum to
/// one. Returned without the root (its joint does not move), so eq. (6) with these weights is
/// what the exported skin plays.
WeightMatrix SkinWeights(const WeightMatrix& weights, int max_influences,
                         SkinWeightStats* stats = nullptr);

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

/// Eq. (6) in a fixed-width layout, for applying one rig to many frames (stage `reconstruct`):
/// every row is padded to `slots` (f64 weight, i32 feature offset) pairs, slots = the widest row
/// capped at kMaxSlots (padding: weight 0 on the row's last feature), so the product has no row
/// pointers and a fixed, unrolled loop per vertex, with AVX2/FMA when the CPU has them (one 4-wide
/// FMA per weight on a displacement table padded to (x, y, z, 0), vertices in pairs). Entries
/// beyond kMaxSlots in a row (rbf, biharmonic rows) go to a small overflow CSR. Weights stay f64 so
/// that rows summing to one still reproduce a translation to rounding (f32 weights would err by
/// ~1e-7 of it). bench/bench_rig.cc measures it against the CSR product and the memory roof.
struct PackedWeights {
  static constexpr int kMaxSlots = 6;
  /// Bytes of one feature in the padded displacement table (x, y, z, 0 as f64).
  static constexpr int kFeatureBytes = 4 * sizeof(double);
  /// The most features the i32 byte offsets can address.
  static constexpr int kMaxCols = 0x7fffffff / kFeatureBytes;
  int rows = 0, cols = 0, slots = 1;
  /// rows * slots, row-major.
  std::vector<double> weight;
  /// rows * slots: the slot's feature f as its byte offset kFeatureBytes * f in the padded table
  /// (precomputed, so the kernel adds it to the table's address with no multiply).
  std::vector<int> offset;
  /// Entries beyond `slots`: rows that have them, CSR over those rows (feature ids).
  std::vector<int> overflow_rows, overflow_offset, overflow_feature;
  std::vector<double> overflow_weight;
  /// Feature id of slot entry i (offset[i] / kFeatureBytes).
  int Feature(size_t i) const { return offset[i] / kFeatureBytes; }
  /// Bytes of the layout (weights, offsets, overflow).
  size_t Bytes() const;
};

/// Throws InvalidInput if `weights` has more than PackedWeights::kMaxCols columns.
PackedWeights PackWeights(const WeightMatrix& weights);

/// out (rows*3) = rest (rows*3) + W * disp (cols*3), positions row-major xyz, one thread; `disp`
/// must be finite; out must not alias rest or disp. `simd` false forces the portable loop.
void ApplyPackedWeights(const PackedWeights& w, const double* rest, const double* disp,
                        double* out, bool simd = true);

/// "avx2-fma" or "scalar": the loop ApplyPackedWeights uses on this CPU.
const char* PackedWeightsKernel();

}  // namespace facerig
