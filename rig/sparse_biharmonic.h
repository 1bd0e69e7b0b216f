// Sparse biharmonic weights (`sparse-biharmonic`): at most 8 influences per vertex (a glTF skin),
// chosen and fitted as the best sparse approximation of the dense biharmonic interpolant.
//
// Prior: displacements d with density exp(-d^T Q d / 2), Q = K M^-1 K (cotangent stiffness K,
// lumped mass M), improper in the constants. Given the features, the dense biharmonic weights W
// are the conditional mean; the features' marginal precision is the Schur complement
// S = Q_FF - Q_Fu Q_uu^-1 Q_uF, whose pseudo-inverse C is their covariance on sum-zero
// combinations. A vertex's support: `influences` of its `candidates` largest |W| entries (backward
// elimination, then single swaps, on the kriging error); its weights w minimise
// the expected squared error of w^T d_S against d_v, which is (w - W_v)^T C (w - W_v) + const,
// subject to sum(w) = 1 (ordinary kriging). Derivation and measurements: docs/method/rig.md.
#pragma once

#include <vector>

#include "core/mesh.h"
#include "rig/weight_matrix.h"

namespace facerig {

struct SparseBiharmonicOptions {
  static constexpr int kDefaultInfluences = 8;
  static constexpr int kMaxInfluences = 8;
  /// Support size per vertex, 1..kMaxInfluences.
  int influences = kDefaultInfluences;
  /// Candidates per vertex (its largest |W_v|) the support is chosen from by backward
  /// elimination; <= influences = the largest |W_v| themselves.
  static constexpr int kDefaultCandidates = 16;
  static constexpr int kMaxCandidates = 32;
  int candidates = kDefaultCandidates;
  /// Sweeps of single swaps (support feature <-> other candidate) after the elimination.
  static constexpr int kDefaultSwapPasses = 2;
  int swap_passes = kDefaultSwapPasses;
  /// Weights >= 0 (`sparse-biharmonic-skin`: a glTF skin plays them exactly): the kriging error
  /// minimised over the candidates on the simplex (w >= 0, sum one) by a primal active set, at
  /// most `influences` of them non-zero; instead of backward elimination and swaps.
  bool nonnegative = false;
  /// Threads for the dense biharmonic solve and the per-vertex fits.
  int num_threads = 1;
  bool Check() const;
};

struct SparseBiharmonicResult {
  /// #V by #F, rows summing to one, at most `influences` entries; feature vertices get their own
  /// feature; vertices of components without a feature get empty rows.
  WeightMatrix weights;
  /// Weights below zero (glTF skins drop them, see retarget/export_gltf.h).
  int negative_weights = 0;
};

/// Throws InvalidInput on bad options, SolverError when the factorisation fails.
SparseBiharmonicResult SparseBiharmonicWeights(const Mesh& mesh,
                                               const std::vector<int>& feature_vertices,
                                               const SparseBiharmonicOptions& options = {});

}  // namespace facerig
