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

bool TransferOptions::Check() const {
  return neighbours >= 4 && neighbours <= 1000 && std::isfinite(max_scale_ratio) &&
         max_scale_ratio >= 1.0 && max_scale_ratio <= 100.0;
}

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

namespace {

// The placed features' rest positions on both faces (actor frame / target frame), and the
// neighbourhood fits of the local frames.
struct PlacedFeatures {
  std::vector<Eigen::Vector3d> actor, target;
  int size() const { return static_cast<int>(actor.size()); }

  // Indices of the `k` placed features nearest to x (actor frame), nearest first.
  std::vector<int> Nearest(const Eigen::Vector3d& x, int k) const {
    std::vector<std::pair<double, int>> d(actor.size());
    for (size_t j = 0; j < actor.size(); ++j) d[j] = {(actor[j] - x).squaredNorm(), static_cast<int>(j)};
    k = std::min<int>(k, d.size());
    std::partial_sort(d.begin(), d.begin() + k, d.end());
    std::vector<int> out(k);
    for (int j = 0; j < k; ++j) out[j] = d[j].second;
    return out;
  }

  // Similarity of the placed features `idx` (actor -> target): rotation and scale.
  // False when the neighbourhood is too small or degenerate.
  bool Fit(const std::vector<int>& idx, SimilarityScale how, Eigen::Matrix3d* rotation,
           double* scale) const {
    const int n = static_cast<int>(idx.size());
    if (n < 4) return false;
    Eigen::Matrix3Xd S(3, n), D(3, n);
    for (int j = 0; j < n; ++j) S.col(j) = actor[idx[j]], D.col(j) = target[idx[j]];
    const Eigen::Vector3d ms = S.rowwise().mean(), md = D.rowwise().mean();
    const double vs = (S.colwise() - ms).squaredNorm(), vd = (D.colwise() - md).squaredNorm();
    if (!(vs > 0) || !(vd > 0)) return false;
    const Eigen::Matrix4d T = Eigen::umeyama(S, D, how == SimilarityScale::kLeastSquares);
    const Eigen::Matrix3d A = T.topLeftCorner<3, 3>();
    if (!A.allFinite()) return false;
    if (how == SimilarityScale::kLeastSquares) {
      *scale = std::cbrt(A.determinant());
      *rotation = A / *scale;
    } else {
      *scale = std::sqrt(vd / vs);
      *rotation = A;
    }
    return std::isfinite(*scale) && *scale > 0 && rotation->allFinite();
  }
};

}  // namespace

FeatureTransfer BuildFeatureTransfer(const Correspondence& c, const Mesh& actor,
                                     const Features& actor_features, const Rig& target_rig,
                                     const TransferOptions& options) {
  if (!options.Check())
    throw InvalidInput(
        "transfer options out of range, BuildFeatureTransfer; neighbours 4..1000, "
        "max_scale_ratio 1..100");
  ValidateFeatures(actor_features, actor, "actor features");
  std::unordered_map<int, int> actor_by_id;
  for (int k = 0; k < actor_features.size(); ++k) actor_by_id[actor_features.items[k].id] = k;
  // Rest positions of the placed features on both faces (for the neighbourhood fits).
  PlacedFeatures placed;
  std::unordered_map<int, int> placed_by_actor;  // actor index -> placed index
  for (size_t i = 0; i < c.actor_index.size() && i < c.target_features.items.size(); ++i) {
    const int ai = c.actor_index[i];
    if (ai < 0 || ai >= actor_features.size()) continue;
    placed_by_actor[ai] = placed.size();
    placed.actor.push_back(actor.V.row(actor_features.items[ai].vertex).transpose());
    placed.target.push_back(c.target_features.items[i].position);
  }
  const Eigen::Matrix3d R = c.similarity.rotation;
  const bool local = options.mode == TransferMode::kLocal;
  const bool smooth = local && options.local_frame == LocalFrame::kSmoothSimilarity;

  // kSmoothSimilarity: the global scale and every placed feature's neighbourhood scale.
  double global_scale = c.similarity.scale;
  std::vector<double> placed_scale;
  std::vector<Eigen::Matrix3d> placed_rotation;
  if (smooth) {
    std::vector<int> all(placed.size());
    std::iota(all.begin(), all.end(), 0);
    Eigen::Matrix3d Rg;
    double sg = 0;
    if (placed.Fit(all, options.scale, &Rg, &sg)) global_scale = sg;
    placed_scale.assign(placed.size(), global_scale);
    placed_rotation.assign(placed.size(), R);
    for (int j = 0; j < placed.size(); ++j) {
      Eigen::Matrix3d Rj;
      double sj = 0;
      if (placed.Fit(placed.Nearest(placed.actor[j], options.neighbours), options.scale, &Rj, &sj))
        placed_scale[j] = sj, placed_rotation[j] = Rj;
    }
  }

  FeatureTransfer t;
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
    if (local && options.local_frame == LocalFrame::kWarpJacobian) {
      M = c.MapJacobian(x);
    } else if (local && options.local_frame == LocalFrame::kNeighbourSimilarity) {
      // Least-squares similarity of the neighbourhood: actor rest -> target rest features.
      Eigen::Matrix3d Rk;
      double sk = 0;
      if (placed.Fit(placed.Nearest(x, options.neighbours), SimilarityScale::kLeastSquares, &Rk,
                     &sk))
        M = sk * Rk;
      else
        M = c.MapJacobian(x);
    } else if (smooth) {
      const std::vector<int> near = placed.Nearest(x, options.neighbours);
      // Rotation: the feature's own neighbourhood (x's fit when x is not a placed feature).
      Eigen::Matrix3d Rk = R;
      if (options.local_rotation) {
        const auto p = placed_by_actor.find(ai);
        double unused = 0;
        if (p != placed_by_actor.end()) Rk = placed_rotation[p->second];
        else if (!placed.Fit(near, options.scale, &Rk, &unused)) Rk = R;
      }
      // Scale: median of the neighbourhood scales (log-symmetric), clamped about the global.
      std::vector<double> ls;
      for (int j : near) ls.push_back(std::log(placed_scale[j]));
      double sk = global_scale;
      if (!ls.empty()) {
        std::sort(ls.begin(), ls.end());
        const size_t m = ls.size() / 2;
        sk = std::exp(ls.size() % 2 ? ls[m] : 0.5 * (ls[m - 1] + ls[m]));
      }
      sk = std::clamp(sk, global_scale / options.max_scale_ratio,
                      global_scale * options.max_scale_ratio);
      M = sk * Rk;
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
