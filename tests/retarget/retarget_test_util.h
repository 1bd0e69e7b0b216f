// Shared synthetic setup for the retarget tests.
#pragma once

#include <cstdio>
#include <string>
#include <utility>
#include <vector>

#include "fixtures/synthface.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "landmarks/sample_features.h"
#include "retarget/transfer_motion.h"

namespace facerig::testing {

/// The ground-truth fiducials of a synthetic face as a landmark set.
inline LandmarkSet TruthLandmarks(const SynthFace& face) {
  std::vector<Landmark> lms;
  for (const GroundTruthLandmark& g : face.landmarks) {
    Landmark l;
    l.name = g.name;
    l.vertex = g.vertex;
    l.position = g.position;
    l.confidence = 1.0;
    l.cue = "truth";
    lms.push_back(l);
  }
  return MakeLandmarkSet(face.mesh, lms);
}

/// FPS features seeded with the fiducials.
inline Features SynthFeatures(const SynthFace& face, int count) {
  std::vector<int> seeds;
  std::vector<std::string> names;
  for (const GroundTruthLandmark& g : face.landmarks) {
    seeds.push_back(g.vertex);
    names.push_back(g.name);
  }
  SampleFeaturesOptions o;
  o.count = count;
  return SampleFeatures(face.mesh, seeds, names, {}, o);
}

inline SynthFaceOptions SynthOptions(int resolution, int texture = 0) {
  SynthFaceOptions o;
  o.resolution = resolution;
  o.texture_size = texture;
  o.normals = false;
  return o;
}

/// The `local` frames other than the default that the tables show (the warp Jacobian, the
/// unsmoothed least-squares neighbourhood similarity).
inline std::vector<std::pair<std::string, TransferOptions>> DefaultLocalVariants() {
  TransferOptions jac, nb;
  jac.local_frame = LocalFrame::kWarpJacobian;
  nb.local_frame = LocalFrame::kNeighbourSimilarity;
  nb.neighbours = 12;
  return {{"`local`, warp-Jacobian frame (`kWarpJacobian`, `--local-frame warp`)", jac},
          {"`local`, least-squares neighbour similarity (`kNeighbourSimilarity`)", nb}};
}

/// A grid of kSmoothSimilarity settings (ict_retarget_table --grid, the synthetic test's
/// printout): neighbours, clamp, scale estimate, rotation.
inline std::vector<std::pair<std::string, TransferOptions>> LocalVariantGrid() {
  std::vector<std::pair<std::string, TransferOptions>> out;
  for (int n : {8, 12, 20, 40})
    for (double r : {1.0, 1.1, 1.25, 1.5, 100.0})
      for (SimilarityScale sc : {SimilarityScale::kSpreadRatio, SimilarityScale::kLeastSquares})
        for (bool lr : {true, false}) {
          TransferOptions o;
          o.neighbours = n;
          o.max_scale_ratio = r;
          o.scale = sc;
          o.local_rotation = lr;
          char b[160];
          std::snprintf(b, sizeof b, "smooth n=%d clamp=%.2f %s rot=%s", n, r,
                        sc == SimilarityScale::kSpreadRatio ? "spread" : "lsq",
                        lr ? "local" : "global");
          out.emplace_back(b, o);
        }
  return out;
}

}  // namespace facerig::testing
