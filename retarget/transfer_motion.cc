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

// ---------------------------------------------------------------------------------------
// FeatureMotion I/O

void ValidateMotion(const FeatureMotion& motion, const std::string& where) {
  if (motion.frames.empty())
    throw InvalidInput("motion has no frames, " + where + "; give at least one frame");
  if (motion.frame_names.size() != motion.frames.size())
    throw InvalidInput("motion has " + std::to_string(motion.frames.size()) + " frames but " +
                       std::to_string(motion.frame_names.size()) + " names, " + where);
  const Eigen::Index nf = motion.frames[0].rows();
  if (nf == 0) throw InvalidInput("motion has no features, " + where);
  if (!motion.ids.empty() && static_cast<Eigen::Index>(motion.ids.size()) != nf)
    throw InvalidInput("motion lists " + std::to_string(motion.ids.size()) + " ids for " +
                       std::to_string(nf) + " features, " + where);
  for (size_t i = 0; i < motion.frames.size(); ++i) {
    if (motion.frames[i].rows() != nf)
      throw InvalidInput("motion frame " + std::to_string(i) + " has " +
                         std::to_string(motion.frames[i].rows()) + " positions, expected " +
                         std::to_string(nf) + ", " + where);
    if (!motion.frames[i].allFinite())
      throw InvalidInput("motion frame " + std::to_string(i) + " has a non-finite position, " +
                         where);
    if (motion.frame_names[i].empty())
      throw InvalidInput("motion frame " + std::to_string(i) + " has an empty name, " + where);
  }
}

std::string MotionToJsonText(const FeatureMotion& motion) {
  ValidateMotion(motion, "MotionToJsonText");
  nlohmann::json j;
  j["format"] = "facerig.motion";
  j["version"] = 1;
  j["units"] = "mm";
  j["features"] = motion.num_features();
  if (!motion.ids.empty()) j["ids"] = motion.ids;
  nlohmann::json frames = nlohmann::json::array();
  for (size_t i = 0; i < motion.frames.size(); ++i) {
    nlohmann::json pos = nlohmann::json::array();
    for (Eigen::Index r = 0; r < motion.frames[i].rows(); ++r)
      pos.push_back({motion.frames[i](r, 0), motion.frames[i](r, 1), motion.frames[i](r, 2)});
    frames.push_back({{"name", motion.frame_names[i]}, {"positions", std::move(pos)}});
  }
  j["frames"] = std::move(frames);
  return j.dump();
}

FeatureMotion MotionFromJsonText(const std::string& text, const std::string& where) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput("motion is not valid JSON (" + std::string(e.what()) + "), " + where);
  }
  try {
    if (!j.is_object() || j.value("format", "") != "facerig.motion")
      throw InvalidInput("not a facerig.motion file (format), " + where +
                         "; give a file written by facerig");
    if (!j.contains("version") || !j["version"].is_number_integer() || j["version"] != 1)
      throw InvalidInput("unsupported facerig.motion version, " + where +
                         "; this build reads version 1");
    if (j.value("units", "") != "mm")
      throw InvalidInput("facerig.motion units must be \"mm\", " + where);
    if (!j.contains("features") || !j["features"].is_number_integer() || j["features"] < 1)
      throw InvalidInput("facerig.motion needs \"features\" >= 1, " + where);
    const int nf = j["features"].get<int>();
    FeatureMotion m;
    if (j.contains("ids")) m.ids = j["ids"].get<std::vector<int>>();
    if (!j.contains("frames") || !j["frames"].is_array() || j["frames"].empty())
      throw InvalidInput("facerig.motion has no \"frames\", " + where);
    for (const auto& fr : j["frames"]) {
      if (!fr.contains("name") || !fr["name"].is_string())
        throw InvalidInput("facerig.motion frame without \"name\", " + where);
      const auto& pos = fr.at("positions");
      if (!pos.is_array() || static_cast<int>(pos.size()) != nf)
        throw InvalidInput("facerig.motion frame \"" + fr["name"].get<std::string>() + "\" has " +
                           std::to_string(pos.is_array() ? pos.size() : 0) +
                           " positions, expected " + std::to_string(nf) + ", " + where);
      RowMatrixX3d P(nf, 3);
      for (int r = 0; r < nf; ++r) {
        if (!pos[r].is_array() || pos[r].size() != 3)
          throw InvalidInput("facerig.motion position is not [x,y,z], " + where);
        for (int c = 0; c < 3; ++c) {
          if (!pos[r][c].is_number())
            throw InvalidInput("facerig.motion position is not a number, " + where);
          P(r, c) = pos[r][c].get<double>();
        }
      }
      m.frame_names.push_back(fr["name"].get<std::string>());
      m.frames.push_back(std::move(P));
    }
    ValidateMotion(m, where);
    return m;
  } catch (const nlohmann::json::exception& e) {
    throw InvalidInput("malformed facerig.motion (" + std::string(e.what()) + "), " + where);
  }
}

void WriteMotion(const std::string& path, const FeatureMotion& motion) {
  WriteTextFileAtomically(path, MotionToJsonText(motion));
}

FeatureMotion ReadMotion(const std::string& path) {
  return MotionFromJsonText(ReadFileToString(path), path);
}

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
