// Stage `retarget`: drive the target's rig with the actor's feature motion.
//
// Transfer (eq. 6 states of the target rig, #Ft by 3 feature displacements per frame):
//   direct: d_target = R d_actor  (R = rotation of the actor->target similarity: the actor's
//           displacements unchanged in size, only re-expressed in the target's orientation);
//   local:  d_target = J_k d_actor (J_k = 3 by 3 local map of the correspondence at the
//           feature: the Jacobian of the actor->target warp (LocalFrame::kWarpJacobian), or
//           the least-squares similarity of the feature's neighbourhood
//           (kNeighbourSimilarity), so a small-mouthed character gets a smaller mouth motion).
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
enum class LocalFrame { kWarpJacobian, kNeighbourSimilarity };

struct TransferOptions {
  TransferMode mode = TransferMode::kLocal;
  LocalFrame local_frame = LocalFrame::kWarpJacobian;
  /// kNeighbourSimilarity: number of nearest actor features (by rest distance) used.
  int neighbours = 12;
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
