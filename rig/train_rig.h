// Training a rig on the actor's range of motion (`fit --train`): shapes in the rig's topology
// (the rest mesh deformed to each expression, mm, the rig's frame), per vertex the weights on
// the rig's own support (at most 8 features) refitted to reproduce the shapes' displacements
// from their features' displacements, regularised toward the geometric weights w0:
//   min_w sum_s |d_v,s - D_s^T w|^2 + lambda_v |w - w0|^2   subject to sum(w) = 1,
//   lambda_v = strength * trace(sum_s D_s D_s^T) / k   (k = support size),
// solved in closed form per vertex (KKT). The strength is chosen by K-fold cross-validation
// over the shapes (left/right pairs in one fold, rig/pair_folds.h) on the held-out mean error.
// Derivation and measurements: docs/method/rig.md.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "rig/evaluate.h"
#include "rig/rig.h"

namespace facerig {

struct TrainOptions {
  static constexpr int kDefaultFolds = 5;
  static constexpr int kMaxInfluences = 8;
  /// Cross-validation folds (capped at the number of shape groups), >= 2.
  int folds = kDefaultFolds;
  /// Strengths tried (dimensionless, see above), each > 0, ascending (ties go to the larger);
  /// the default: 1e-4 .. 1e2 in half-decades.
  std::vector<double> strengths = DefaultStrengths();
  static std::vector<double> DefaultStrengths();
  /// When every weight of the rig is >= 0 (it exports as a glTF skin), keep the trained ones
  /// >= 0 too (an active-set descent on the same objective, see ConstrainedRidge).
  bool keep_nonnegative = true;
  bool Check() const;
};

struct TrainFold {
  std::vector<std::string> shapes;
  /// Held-out errors (mm) of the rig trained on the other folds, and of the untrained rig.
  ErrorStats trained, untrained;
};

struct TrainResult {
  /// The rig's weights refitted on all shapes at the chosen strength (same support).
  WeightMatrix weights;
  int shapes = 0;
  double strength = 0.0;
  /// Held-out errors pooled over every fold (each shape held out once), trained / untrained.
  ErrorStats cv_trained, cv_untrained;
  std::vector<TrainFold> folds;
  /// Held-out mean error (mm) at each strength tried.
  std::vector<std::pair<double, double>> curve;
  int negative_weights = 0;
  /// Whether the weights were kept >= 0 (TrainOptions::keep_nonnegative and a non-negative rig).
  bool nonnegative = false;
};

/// Cross-validates and trains. `shapes` are #V by 3 positions (mm) in the rig's topology,
/// `names` their names (for the folds); errors over EvaluationMask(rig, region). Throws
/// InvalidInput on bad options, fewer than 2 shapes, a shape of another vertex count,
/// non-finite positions, or a rig with more than 8 influences per vertex.
TrainResult TrainRig(const Rig& rig, const std::vector<RowMatrixX3d>& shapes,
                     const std::vector<std::string>& names, const TrainOptions& options = {},
                     const std::vector<bool>& region = {});

/// The rig's "train" report: {"shapes","folds","strength","cv_mean_mm","cv_p95_mm",
/// "untrained_cv_mean_mm","untrained_cv_p95_mm","negative_weights","nonnegative"}.
nlohmann::json TrainSummaryJson(const TrainResult& result);
/// The cross-validation in full (`facerig eval --train`): per fold and pooled, trained and
/// untrained, and the strength curve.
nlohmann::json TrainReportJson(const TrainResult& result);

/// Replaces the rig's weights by the trained ones, adds "train" to its report and updates the
/// report's "influences" to the trained weights.
void ApplyTraining(const TrainResult& result, Rig* rig);

}  // namespace facerig
