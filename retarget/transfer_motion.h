// Stage `retarget`: drive the target's rig with the actor's feature motion.
//
// Transfer (eq. 6 states of the target rig, #Ft by 3 feature displacements per frame):
//   direct: d_target = R d_actor  (R = rotation of the actor->target similarity: the actor's
//           displacements unchanged in size, only re-expressed in the target's orientation);
//   local:  d_target = M_k d_actor (M_k = 3 by 3 local map of the correspondence at the
//           feature, so a small-mouthed character gets a smaller mouth motion). M_k is, by
//           LocalFrame:
//     kSmoothSimilarity (default): s_k R_k, a similarity of the feature's neighbourhood (the
//       `neighbours` nearest placed actor features, actor rest -> target rest): R_k the
//       least-squares rotation, s_k the symmetric (RMS spread ratio) scale, replaced by the
//       median of the neighbours' scales and clamped to [s_g / max_scale_ratio, s_g *
//       max_scale_ratio] with s_g the same scale over all placed features. No shear or
//       anisotropic stretch, so closely spaced landmarks on one face that are not on the other
//       cannot blow a displacement up;
//     kNeighbourSimilarity: the neighbourhood's least-squares similarity (Umeyama, scale
//       included), unsmoothed and unclamped;
//     kWarpJacobian: the Jacobian of the actor->target warp at the feature (the full 3 by 3:
//       shear and anisotropic stretch included; spikes where the warp stretches).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/mesh.h"
#include "landmarks/features_io.h"
#include "retarget/correspond.h"
#include "retarget/motion_io.h"
#include "rig/rig.h"

namespace facerig {

/// FeatureMotion from a sequence of actor meshes of the actor neutral's topology: reads only the
/// feature vertices. Throws InvalidInput if a mesh's vertex count differs from
/// `actor_features.mesh_vertices` (or, when that is 0, from the largest feature vertex) or the
/// names and meshes differ in count.
FeatureMotion MotionFromMeshes(const Features& actor_features, const std::vector<Mesh>& meshes,
                        const std::vector<std::string>& names);

enum class TransferMode { kDirect, kLocal };
/// "direct" / "local"; throws InvalidInput otherwise.
TransferMode ParseTransferMode(const std::string& name);
std::string TransferModeName(TransferMode mode);
enum class LocalFrame { kSmoothSimilarity, kNeighbourSimilarity, kWarpJacobian };
/// kSmoothSimilarity's scale estimate: the symmetric RMS spread ratio sqrt(sum |y - mean y|^2 /
/// sum |x - mean x|^2) (what the default uses; symmetric: the inverse map gets the inverse
/// scale), or the least-squares (Umeyama) scale, which shrinks with the residual of the fit (on
/// the ICT identity pair the landmark similarity's is 0.97 where the bounding boxes differ by
/// 0.7%, with a 3.4 mm RMS).
enum class SimilarityScale { kSpreadRatio, kLeastSquares };

struct TransferOptions {
  TransferMode mode = TransferMode::kLocal;
  LocalFrame local_frame = LocalFrame::kSmoothSimilarity;
  /// kSmoothSimilarity / kNeighbourSimilarity: number of nearest placed actor features (by
  /// rest distance, the feature itself included) a neighbourhood fit uses, and over which
  /// kSmoothSimilarity takes the median scale.
  int neighbours = 20;
  /// kSmoothSimilarity: the scale stays within [s_g / r, s_g * r] (r >= 1; 1 = the global
  /// scale everywhere).
  double max_scale_ratio = 1.25;
  SimilarityScale scale = SimilarityScale::kSpreadRatio;
  /// kSmoothSimilarity: the rotation of each neighbourhood (true) or the actor->target
  /// similarity's (false, default: neighbourhood rotations are noisy; on ICT they raise the
  /// pooled mean error from 0.126 to 0.151 mm).
  bool local_rotation = false;
  bool Check() const;
};

/// Per target feature (in the target rig's feature order): the actor feature it copies and
/// the 3 by 3 map applied to its displacement.
struct FeatureTransfer {
  std::vector<int> actor_index;
  std::vector<Eigen::Matrix3d> maps;
  /// Target rig features without an actor counterpart (kept still), by rig feature index.
  std::vector<int> unmatched;
  int num_target_features() const { return static_cast<int>(actor_index.size()); }
  /// #Ft by 3 target displacements from #Fa by 3 actor displacements.
  RowMatrixX3d Apply(const RowMatrixX3d& actor_displacements) const;
};

/// Builds the transfer for `target_rig` (its feature_ids are matched to actor feature ids).
/// Throws InvalidInput on bad options or when no rig feature has an actor counterpart.
FeatureTransfer BuildFeatureTransfer(const Correspondence& correspondence, const Mesh& actor,
                                     const Features& actor_features, const Rig& target_rig,
                                     const TransferOptions& options = {});

/// #Fa by 3 actor displacements of every frame (positions minus actor neutral positions).
/// FeatureMotion columns follow motion.ids when given (matched to actor ids), else actor order.
/// Throws InvalidInput on a feature count or id mismatch.
std::vector<RowMatrixX3d> ActorDisplacements(const FeatureMotion& motion, const Features& actor_features);

/// The retargeted target meshes' vertex positions per frame (#Vt by 3, eq. 6) and the
/// target feature displacements they come from.
struct RetargetResult {
  std::vector<RowMatrixX3d> feature_displacements;
  std::vector<std::string> frame_names;
};
RetargetResult RetargetMotion(const FeatureTransfer& transfer, const FeatureMotion& motion,
                              const Features& actor_features);

}  // namespace facerig
