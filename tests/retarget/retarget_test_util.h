// Shared synthetic setup for the retarget tests.
#pragma once

#include <string>
#include <vector>

#include "fixtures/synthface.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "landmarks/sample_features.h"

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

}  // namespace facerig::testing
