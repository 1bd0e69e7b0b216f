// Stage `eval`: a rig's reconstruction of ground-truth frames from their feature motion,
// errors |reconstructed - true| (mm) over the expressive region with the feature vertices
// excluded (they are exact by construction), and a heatmap colouring.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "rig/rig.h"

namespace facerig {

struct ErrorStats {
  std::string name;
  int count = 0;
  double rms_mm = 0.0, mean_mm = 0.0, p95_mm = 0.0, max_mm = 0.0;
  /// Vertex with the largest error (-1 when count is 0).
  int max_vertex = -1;
};

/// #V per-vertex distances |a - b| (mm) of two #V by 3 position sets.
Eigen::VectorXd VertexErrors(const RowMatrixX3d& a, const RowMatrixX3d& b);

/// Statistics of `errors` over the flagged vertices (`mask` #V, empty = all).
ErrorStats SummarizeErrors(const Eigen::VectorXd& errors, const std::vector<bool>& mask);

/// Pooled statistics of several error vectors over the same mask.
ErrorStats PoolErrors(const std::vector<Eigen::VectorXd>& errors, const std::vector<bool>& mask);

/// Evaluated vertices: expressive (segment >= 0, or in `region` when given) and not features.
std::vector<bool> EvaluationMask(const Rig& rig, const std::vector<bool>& region = {});

struct EvalReport {
  std::vector<ErrorStats> frames;
  /// Pooled over every frame and evaluated vertex.
  ErrorStats summary;
  /// Frame with the largest mean error and its #V per-vertex errors (for the heatmap).
  int worst_frame = -1;
  Eigen::VectorXd worst_errors;
};

/// Reconstructs every truth mesh (same topology as the rig) from its feature vertices and
/// compares. Throws InvalidInput on a vertex-count mismatch.
EvalReport EvaluateRig(const Rig& rig, const std::vector<Mesh>& truth,
                       const std::vector<std::string>& names, const std::vector<bool>& region = {});

/// {"frames":[{"name","rms_mm","mean_mm","p95_mm","max_mm"}],"summary":{...}} (docs/pipeline.md).
nlohmann::json EvalReportToJson(const EvalReport& report);

/// #V by 3 RGB colours: 0 mm blue, max_mm and above red (a perceptual blue-cyan-yellow-red
/// ramp); vertices not in `mask` (when given) grey.
RowMatrixX3u8 HeatmapColors(const Eigen::VectorXd& errors_mm, double max_mm,
                            const std::vector<bool>& mask = {});

}  // namespace facerig
