// ICT-FaceKit identity pairs for scoring `correspond`: actor and target are two identities of
// the same topology, so the true correspondence of an actor feature is the target vertex with
// the same index (used only to score). Pairs include exaggerated identities (coefficients
// drawn at twice the sample's spread, clamped to 2 standard deviations). Regions: "front" =
// inside the landmark contour (jaw line 0..16 and brows 17..26) on the front-facing surface
// (eyes, nose, mouth, cheeks); "whole" = every feature.
// Shared by test_retarget (IctCorrespond.*) and the ict_correspond_table tool.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "tests/retarget/ict_retarget.h"

namespace facerig::testing {

struct IctPair {
  unsigned actor_seed = 0, target_seed = 1;
  double spread = 1.0;  ///< coefficient spread (1 = the sample's, 2 = exaggerated)
};

/// The pairs the tests and the table use: three ordinary, three exaggerated.
inline std::vector<IctPair> IctCorrespondPairs() {
  return {{0, 1, 1.0}, {2, 3, 1.0}, {4, 5, 1.0}, {6, 7, 2.0}, {8, 9, 2.0}, {0, 11, 2.0}};
}

/// Front-of-face vertices of an ICT-topology mesh (see the file comment).
inline std::vector<bool> IctFrontRegion(const Mesh& face, const std::vector<int>& lm68) {
  std::vector<Eigen::Vector2d> poly;
  for (int k = 0; k <= 16; ++k) poly.push_back(face.V.row(lm68[k]).head<2>().transpose());
  for (int k = 26; k >= 17; --k) poly.push_back(face.V.row(lm68[k]).head<2>().transpose());
  const RowMatrixX3d N = ComputeVertexNormals(face);
  std::vector<bool> front(face.num_vertices(), false);
  for (int v = 0; v < face.num_vertices(); ++v) {
    const Eigen::Vector2d p = face.V.row(v).head<2>().transpose();
    bool inside = false;
    for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++)
      if ((poly[i].y() > p.y()) != (poly[j].y() > p.y()) &&
          p.x() < (poly[j].x() - poly[i].x()) * (p.y() - poly[i].y()) /
                          (poly[j].y() - poly[i].y()) +
                      poly[i].x())
        inside = !inside;
    front[v] = inside && N(v, 2) > 0.2;
  }
  return front;
}

struct PlacementStats {
  int count = 0;  ///< features in the region
  int placed = 0;
  double mean = 0, p95 = 0, max = 0;
};

struct IctCorrespondScore {
  IctPair pair;
  PlacementStats whole, front;
  double seconds = 0;
  Correspondence corr;
  Mesh actor, target;
  Features actor_features;
  std::vector<double> errors;  ///< per placed feature (corr order), mm
};

inline PlacementStats Stats(int count, std::vector<double> e) {
  PlacementStats s;
  s.count = count;
  s.placed = static_cast<int>(e.size());
  if (e.empty()) return s;
  double sum = 0;
  for (double x : e) sum += x;
  s.mean = sum / e.size();
  std::sort(e.begin(), e.end());
  s.p95 = e[static_cast<size_t>(0.95 * (e.size() - 1))];
  s.max = e.back();
  return s;
}

/// Correspond() on one pair (68 landmarks given on both faces, `features` FPS features on the
/// actor), scored against the shared numbering.
inline IctCorrespondScore ScoreIctPair(const IctData& d, const IctIdentityModes& m,
                                       const IctPair& pair, int features,
                                       const CorrespondOptions& options = {}) {
  const Mesh actor = IctIdentityFace(d, m, IctPairCoefficients(m, pair.actor_seed, pair.spread));
  const Mesh target =
      IctIdentityFace(d, m, IctPairCoefficients(m, pair.target_seed, pair.spread));
  const Features af = IctActorFeatures(d, actor, features);
  IctCorrespondScore s;
  s.pair = pair;
  const auto t0 = std::chrono::steady_clock::now();
  s.corr = Correspond(actor, af, IctLandmarkSet(actor, d.landmarks), target,
                      IctLandmarkSet(target, d.landmarks), options);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::vector<bool> front = IctFrontRegion(d.face, d.landmarks);
  std::vector<double> whole_e, front_e;
  int front_count = 0;
  for (const Feature& f : af.items) front_count += front[f.vertex];
  for (size_t k = 0; k < s.corr.actor_index.size(); ++k) {
    const int va = af.items[s.corr.actor_index[k]].vertex;
    const int vt = s.corr.target_features.items[k].vertex;
    const double e = (target.V.row(vt) - target.V.row(va)).norm();
    whole_e.push_back(e);
    s.errors.push_back(e);
    if (front[va]) front_e.push_back(e);
  }
  s.whole = Stats(af.size(), whole_e);
  s.actor = actor;
  s.target = target;
  s.actor_features = af;
  s.front = Stats(front_count, front_e);
  return s;
}

}  // namespace facerig::testing
