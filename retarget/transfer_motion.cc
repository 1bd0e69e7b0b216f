#include "retarget/transfer_motion.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numeric>
#include <unordered_map>

#include "core/atomic_file.h"
#include "core/errors.h"

namespace facerig {

FeatureMotion MotionFromMeshes(const Features& actor_features, const std::vector<Mesh>& meshes,
                        const std::vector<std::string>& names) {
  if (meshes.size() != names.size())
    throw InvalidInput("motion meshes and names differ in count, MotionFromMeshes");
  int expected = actor_features.mesh_vertices;
  int max_vertex = -1;
  for (const Feature& f : actor_features.items) max_vertex = std::max(max_vertex, f.vertex);
  FeatureMotion m;
  for (const Feature& f : actor_features.items) m.ids.push_back(f.id);
  for (size_t i = 0; i < meshes.size(); ++i) {
    const int nv = meshes[i].num_vertices();
    if ((expected > 0 && nv != expected) || (expected <= 0 && nv <= max_vertex))
      throw InvalidInput("motion mesh \"" + names[i] + "\" has " + std::to_string(nv) +
                         " vertices, the actor neutral has " +
                         std::to_string(expected > 0 ? expected : max_vertex + 1) +
                         ", MotionFromMeshes; give meshes with the actor neutral's topology");
    RowMatrixX3d P(actor_features.size(), 3);
    for (int k = 0; k < actor_features.size(); ++k)
      P.row(k) = meshes[i].V.row(actor_features.items[k].vertex);
    m.frames.push_back(std::move(P));
    m.frame_names.push_back(names[i]);
  }
  ValidateMotion(m, "MotionFromMeshes");
  return m;
}

// ---------------------------------------------------------------------------------------
// Transfer

TransferMode ParseTransferMode(const std::string& name) {
  if (name == "direct") return TransferMode::kDirect;
  if (name == "local") return TransferMode::kLocal;
  throw InvalidInput("unknown transfer mode \"" + name + "\", --transfer; use direct or local");
}

std::string TransferModeName(TransferMode mode) {
  return mode == TransferMode::kDirect ? "direct" : "local";
}

bool TransferOptions::Check() const { return neighbours >= 4 && neighbours <= 1000; }

RowMatrixX3d FeatureTransfer::Apply(const RowMatrixX3d& a) const {
  RowMatrixX3d out = RowMatrixX3d::Zero(num_target_features(), 3);
  for (int k = 0; k < num_target_features(); ++k) {
    const int i = actor_index[k];
    if (i < 0) continue;
    if (i >= a.rows())
      throw InvalidInput("actor displacements have " + std::to_string(a.rows()) +
                         " rows, the transfer needs " + std::to_string(i + 1) +
                         ", FeatureTransfer::Apply");
    out.row(k) = (maps[k] * a.row(i).transpose()).transpose();
  }
  return out;
}

FeatureTransfer BuildFeatureTransfer(const Correspondence& c, const Mesh& actor,
                                     const Features& actor_features, const Rig& target_rig,
                                     const TransferOptions& options) {
  if (!options.Check())
    throw InvalidInput("transfer options out of range, BuildFeatureTransfer; neighbours 4..1000");
  ValidateFeatures(actor_features, actor, "actor features");
  std::unordered_map<int, int> actor_by_id;
  for (int k = 0; k < actor_features.size(); ++k) actor_by_id[actor_features.items[k].id] = k;
  // Target positions of the placed features, by actor index (for the neighbourhood fit).
  std::unordered_map<int, int> placed_by_actor;
  for (size_t i = 0; i < c.actor_index.size(); ++i) placed_by_actor[c.actor_index[i]] = i;

  FeatureTransfer t;
  const Eigen::Matrix3d R = c.similarity.rotation;
  int matched = 0;
  for (int k = 0; k < target_rig.num_features(); ++k) {
    const int id = target_rig.feature_ids.at(k);
    const auto it = actor_by_id.find(id);
    if (it == actor_by_id.end()) {
      t.actor_index.push_back(-1);
      t.maps.push_back(Eigen::Matrix3d::Zero());
      t.unmatched.push_back(k);
      continue;
    }
    ++matched;
    const int ai = it->second;
    const Eigen::Vector3d x = actor.V.row(actor_features.items[ai].vertex);
    Eigen::Matrix3d M = R;
    if (options.mode == TransferMode::kLocal) {
      if (options.local_frame == LocalFrame::kWarpJacobian) {
        M = c.MapJacobian(x);
      } else {
        // Similarity of the neighbourhood: actor rest features -> target rig rest features.
        std::vector<std::pair<double, int>> near;
        for (const auto& [a_idx, p_idx] : placed_by_actor) {
          const Eigen::Vector3d y = actor.V.row(actor_features.items[a_idx].vertex);
          near.emplace_back((y - x).squaredNorm(), a_idx);
        }
        const int kn = std::min<int>(options.neighbours, near.size());
        std::partial_sort(near.begin(), near.begin() + kn, near.end());
        if (kn < 4) {
          M = c.MapJacobian(x);
        } else {
          Eigen::Matrix3Xd S(3, kn), D(3, kn);
          for (int j = 0; j < kn; ++j) {
            const int a_idx = near[j].second;
            S.col(j) = actor.V.row(actor_features.items[a_idx].vertex).transpose();
            D.col(j) = c.target_features.items[placed_by_actor[a_idx]].position;
          }
          const Eigen::Matrix4d T = Eigen::umeyama(S, D, true);
          M = T.topLeftCorner<3, 3>();
        }
      }
    }
    if (!M.allFinite()) M = R;
    t.actor_index.push_back(ai);
    t.maps.push_back(M);
  }
  if (matched == 0)
    throw InvalidInput(
        "no target rig feature id matches an actor feature id, "
        "BuildFeatureTransfer; fit the target rig with the corresponded features");
  return t;
}

std::vector<RowMatrixX3d> ActorDisplacements(const FeatureMotion& motion, const Features& actor_features) {
  ValidateMotion(motion, "motion");
  const int na = actor_features.size();
  // Column of each actor feature in the motion.
  std::vector<int> column(na);
  if (motion.ids.empty()) {
    if (motion.num_features() != na)
      throw InvalidInput("motion has " + std::to_string(motion.num_features()) +
                         " features, the actor has " + std::to_string(na) +
                         ", ActorDisplacements; give the actor's motion");
    std::iota(column.begin(), column.end(), 0);
  } else {
    std::unordered_map<int, int> col_by_id;
    for (size_t i = 0; i < motion.ids.size(); ++i) col_by_id[motion.ids[i]] = i;
    for (int k = 0; k < na; ++k) {
      const auto it = col_by_id.find(actor_features.items[k].id);
      if (it == col_by_id.end())
        throw InvalidInput("motion lacks actor feature id " +
                           std::to_string(actor_features.items[k].id) +
                           ", ActorDisplacements; give the actor's motion");
      column[k] = it->second;
    }
  }
  const RowMatrixX3d rest = actor_features.positions();
  std::vector<RowMatrixX3d> out;
  for (const RowMatrixX3d& P : motion.frames) {
    RowMatrixX3d d(na, 3);
    for (int k = 0; k < na; ++k) d.row(k) = P.row(column[k]) - rest.row(k);
    out.push_back(std::move(d));
  }
  return out;
}

RetargetResult RetargetMotion(const FeatureTransfer& transfer, const FeatureMotion& motion,
                              const Features& actor_features) {
  RetargetResult r;
  for (const RowMatrixX3d& d : ActorDisplacements(motion, actor_features))
    r.feature_displacements.push_back(transfer.Apply(d));
  r.frame_names = motion.frame_names;
  return r;
}

}  // namespace facerig
