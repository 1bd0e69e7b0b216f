#include "retarget/correspond.h"

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdio>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "core/adjacency.h"
#include "core/errors.h"
#include "register/surface_locator.h"

namespace facerig {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

Eigen::Vector3d FaceNormal(const Mesh& m, int f) {
  const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

}  // namespace

// ---------------------------------------------------------------------------------------
// RBF warp

Eigen::Vector3d RbfWarp::Apply(const Eigen::Vector3d& x) const {
  Eigen::Vector3d y = affine.topRows<3>().transpose() * x + affine.row(3).transpose();
  for (Eigen::Index i = 0; i < centers.rows(); ++i) {
    const double r = (x - centers.row(i).transpose()).norm();
    y += r * weights.row(i).transpose();
  }
  return y;
}

Eigen::Matrix3d RbfWarp::Jacobian(const Eigen::Vector3d& x) const {
  Eigen::Matrix3d J = affine.topRows<3>().transpose();
  for (Eigen::Index i = 0; i < centers.rows(); ++i) {
    const Eigen::Vector3d d = x - centers.row(i).transpose();
    const double r = d.norm();
    if (r < 1e-12) continue;  // |x| is not differentiable at a centre; its subgradient 0
    J += weights.row(i).transpose() * (d / r).transpose();
  }
  return J;
}

RbfWarp FitRbfWarp(const RowMatrixX3d& source, const RowMatrixX3d& target,
                   const std::vector<double>& regularization) {
  const int n = static_cast<int>(source.rows());
  if (n < 4 || target.rows() != n)
    throw InvalidInput("RBF warp needs >= 4 source/target point pairs of equal count, got " +
                       std::to_string(n) + " and " + std::to_string(target.rows()) +
                       ", FitRbfWarp; give more landmarks");
  if (!(regularization.size() == 1 || static_cast<int>(regularization.size()) == n))
    throw InvalidInput("RBF regularisation must have 1 or #centres entries, FitRbfWarp");
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n + 4, n + 4);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) A(i, j) = (source.row(i) - source.row(j)).norm();
    const double lambda = regularization.size() == 1 ? regularization[0] : regularization[i];
    if (!(lambda >= 0) || !std::isfinite(lambda))
      throw InvalidInput("RBF regularisation must be finite and >= 0, FitRbfWarp");
    // phi(r) = r is conditionally negative definite: smoothing subtracts lambda (the same as
    // adding it for the conditionally positive definite kernel -r).
    A(i, i) -= lambda;
    A.block<1, 3>(i, n) = source.row(i);
    A(i, n + 3) = 1.0;
  }
  A.block(n, 0, 4, n) = A.block(0, n, n, 4).transpose();
  Eigen::MatrixXd b = Eigen::MatrixXd::Zero(n + 4, 3);
  b.topRows(n) = target;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
  if (lu.rank() < n + 4)
    throw SolverError(
        "RBF warp system is singular (coplanar or repeated landmarks), "
        "FitRbfWarp; give landmarks that span 3-D");
  const Eigen::MatrixXd x = lu.solve(b);
  if (!x.allFinite()) throw SolverError("RBF warp solution is not finite, FitRbfWarp");
  RbfWarp w;
  w.centers = source;
  w.weights = x.topRows(n);
  w.affine = x.bottomRows(4);
  return w;
}

// ---------------------------------------------------------------------------------------
// Correspond

bool CorrespondOptions::Check() const {
  return landmark_regularization >= 0 && std::isfinite(landmark_regularization) &&
         icp_iterations >= 0 && icp_iterations <= 100 && icp_regularization >= 0 &&
         std::isfinite(icp_regularization) && max_distance > 0 && max_normal_angle_deg > 0 &&
         max_normal_angle_deg <= 180 && min_landmarks >= 4 && registration.Check() &&
         border_distance >= 0 && std::isfinite(border_distance) && expected_scale > 0 &&
         std::isfinite(expected_scale) && max_scale_ratio >= 1 && std::isfinite(max_scale_ratio) &&
         max_similarity_rms_share > 0;
}

Eigen::Vector3d Correspondence::Map(const Eigen::Vector3d& x) const {
  return warp.Apply(similarity.Apply(x));
}

Eigen::Matrix3d Correspondence::MapJacobian(const Eigen::Vector3d& x) const {
  return warp.Jacobian(similarity.Apply(x)) * (similarity.scale * similarity.rotation);
}

namespace {

struct Placement {
  int face = -1;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  double distance = 0;
  bool normal_checked = false;
  std::string reason;
};

// RMS of |dst - T src| for the 4x4 transform T.
double TransformRms(const Eigen::Matrix3Xd& S, const Eigen::Matrix3Xd& D, const Eigen::Matrix4d& T) {
  const Eigen::Matrix3Xd r = (T.topLeftCorner<3, 3>() * S).colwise() + T.topRightCorner<3, 1>() - D;
  return std::sqrt(r.squaredNorm() / std::max<Eigen::Index>(1, S.cols()));
}

// The bad-input checks on the landmark similarity: units (size), handedness, not a face.
void CheckSimilarity(const Eigen::Matrix3Xd& S, const Eigen::Matrix3Xd& D,
                     const Correspondence& c, const CorrespondOptions& o) {
  const double ratio = c.similarity.scale / o.expected_scale;
  if (ratio > o.max_scale_ratio || ratio < 1.0 / o.max_scale_ratio) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "the target is %.3g times the actor's size", ratio);
    throw InvalidInput(std::string(buf) +
                       ", Correspond; check the meshes' units (--units) or the landmarks");
  }
  const Eigen::Vector3d centre = D.rowwise().mean();
  const double spread = std::sqrt((D.colwise() - centre).squaredNorm() / D.cols());
  // A mirrored copy of the actor: a reflection fits the landmarks far better than a rotation.
  Eigen::Matrix3Xd M = S;
  M.row(0) *= -1.0;
  const Eigen::Matrix4d Tm = Eigen::umeyama(M, D, o.allow_scale);
  const double mirrored_rms = TransformRms(M, D, Tm);
  if (mirrored_rms < 0.5 * c.similarity_rms && c.similarity_rms > 0.05 * spread)
    throw InvalidInput(
        "the target is mirrored (the other handedness: its landmarks fit the actor's mirror "
        "image), Correspond; flip one mesh (and its landmarks) so both have the same handedness");
  if (c.similarity_rms > o.max_similarity_rms_share * spread) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "the target's landmarks fit the actor's no better than %.3g mm RMS over a "
                  "%.3g mm spread: the target does not look like a face",
                  c.similarity_rms, spread);
    throw InvalidInput(std::string(buf) + ", Correspond; give a face mesh and its landmarks");
  }
}

// Nearest vertex of `m` to p (brute force; for the few landmarks without a vertex).
int NearestVertex(const Mesh& m, const Eigen::Vector3d& p) {
  int best = 0;
  (m.V.rowwise() - p.transpose()).rowwise().squaredNorm().minCoeff(&best);
  return best;
}

// Centroid of faces `faces` of `m` with the vertices at positions V.
Eigen::Vector3d RegisteredCentroid(const Mesh& m, const Adjacency& vertex_faces, int v,
                                   const RowMatrixX3d& V) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const int* f = vertex_faces.begin(v); f != vertex_faces.end(v); ++f)
    c += (V.row(m.F(*f, 0)) + V.row(m.F(*f, 1)) + V.row(m.F(*f, 2))).transpose() / 3.0;
  const int n = vertex_faces.size(v);
  return n == 0 ? c : Eigen::Vector3d(c / static_cast<double>(n));
}

// Registers the warped actor onto the target, reads each feature off the registered surface
// into place[], and refits the warp through the landmarks and the placed features (so Map()
// follows the registration), and fills the residual statistics.
void DensePlacements(const Mesh& actor, const Features& actor_features, const Mesh& target,
                     const std::vector<RegisterLandmark>& landmarks, const RowMatrixX3d& aligned,
                     const RowMatrixX3d& goal, const CorrespondOptions& options,
                     const SurfaceLocator& locator, double orientation, Correspondence* out,
                     std::vector<Placement>* place) {
  Mesh warped = actor;
  for (int v = 0; v < actor.num_vertices(); ++v)
    warped.V.row(v) = out->Map(actor.V.row(v).transpose()).transpose();
  RegisterOptions ro = options.registration;
  ro.target_winding_reversed = orientation < 0;
  ro.max_distance = options.max_distance;
  out->registration = RegisterNonRigid(warped, target, landmarks, {}, ro);
  const Registration& r = out->registration;
  std::vector<double> res;
  for (int v = 0; v < actor.num_vertices(); ++v)
    if (r.valid[v]) res.push_back(r.residual[v]);
  out->residual_valid_fraction = res.size() / double(std::max(1, actor.num_vertices()));
  if (!res.empty()) {
    double sum = 0;
    for (double x : res) sum += x;
    out->residual_mean = sum / res.size();
    std::sort(res.begin(), res.end());
    out->residual_p95 = res[static_cast<size_t>(0.95 * (res.size() - 1))];
  }
  const int nf = actor_features.size();
  std::vector<int> ok;
  for (int k = 0; k < nf; ++k) {
    const int v = actor_features.items[k].vertex;
    Placement& p = (*place)[k];
    p = Placement{};
    const SurfaceLocator::Hit hit = locator.Closest(r.V.row(v).transpose(), options.max_distance);
    if (hit.face < 0) {
      p.reason = "distance";
      continue;
    }
    p.face = hit.face;
    p.point = hit.point;
    p.distance = hit.distance;
    if (r.reject[v] == RegisterReject::kNormal && hit.distance > options.border_distance)
      p.reason = "normal";
    else if (r.reject[v] == RegisterReject::kBorder && hit.distance > options.border_distance)
      p.reason = "border";
    else
      ok.push_back(k);
  }
  const int n = static_cast<int>(aligned.rows());
  RowMatrixX3d s2(n + ok.size(), 3), d2(n + ok.size(), 3);
  std::vector<double> reg(n + ok.size(), options.landmark_regularization);
  s2.topRows(n) = aligned;
  d2.topRows(n) = goal;
  for (size_t i = 0; i < ok.size(); ++i) {
    const int v = actor_features.items[ok[i]].vertex;
    s2.row(n + i) = out->similarity.Apply(actor.V.row(v).transpose()).transpose();
    d2.row(n + i) = r.V.row(v);
    reg[n + i] = options.icp_regularization;
  }
  out->warp = FitRbfWarp(s2, d2, reg);
}

// Snaps each accepted placement to the nearest free vertex of its triangle (a probe on the
// feature's side of a closed seam first) and fills the target features and statistics.
void SnapToVertices(const Mesh& actor, const Features& actor_features, const Mesh& target,
                    const SurfaceLocator& locator, const Adjacency& actor_vf,
                    std::vector<Placement>& place, const CorrespondOptions& options,
                    Correspondence* out) {
  std::vector<int> owner(target.num_vertices(), -1);
  out->target_features.mesh_vertices = target.num_vertices();
  out->target_features.mesh_sha256 = MeshChecksum(target);
  double sum_proj = 0, sum_snap = 0;
  for (int k = 0; k < actor_features.size(); ++k) {
    const Feature& f = actor_features.items[k];
    Placement& p = place[k];
    if (p.face < 0 || !p.reason.empty()) {
      out->unplaced_ids.push_back(f.id);
      out->unplaced_reasons.push_back(p.reason.empty() ? "distance" : p.reason);
      continue;
    }
    // Side probe: the warped centroid of the actor's incident faces picks the side of a
    // seam of co-located vertices.
    std::vector<int> candidates;
    if (actor_vf.size(f.vertex) > 0) {
      const Eigen::Vector3d c = RegisteredCentroid(actor, actor_vf, f.vertex, actor.V);
      const Eigen::Vector3d x = actor.V.row(f.vertex);
      // Halfway to the centroid keeps the probe near the feature.
      const Eigen::Vector3d probe_point =
          options.dense ? Eigen::Vector3d(0.5 * (out->registration.V.row(f.vertex).transpose() +
                                                 RegisteredCentroid(actor, actor_vf, f.vertex,
                                                                    out->registration.V)))
                        : out->Map(0.5 * (x + c));
      const SurfaceLocator::Hit probe = locator.Closest(probe_point, options.max_distance);
      if (probe.face >= 0)
        for (int j = 0; j < 3; ++j) candidates.push_back(target.F(probe.face, j));
    }
    for (int j = 0; j < 3; ++j) candidates.push_back(target.F(p.face, j));
    // Nearest free candidate; earlier (probe-side) candidates win ties.
    int best = -1;
    double best_d = kInf;
    for (int v : candidates) {
      if (owner[v] >= 0) continue;
      const double d = (target.V.row(v).transpose() - p.point).norm();
      if (best < 0 || d < best_d - 1e-9 * (1.0 + best_d)) {
        best_d = d;
        best = v;
      }
    }
    if (best < 0) {
      out->unplaced_ids.push_back(f.id);
      out->unplaced_reasons.push_back("duplicate");
      continue;
    }
    owner[best] = k;
    Feature t;
    t.id = f.id;
    t.vertex = best;
    t.position = target.V.row(best).transpose();
    t.landmark = f.landmark;
    out->target_features.items.push_back(t);
    out->actor_index.push_back(k);
    sum_proj += p.distance;
    sum_snap += best_d;
    out->max_projection_distance = std::max(out->max_projection_distance, p.distance);
    out->max_snap_distance = std::max(out->max_snap_distance, best_d);
  }
  const int placed = out->target_features.size();
  if (placed == 0)
    throw InvalidInput(
        "no actor feature could be placed on the target, Correspond; check the "
        "landmarks (names, frames) and max_distance");
  out->mean_projection_distance = sum_proj / placed;
  out->mean_snap_distance = sum_snap / placed;
}

}  // namespace

Correspondence Correspond(const Mesh& actor, const Features& actor_features,
                          const LandmarkSet& actor_landmarks, const Mesh& target,
                          const LandmarkSet& target_landmarks, const CorrespondOptions& options) {
  if (!options.Check())
    throw InvalidInput(
        "correspond options out of range, Correspond; check max_distance > 0, "
        "0 < max_normal_angle_deg <= 180, min_landmarks >= 4");
  ValidateMesh(actor, "actor mesh");
  ValidateMesh(target, "target mesh");
  ValidateFeatures(actor_features, actor, "actor features");
  if (actor_features.size() == 0)
    throw InvalidInput("actor has no features, Correspond; run `sample` on the actor first");

  Correspondence out;
  // Shared landmarks by name.
  std::vector<Eigen::Vector3d> src, dst;
  std::vector<int> src_vertex;
  for (const Landmark& a : actor_landmarks.landmarks) {
    if (!a.found()) continue;
    const Landmark* b = target_landmarks.Find(a.name);
    if (!b) continue;
    if (std::find(out.landmark_names.begin(), out.landmark_names.end(), a.name) !=
        out.landmark_names.end())
      continue;
    // Two landmarks at one place on either face (a dlib68 point combined onto its fiducial,
    // or a user's file naming one point twice) would make the warp singular: the first is kept.
    constexpr double kSameMm = 0.1;
    bool repeated = false;
    for (size_t i = 0; i < src.size() && !repeated; ++i)
      repeated = (src[i] - a.position).norm() < kSameMm || (dst[i] - b->position).norm() < kSameMm;
    if (repeated) continue;
    out.landmark_names.push_back(a.name);
    src.push_back(a.position);
    dst.push_back(b->position);
    src_vertex.push_back(a.vertex >= 0 && a.vertex < actor.num_vertices()
                             ? a.vertex
                             : NearestVertex(actor, a.position));
  }
  const int n = static_cast<int>(src.size());
  if (n < options.min_landmarks)
    throw InvalidInput("only " + std::to_string(n) + " landmarks are shared by actor and target (" +
                       std::to_string(options.min_landmarks) +
                       " needed), Correspond; detect or place more landmarks on both meshes");
  Eigen::Matrix3Xd S(3, n), D(3, n);
  for (int i = 0; i < n; ++i) {
    S.col(i) = src[i];
    D.col(i) = dst[i];
  }
  const Eigen::Matrix4d T = Eigen::umeyama(S, D, options.allow_scale);
  const Eigen::Matrix3d sR = T.topLeftCorner<3, 3>();
  out.similarity.scale = options.allow_scale ? std::cbrt(sR.determinant()) : 1.0;
  if (!(out.similarity.scale > 0) || !std::isfinite(out.similarity.scale))
    throw SolverError("landmark similarity is degenerate, Correspond; check the landmarks");
  out.similarity.rotation = sR / out.similarity.scale;
  out.similarity.translation = T.topRightCorner<3, 1>();
  RowMatrixX3d aligned(n, 3), goal(n, 3);
  double ss = 0;
  for (int i = 0; i < n; ++i) {
    aligned.row(i) = out.similarity.Apply(src[i]).transpose();
    goal.row(i) = dst[i].transpose();
    ss += (aligned.row(i) - goal.row(i)).squaredNorm();
  }
  out.similarity_rms = std::sqrt(ss / n);
  CheckSimilarity(S, D, out, options);
  out.warp = FitRbfWarp(aligned, goal, {options.landmark_regularization});

  const SurfaceLocator locator(target);
  const RowMatrixX3d anormals = ComputeVertexNormals(actor);
  const Adjacency actor_vf = VertexFaces(actor);
  const int nf = actor_features.size();
  const double cos_limit = std::cos(options.max_normal_angle_deg * M_PI / 180.0);

  std::vector<Placement> place(nf);
  // The target's faces may wind the other way round (normals inward, e.g. the Lee Perry-Smith
  // OBJ): decided once, on the landmark warp, by the majority of the features whose target
  // normal clearly agrees or clearly disagrees with the warped actor normal.
  double orientation = 0.0;  // 0 = not decided yet, +1 same winding, -1 reversed
  std::vector<double> dots(nf);
  auto project_all = [&]() {
    for (int k = 0; k < nf; ++k) {
      const Feature& f = actor_features.items[k];
      const Eigen::Vector3d x = actor.V.row(f.vertex);
      const Eigen::Vector3d y = out.Map(x);
      Placement& p = place[k];
      p = Placement{};
      const SurfaceLocator::Hit hit = locator.Closest(y, options.max_distance);
      if (hit.face < 0) {
        p.reason = "distance";
        continue;
      }
      p.face = hit.face;
      p.point = hit.point;
      p.distance = hit.distance;
      // Normal agreement: warped actor normal (inverse-transpose of the Jacobian).
      const Eigen::Vector3d an = anormals.row(f.vertex);
      if (an.squaredNorm() > 0) {
        const Eigen::Matrix3d J = out.MapJacobian(x);
        Eigen::Vector3d wn = J.inverse().transpose() * an;
        if (wn.norm() > 0 && wn.allFinite()) {
          wn.normalize();
          dots[k] = FaceNormal(target, hit.face).dot(wn);
          p.normal_checked = true;
        }
      }
    }
    if (orientation == 0.0) {
      int agree = 0, disagree = 0;
      for (int k = 0; k < nf; ++k) {
        if (!place[k].normal_checked) continue;
        agree += dots[k] >= cos_limit;
        disagree += -dots[k] >= cos_limit;
      }
      orientation = disagree > agree ? -1.0 : 1.0;
      out.target_winding_reversed = orientation < 0;
    }
    for (int k = 0; k < nf; ++k)
      if (place[k].normal_checked && orientation * dots[k] < cos_limit) place[k].reason = "normal";
  };
  project_all();

  // Dense registration; otherwise the feature-only ICP: accepted projections become
  // regularised centres.
  std::vector<RegisterLandmark> reg_landmarks;
  for (int i = 0; i < n; ++i) reg_landmarks.push_back({src_vertex[i], dst[i]});
  if (options.dense)
    DensePlacements(actor, actor_features, target, reg_landmarks, aligned, goal, options,
                    locator, orientation, &out, &place);
  for (int it = 0; !options.dense && it < options.icp_iterations; ++it) {
    std::vector<int> ok;
    for (int k = 0; k < nf; ++k)
      if (place[k].face >= 0 && place[k].reason.empty()) ok.push_back(k);
    RowMatrixX3d s2(n + ok.size(), 3), d2(n + ok.size(), 3);
    std::vector<double> reg(n + ok.size(), options.landmark_regularization);
    s2.topRows(n) = aligned;
    d2.topRows(n) = goal;
    for (size_t i = 0; i < ok.size(); ++i) {
      const Eigen::Vector3d x = actor.V.row(actor_features.items[ok[i]].vertex);
      s2.row(n + i) = out.similarity.Apply(x).transpose();
      d2.row(n + i) = place[ok[i]].point.transpose();
      reg[n + i] = options.icp_regularization;
    }
    // Centres too close to a landmark make the system ill-posed; a regularised centre is fine.
    out.warp = FitRbfWarp(s2, d2, reg);
    project_all();
  }

  SnapToVertices(actor, actor_features, target, locator, actor_vf, place, options, &out);
  return out;
}

std::string CorrespondenceReportJson(const Correspondence& c) {
  nlohmann::json j;
  j["placed"] = c.target_features.size();
  j["unplaced"] = c.unplaced_ids.size();
  nlohmann::json un = nlohmann::json::array();
  for (size_t i = 0; i < c.unplaced_ids.size(); ++i)
    un.push_back({{"id", c.unplaced_ids[i]}, {"reason", c.unplaced_reasons[i]}});
  j["unplaced_features"] = un;
  j["landmarks"] = c.landmark_names;
  j["similarity"] = {{"scale", c.similarity.scale}, {"rms", c.similarity_rms}};
  j["projection_distance"] = {{"mean", c.mean_projection_distance},
                              {"max", c.max_projection_distance}};
  j["snap_distance"] = {{"mean", c.mean_snap_distance}, {"max", c.max_snap_distance}};
  j["target_winding_reversed"] = c.target_winding_reversed;
  j["dense_registration"] = c.registration.V.rows() > 0;
  if (c.registration.V.rows() > 0)
    j["residual"] = {{"mean", c.residual_mean},
                     {"p95", c.residual_p95},
                     {"valid_fraction", c.residual_valid_fraction},
                     {"landmark_rms", c.registration.landmark_rms}};
  return j.dump();
}

}  // namespace facerig
