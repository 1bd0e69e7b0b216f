// The non-rigid step of tracking with the rig as the deformation model: the unknowns are the
// feature displacements D (#F by 3, rig frame), eq. (6) maps them to every vertex,
//   x_i = rest_i + sum_k W_ik d_k,
// and D minimises
//   sum_i w_i (x_i - q_i)^T (n_i n_i^T + point_weight I) (x_i - q_i)   point-to-plane to the frame
// + membrane sum_(a,b) |d_a - d_b|^2                                    segmentation-mesh edges
// + sum_i a_i |x_i - rest_i|^2                                         anchors (stable region)
// + sum_l u_l |x_(v_l) - p_l|^2                                         landmark pulls
// + rest |D|^2 + temporal |D - D_previous|^2
// (q_i, n_i: the frame's closest point and normal, mapped into the rig's frame; a_i: the
// anchor weight of vertex i, which keeps the regions that move least with expression at rest
// so that the head pose, not the features, explains their motion). The normal
// equations' sparsity pattern (3 by 3 blocks of features that share a vertex or an edge) is
// built and analysed once per rig; each solve only refills the values and factorises.
#pragma once

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <array>
#include <memory>
#include <vector>

#include "rig/rig.h"

namespace facerig {

struct FeatureSolveOptions {
  /// Share of the point-to-point distance added to the point-to-plane one, in [0, 1].
  double point_weight = 0.1;
  /// Weight of each segmentation edge's |d_a - d_b|^2, relative to one vertex's term (>= 0).
  double membrane_weight = 0.5;
  /// Weight of |d_k|^2 per feature (>= 0): ties unseen features to the rest shape.
  double rest_weight = 0.01;
  bool Check() const;
};

/// Per rig vertex: its target point and unit normal in the rig's frame, and a weight (0: no
/// correspondence).
struct VertexTargets {
  RowMatrixX3d point, normal;
  Eigen::VectorXd weight;
  /// Point-to-point pulls (landmarks found on the frame): vertex, point (rig frame), weight.
  struct Pull {
    int vertex;
    Eigen::Vector3d point;
    double weight;
  };
  std::vector<Pull> pulls;
};

class FeatureSolver {
 public:
  /// Keeps a reference to `rig` (must outlive the solver). `anchor`: empty, or #V weights
  /// (>= 0) of |x_i - rest_i|^2. Throws InvalidInput on bad options or anchors.
  FeatureSolver(const Rig& rig, const FeatureSolveOptions& options,
                std::vector<double> anchor = {});
  ~FeatureSolver();
  /// Displacements minimising the energy above; `previous` (nullptr = none) with weight
  /// `temporal` (>= 0). Throws SolverError when the system cannot be factorised.
  RowMatrixX3d Solve(const VertexTargets& targets, const RowMatrixX3d* previous,
                     double temporal) const;

 private:
  struct Block {
    int row, col;  // feature indices
  };
  const Rig& rig_;
  FeatureSolveOptions options_;
  /// Unique blocks, the value offset of each block column's first entry (3 per block), and
  /// per weight pair of each vertex the block id (row-major over the vertex's support).
  std::vector<Block> blocks_;
  std::vector<std::array<int, 3>> block_offset_;
  std::vector<int> vertex_pair_start_, pair_block_;
  std::vector<int> diagonal_block_;
  std::vector<double> anchor_;
  std::vector<std::pair<int, int>> edges_;
  std::vector<int> edge_blocks_;  // 2 per edge: (a,b) and (b,a)
  Eigen::SparseMatrix<double> pattern_;
  std::unique_ptr<Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>>> solver_;
};

}  // namespace facerig
