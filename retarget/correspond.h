// Stage `correspond`: place the actor's feature points on a target character's mesh (any
// topology, resolution, units or orientation) from corresponding named landmarks.
//
// Method:
//  1. Similarity (Umeyama): target ~ s R actor + t from the landmarks both sets name.
//  2. Landmark-driven thin-plate RBF warp in 3-D (kernel phi(r) = r, plus an affine part),
//     interpolating the similarity-aligned actor landmarks onto the target landmarks
//     (as in expression cloning).
//  3. Dense non-rigid registration of the whole warped actor surface onto the target
//     (register/nonrigid_icp.h: optimal-step non-rigid ICP, both directions, landmarks),
//     unless `dense` is off (then `icp_iterations` feature-only rounds: accepted projections
//     become regularised RBF centres).
//  4. Each feature's registered position is projected onto the target surface (exact closest
//     point on the triangles). A feature is not placed when no target surface lies within
//     `max_distance`, or the registration found the target ends there ("border") or faces
//     another way ("normal"), more than `border_distance` off the surface (a target whose
//     faces wind the other way round, normals inward, is detected and compared reversed:
//     `target_winding_reversed`); the vertex is the nearest vertex of the hit
//     triangle (co-located duplicate vertices, e.g. a closed mouth slit, are disambiguated by
//     the side of the actor's surface the feature lies on), and two features never share a
//     vertex (the later one takes the next-nearest free vertex of the triangle or is dropped).
//     The warp is refitted through the landmarks and the placed features.
//
// Frames and units: the actor's positions are in the actor mesh's frame, the target's in the
// target mesh's; the warp maps actor -> target, so distances in the options are target units
// (millimetres for facerig meshes).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "register/nonrigid_icp.h"
#include "register/surface_locator.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"

namespace facerig {

/// Thin-plate RBF warp in 3-D: y = A^T [x;1] + sum_i w_i |x - c_i| (kernel phi(r) = r).
struct RbfWarp {
  /// #C by 3 centres (in the warp's input frame) and #C by 3 kernel weights.
  RowMatrixX3d centers;
  RowMatrixX3d weights;
  /// 4 by 3 affine part: rows 0..2 linear (y += x^T A.topRows(3)), row 3 translation.
  Eigen::Matrix<double, 4, 3> affine = Eigen::Matrix<double, 4, 3>::Zero();

  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const;
  /// 3 by 3 Jacobian dy/dx at x.
  Eigen::Matrix3d Jacobian(const Eigen::Vector3d& x) const;
};

/// Fits the warp through `source` -> `target` (#C by 3 each, #C >= 4 non-coplanar points).
/// `regularization` (>= 0, per centre or one value for all; 0 = exact interpolation) smooths
/// the fit (larger = closer to the affine part; units: mm of residual per unit weight). Throws
/// InvalidInput on bad shapes, SolverError if singular.
RbfWarp FitRbfWarp(const RowMatrixX3d& source, const RowMatrixX3d& target,
                   const std::vector<double>& regularization);

/// Similarity target = scale * rotation * actor + translation.
struct Similarity {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const {
    return scale * (rotation * x) + translation;
  }
};

struct CorrespondOptions {
  /// Allow a global scale in the similarity (off: rigid, e.g. when both are known in mm).
  bool allow_scale = true;
  /// RBF kernel regularisation for the landmark centres (0 = interpolate exactly).
  double landmark_regularization = 0.0;
  /// Feature-only ICP rounds after the landmark warp when `dense` is off (0 = none), and the
  /// regularisation of the ICP centres and of the placed features' centres in the warp
  /// refitted after the dense registration (larger = smoother).
  int icp_iterations = 2;
  double icp_regularization = 50.0;
  /// A feature whose warped position lies farther than this from the target surface is not
  /// placed (target units, mm).
  double max_distance = 10.0;
  /// ... or where the target normal differs from the warped actor normal by more than this.
  double max_normal_angle_deg = 75.0;
  /// At least this many landmark names must be shared (>= 4).
  int min_landmarks = 6;
  /// The target's size over the actor's (after the units) is expected within
  /// [1 / max_scale_ratio, max_scale_ratio] of expected_scale; outside, the units are wrong.
  double expected_scale = 1.0;
  double max_scale_ratio = 3.0;
  /// The landmark similarity must fit within this share of the landmarks' spread (RMS over
  /// RMS distance from their centroid); a worse fit is not a face.
  double max_similarity_rms_share = 0.25;
  /// Dense non-rigid registration of the whole warped actor surface onto the target
  /// (register/nonrigid_icp.h); features are then read off the registered surface. Off: the
  /// feature-only ICP rounds above.
  bool dense = true;
  /// Its options; Correspond sets max_distance (to the one above) and the target's winding.
  RegisterOptions registration;
  /// A feature whose registered position lands on the target's border (the target ends there)
  /// farther than this from the surface is not placed ("border"; target units, mm).
  double border_distance = 1.0;
  bool Check() const;
};

struct Correspondence {
  /// Target features: same ids as the actor's (placed ones only, in actor order), vertex =
  /// nearest target vertex of the projection, position = that vertex's position; landmark
  /// names carried over. mesh_vertices / mesh_sha256 are the target mesh's.
  Features target_features;
  /// For each target feature, the index into the actor's feature list.
  std::vector<int> actor_index;
  /// Ids of actor features that could not be placed, and why: "distance" (no target surface
  /// within max_distance), "normal" (the surface there faces another way), "border" (the
  /// registered feature lies beyond where the target's surface ends), "duplicate".
  std::vector<int> unplaced_ids;
  std::vector<std::string> unplaced_reasons;
  /// True when the target's faces wind the other way round from the actor's (normals
  /// inward): the normal test of step 4 then compares with the target normals reversed.
  /// Decided by the majority of the features whose normals clearly agree or disagree.
  bool target_winding_reversed = false;
  /// Names of the landmarks used.
  std::vector<std::string> landmark_names;
  /// The actor -> target map: warp(similarity(x)).
  Similarity similarity;
  RbfWarp warp;
  /// RMS landmark residual after the similarity alone (target units).
  double similarity_rms = 0.0;
  /// The dense registration (empty V when off): the actor's vertices on the target.
  Registration registration;
  /// Residual (distance to the target surface) over the registered vertices whose final
  /// correspondence was accepted: mean / p95, and the accepted fraction of all vertices.
  double residual_mean = 0.0, residual_p95 = 0.0, residual_valid_fraction = 0.0;
  /// Distance from each warped actor feature (placed ones) to its projection: mean / max.
  double mean_projection_distance = 0.0;
  double max_projection_distance = 0.0;
  /// Distance from the projection to the chosen vertex: mean / max.
  double mean_snap_distance = 0.0;
  double max_snap_distance = 0.0;

  /// Full actor -> target map and its 3 by 3 Jacobian (actor frame -> target frame).
  Eigen::Vector3d Map(const Eigen::Vector3d& x) const;
  Eigen::Matrix3d MapJacobian(const Eigen::Vector3d& x) const;
};

/// Places the actor's features on the target. Landmarks are matched by name (found ones
/// only). Throws InvalidInput on bad options, invalid meshes/features, fewer than
/// `min_landmarks` shared landmarks, a target whose size is off the expected scale (units), a
/// mirrored target (other handedness: the landmarks fit a reflection far better than a
/// rotation) or landmarks no similarity fits (not a face); SolverError if the warp cannot be
/// solved.
Correspondence Correspond(const Mesh& actor, const Features& actor_features,
                          const LandmarkSet& actor_landmarks, const Mesh& target,
                          const LandmarkSet& target_landmarks,
                          const CorrespondOptions& options = {});

/// Summary of a correspondence as JSON text (counts, residuals, unplaced ids) for reports.
std::string CorrespondenceReportJson(const Correspondence& c);

}  // namespace facerig
