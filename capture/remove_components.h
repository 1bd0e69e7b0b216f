// Keeps the face: one connected component of the scan. Small floating pieces are islands
// (reconstruction noise); large other pieces are body, clothes, hair or background.
#pragma once

#include "core/mesh.h"

namespace facerig {

enum class KeepComponent {
  /// The component with the largest surface area.
  kLargest,
  /// Among components of at least min_component_fraction of the area, the one closest to
  /// the centre of the scan's bounding box (a face scan is framed on the face).
  kNearestCentre,
};

struct RemoveComponentsOptions {
  /// Components with less than this fraction of the total surface area are islands; in [0, 1).
  double min_component_fraction = 0.01;
  KeepComponent keep = KeepComponent::kLargest;
  bool Check() const;
};

struct RemoveComponentsResult {
  int components = 0;
  /// Small pieces (below min_component_fraction) removed, and their faces.
  int islands_removed = 0;
  int island_faces_removed = 0;
  /// Large pieces other than the kept one (body, clothes...) removed, and their faces.
  int large_components_removed = 0;
  int large_component_faces_removed = 0;
};

/// Keeps one component (over faces sharing an edge or vertex; split non-manifold vertices
/// first); removes the faces of the others. Vertex indices stay valid.
RemoveComponentsResult RemoveComponents(Mesh& mesh, const RemoveComponentsOptions& options);

}  // namespace facerig
