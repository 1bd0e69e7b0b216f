// Fitting a rig from a neutral mesh and its features (stage `fit`): segmentation (given or
// computed), then the weights of the chosen method. No expression data is used.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"
#include "landmarks/features_io.h"
#include "rig/fit_bezier.h"
#include "rig/rig.h"
#include "rig/segment.h"
#include "rig/sparse_biharmonic.h"

namespace facerig {

/// Method names accepted by FitOptions::method.
std::vector<std::string> FitMethods();
/// The default method: "bezier2", the paper's (docs/accuracy/rig.md gives the accuracy of each;
/// "sparse-biharmonic", docs/method/rig.md, is the most accurate with at most 8 weights).
extern const char kDefaultFitMethod[];

struct FitOptions {
  /// One of FitMethods().
  std::string method = kDefaultFitMethod;
  /// Bézier fit (bezier2 / bezier3 / bezier2-smooth; the degree follows the method).
  BezierFitOptions bezier;
  /// sparse-biharmonic: influences per vertex and threads.
  SparseBiharmonicOptions sparse;
  /// Used when no segmentation is given.
  SegmentOptions segment;
  /// rbf / biharmonic / biharmonic-fem / triharmonic / hessian: weights below prune * (largest
  /// weight of the vertex) are dropped and the row renormalised to sum to one.
  double prune = 1e-3;
  /// bezier2-smooth: the eq. (5) substitution prior's curvature term and the strength of that
  /// prior (BezierFitOptions::edge_prior_curvature / substitution_regularization), see
  /// docs/method/rig-segmentation.md.
  double smooth_curvature = 0.125;
  double smooth_regularization = 10.0;
  bool Check() const;
};

/// Fits a rig. `segmentation` may be null (then SegmentMesh(mesh, features, options.segment)).
/// The rig's rest mesh is `mesh`. Feature vertices get exactly their own feature.
/// Throws InvalidInput on bad options or features, SolverError when a solver fails.
Rig FitRig(const Mesh& mesh, const Features& features, const Segmentation* segmentation,
           const FitOptions& options = {});

}  // namespace facerig
