// Dense non-rigid registration of a source surface onto a target surface: optimal-step
// non-rigid ICP (after Amberg et al. 2007) on a per-vertex displacement field. Each step
// minimises, over the source vertex positions X (n by 3),
//   sum_i w_i |x_i - p_i|^2                         closest target points (source -> target)
// + sum_t g |sum_b beta_tb x_b - t|^2               target vertices -> closest source point
// + alpha sum_(i,j) |(x_i - x_j) - (x0_i - x0_j)|^2 membrane on the displacement from X0
// + lambda sum_l |x_(v_l) - q_l|^2                  landmark pairs
// with one sparse Cholesky factorisation per step (the pattern is analysed once); the
// stiffness alpha is annealed from stiff to soft. Correspondences are rejected by distance,
// normal angle, and when they fall on the other surface's border (an opening or the cut
// edge), so a lip never matches across the mouth and the source never slides off an edge.
// The same call registers a template onto a new character (`correspond`) and onto each
// captured frame (the tracker: start from the previous frame's result, per-vertex weights).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "core/mesh.h"

namespace facerig {

/// A source vertex that must land on a target point (target frame).
struct RegisterLandmark {
  int source_vertex = -1;
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
};

struct RegisterOptions {
  /// Stiffness annealing: alpha goes geometrically from stiffness_start to stiffness_end
  /// over stiffness_steps steps, iterations_per_step closest-point rounds each.
  double stiffness_start = 50.0;
  double stiffness_end = 0.5;
  int stiffness_steps = 6;
  int iterations_per_step = 3;
  /// Share of the closest-point pull along the target surface (1 = point-to-point, 0 =
  /// point-to-plane: only the normal component pulls, the membrane places vertices along the
  /// surface).
  double tangential_weight = 1.0;
  /// Landmark weight (relative to one closest-point pair of weight 1).
  double landmark_weight = 10.0;
  /// Weight of each target vertex's pull on its closest source point (0 = one-directional).
  double symmetric_weight = 1.0;
  /// A correspondence farther than this (target units) is rejected ...
  double max_distance = 10.0;
  /// ... or where the two normals differ by more than this.
  double max_normal_angle_deg = 60.0;
  /// Reject correspondences that land on the other surface's border (an interior vertex never
  /// matches an opening or the cut edge) ...
  bool reject_border = true;
  /// ... except a border vertex onto the other's border: cut edges and openings match each
  /// other, so the source reaches as far as the target does (chin, neck, ears).
  bool match_borders = true;
  /// The target's faces wind the other way round (normals inward): normals are compared
  /// reversed.
  bool target_winding_reversed = false;
  bool Check() const;
};

/// Why a source vertex's final correspondence was rejected.
enum class RegisterReject : unsigned char { kNone, kDistance, kNormal, kBorder };

struct Registration {
  /// Registered source vertex positions (n by 3, target frame).
  RowMatrixX3d V;
  /// Per source vertex: distance from the registered position to the target surface, and
  /// whether the final closest-point correspondence was accepted (residual is +inf when no
  /// target surface lies within max_distance).
  Eigen::VectorXd residual;
  std::vector<bool> valid;
  std::vector<RegisterReject> reject;
  /// Per source vertex: the target face of the closest point (-1 when none) and the point.
  std::vector<int> target_face;
  RowMatrixX3d target_point;
  /// Landmark RMS (target units) after the registration, and the number of solves run.
  double landmark_rms = 0.0;
  int solves = 0;
};

/// Registers `source` (already roughly aligned with `target`, in the target's frame) onto
/// `target`. `vertex_weights` (empty or one per source vertex, >= 0) scales each source
/// vertex's closest-point term (0 = that vertex follows the membrane only). Throws
/// InvalidInput on bad options, meshes, landmark indices or weights; SolverError if the
/// system cannot be factorised.
Registration RegisterNonRigid(const Mesh& source, const Mesh& target,
                              const std::vector<RegisterLandmark>& landmarks,
                              const std::vector<double>& vertex_weights,
                              const RegisterOptions& options = {});

}  // namespace facerig
