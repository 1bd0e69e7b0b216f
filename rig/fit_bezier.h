// The paper's reconstruction basis ("Feature points as a basis for reconstruction"):
// eq. (1)-(3) parameterise each vertex over its segment, a quadratic (or cubic) Bézier
// triangle per segment is fitted to the neutral vertices by nonlinear least squares (Ceres),
// and eq. (5) replaces every free control point by features so that each vertex ends up with
// weights over at most six features (quadratic and cubic alike).
// docs/method/rig-segmentation.md derives the exact reading of eq. (5) implemented here.
#pragma once

#include <ceres/ceres.h>

#include <array>
#include <utility>
#include <vector>

#include "core/mesh.h"
#include "rig/segment.h"
#include "rig/segment_by_planes.h"
#include "rig/weight_matrix.h"

namespace facerig {

/// A vertex's segment and its barycentrics (a, b, c) of eq. (3), a + b + c = 1.
struct VertexParameter {
  int segment = -1;
  Eigen::Vector3d bary = Eigen::Vector3d::Zero();
  /// Seam blend (docs/method/rig-segmentation.md): a vertex near side k of its segment (chord
  /// coordinates t_i, t_j > 0 and opposite coordinate t_o < h = t_i t_j / (t_i + t_j)) that has a
  /// neighbour across that side: the neighbour, the vertex's barycentrics there and in its own
  /// segment (not clamped), and s = t_o / h (1: the band's inner edge, 0: the chord, < 0: past
  /// it). blend_segment -1: no blend.
  int blend_segment = -1;
  Eigen::Vector3d own_bary = Eigen::Vector3d::Zero();
  Eigen::Vector3d blend_bary = Eigen::Vector3d::Zero();
  double blend_s = 1.0;
};

/// Eq. (1)-(3) for every vertex with a segment. `corners` #F by 3 feature positions (mm).
std::vector<VertexParameter> ParameterizeVertices(const Mesh& mesh, const RowMatrixX3d& corners,
                                                  const Segmentation& segmentation,
                                                  const std::vector<SegmentPlanes>& planes);

struct BezierFitOptions {
  /// 2: quadratic Bézier triangle (eq. 4, the paper); 3: cubic.
  int degree = 2;
  /// Huber scale (mm) of the data residuals; 0 = plain least squares. Makes the fit robust to
  /// vertices the segmentation put on the wrong side of a fold.
  double huber_mm = 1.0;
  /// Weight (relative to one vertex) of the pull of each free control point towards its
  /// flat-patch position; keeps control points of edges without data defined.
  double prior_weight = 1e-2;
  /// Eq. (5) substitution: Tikhonov weight (relative, dimensionless) pulling the affine
  /// coordinates of a control point towards their flat-patch values
  /// (see docs/method/rig-segmentation.md).
  double substitution_regularization = 1.0;
  /// Eq. (5) substitution prior of an interior edge's control points: the flat-patch
  /// coefficients plus t * (1, 1, -1, -1) over (alpha, beta, gamma, delta). t = 0 (the paper:
  /// the fit alone bends the patch) is linear interpolation where the fit is flat; t = 1/2 is
  /// the rule that reproduces isotropic quadratics on a symmetric diamond
  /// (docs/method/rig-segmentation.md).
  double edge_prior_curvature = 0.0;
  /// Seam blend width beta in (0, 1] (0 = off): within |s| < beta of a shared side (see
  /// VertexParameter) the weights are psi W_own + (1 - psi) W_neighbour, psi = 1/2 + (3 r -
  /// r^3) / 4 with r = s / beta, so they are smooth across the side; at most 8 influences.
  double seam_blend = 0.0;
  int max_iterations = 50;
  int num_threads = 1;
  bool Check() const;
};

/// The fitted surface: control points per segmentation edge (shared by the two segments of
/// the edge, so the fit uses both segments' vertices and the surface is continuous) and, for
/// the cubic, one centre point per segment.
struct BezierSurface {
  int degree = 2;
  /// #E edges as (lower, higher) feature index.
  std::vector<std::array<int, 2>> edges;
  /// #E third feature of the first / second triangle of the edge (-1: border).
  std::vector<std::array<int, 2>> edge_opposite;
  /// #S by 3 edge index of side k (corners k, k+1).
  RowMatrixX3i segment_edges;
  /// (#E * (degree - 1)) by 3: edge e's point j (j = 0 nearest the lower feature), row
  /// e * (degree - 1) + j (mm).
  RowMatrixX3d edge_points;
  /// #S by 3 centre control points (cubic only; mm).
  RowMatrixX3d center_points;
  /// BezierFitOptions::seam_blend, applied by AssembleBezierWeights().
  double seam_blend = 0.0;
  /// RMS (mm) of |S(a,b,c) - v| over the fitted vertices.
  double rms_mm = 0.0;
  int fitted_vertices = 0;
  ceres::Solver::Summary summary;
};

/// Fits the control points (eq. 4) to the vertices of every segment. Throws InvalidInput on
/// bad options, SolverError when Ceres fails.
BezierSurface FitBezierSurface(const Mesh& mesh, const RowMatrixX3d& corners,
                               const Segmentation& segmentation,
                               const std::vector<VertexParameter>& params,
                               const BezierFitOptions& options);

/// Affine coordinates w (sum w = 1) of `target` over `points`: argmin |sum w_i p_i - target|^2
/// + lambda * h^2 * |w - prior|^2, h^2 the mean squared distance of the points from their
/// centroid. lambda = 0 with four points in general position reproduces `target` exactly.
Eigen::VectorXd AffineCoordinates(const std::vector<Eigen::Vector3d>& points,
                                  const Eigen::Vector3d& target, const Eigen::VectorXd& prior,
                                  double lambda);

/// A free control point as an affine combination of features: (feature index, coefficient),
/// coefficients summing to one (eq. 5).
using BezierCombo = std::vector<std::pair<int, double>>;

/// Eq. (5) from the fitted surface: every free control point (edge points, row e*(degree-1)+j,
/// then the cubic's centre points) as the affine coordinates of its position over its edge's
/// diamond (centre: the segment's six features), see AffineCoordinates().
std::vector<BezierCombo> BezierControlCombos(const BezierSurface& surface,
                                             const RowMatrixX3d& corners,
                                             const Segmentation& segmentation, double lambda,
                                             double curvature = 0.0);

/// Eq. (4) with the control points replaced by their combinations: #V by #F weights, rows of
/// vertices without a segment empty; each row sums to one.
WeightMatrix AssembleBezierWeights(const BezierSurface& surface, const Segmentation& segmentation,
                                   const std::vector<VertexParameter>& params,
                                   const std::vector<BezierCombo>& combos, int num_features);

/// Eq. (5): weights of every parameterised vertex over the features (#V by #F, rows of
/// vertices without a segment empty). Each row sums to one.
WeightMatrix BezierWeights(const BezierSurface& surface, const RowMatrixX3d& corners,
                           const Segmentation& segmentation,
                           const std::vector<VertexParameter>& params,
                           double substitution_regularization, double edge_prior_curvature = 0.0);

}  // namespace facerig
