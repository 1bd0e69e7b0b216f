// Colour cues for landmarks: lip redness (CIELAB a*) from vertex colours or the texture.
//
// Why a*: lips differ from the surrounding skin mostly in redness, not lightness (which the
// lighting of a scan changes); a* of CIELAB separates them across skin tones.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <utility>

#include "core/mesh.h"

namespace facerig {

/// #V CIELAB a* (about -128..127; OpenCV 8-bit Lab minus 128) per vertex, from mesh.C or, when
/// the mesh has a texture, the texel at the vertex's first corner UV. Empty if the mesh has
/// neither.
Eigen::VectorXd VertexRedness(const Mesh& mesh);

/// #V by 3 CIELAB (L 0..100, a*, b* about -128..127) per vertex, sampled as VertexRedness;
/// empty if the mesh has no colour.
RowMatrixX3d VertexLab(const Mesh& mesh);

/// Mouth corners (subject's left, right) in the head frame (mm) as the lateral ends of the
/// red-lip region: vertices in the mouth region (|x| < 45, -65 < y < -12 mm below the nose
/// tip at the origin, front-facing z > -60) whose a* is above an Otsu threshold of the region.
/// `head` is #V by 3 head-frame vertices (landmarks/face_frame.h). nullopt when the mesh has no
/// colour or the lips do not stand out (threshold contrast under 6 a* units).
std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> MouthCornersFromColour(
    const Mesh& mesh, const RowMatrixX3d& head);

}  // namespace facerig
