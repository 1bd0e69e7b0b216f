// Light feature-preserving denoising: bilateral mesh denoising (Fleishman, Drori and Cohen-Or,
// "Bilateral mesh denoising", SIGGRAPH 2003). Each vertex moves along its normal by a
// bilateral average of its neighbours' heights over its tangent plane: the spatial kernel
// smooths, the height kernel keeps creases (nose ridge, lip line) because neighbours across a
// crease differ in height by much more than the noise.
#pragma once

#include "core/mesh.h"

namespace facerig {

struct DenoiseOptions {
  /// Iterations; 0 = off. [0, 100]
  int iterations = 0;
  /// Spatial kernel width as a multiple of the mean edge length at the vertex; > 0.
  double spatial_sigma_edges = 1.0;
  /// Boundary vertices stay fixed (their neighbourhoods are one-sided).
  bool fix_boundary = true;
  bool Check() const;
};

struct DenoiseResult {
  int iterations = 0;
  /// Mean and largest vertex displacement over all iterations (mm).
  double mean_displacement_mm = 0;
  double max_displacement_mm = 0;
};

/// Moves vertices only (topology and indices unchanged); updates mesh.N if present.
DenoiseResult Denoise(Mesh& mesh, const DenoiseOptions& options);

}  // namespace facerig
