// Trimming of the scan border: a band of fixed width, and spikes (long thin triangles and
// outlying vertices that reconstruction leaves at grazing angles along the silhouette).
#pragma once

#include "core/mesh.h"

namespace facerig {

struct TrimBordersOptions {
  /// Width (mm, along edges) of the band along every boundary that is removed; 0 = none.
  double border_width_mm = 0.0;
  /// A boundary vertex is a spike when its longest edge, or its distance from the mean of its
  /// neighbours, exceeds this many times the median edge length around it (the edges of its
  /// neighbours that do not touch it). Must be > 1; 0 disables spike trimming.
  double spike_threshold = 4.0;
  /// Spike passes: each pass removes the faces of the spike vertices found on the current
  /// boundary, exposing the next ring (a spike several triangles long needs several). [0, 100]
  int spike_passes = 4;
  bool Check() const;
};

struct TrimBordersResult {
  /// Faces removed by the border band.
  int border_faces_removed = 0;
  /// Spike vertices found (all passes).
  int spikes = 0;
  /// Faces removed with them.
  int spike_faces_removed = 0;
};

/// Removes faces only; vertex indices stay valid (unreferenced vertices are left in place).
TrimBordersResult TrimBorders(Mesh& mesh, const TrimBordersOptions& options);

}  // namespace facerig
