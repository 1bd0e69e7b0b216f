// Export of a retargeted character: glTF 2.0 (.glb binary or .gltf with an embedded buffer)
// and PLY/OBJ sequences.
//
// glTF frame and units: glTF is in metres with +y up; positions are written as mesh
// coordinates times `scale` (default 0.001: mm -> m), in the mesh's own axes (the facerig head
// frame already has +y up and +z toward the viewer, as glTF expects).
//
// Skin mode (default): eq. (6) is linear blend skinning with translation-only joints. Joint 0
// is a static root ("rig_root", at the origin) that takes the weight a vertex row lacks
// (1 - sum of its weights, also every weight of a vertex without influences), joints 1..F are
// the features (node "feature_<id>", child of the root, translated to the feature's rest
// position; inverse bind matrix = translation by -rest). Each vertex keeps its 8 largest
// influences (JOINTS_0/WEIGHTS_0 + JOINTS_1/WEIGHTS_1), renormalised to sum to one when more
// were dropped (counted in GltfExportStats::truncated_vertices). Negative weights cannot be
// expressed by glTF skins: they are dropped like a truncation (counted in negative_weights).
// The animation has one translation channel per feature joint (LINEAR, one key per frame at
// t = frame / fps).
//
// Morph mode: one morph target per frame (POSITION deltas = eq. (6) - rest, eq. (6) through
// RigEvaluator, the packed product; sparse accessors over the vertices that move more than
// `sparse_epsilon`), and a weights animation
// that is one-hot per frame. Blendshape mode (ExportBlendshapesGltf): given named shapes, one
// named morph target per shape (mesh.extras.targetNames), no animation.
//
// Head motion (optional `root_motion`, per frame x -> R x + t in mesh units, e.g. from
// retarget/head_motion.h): rotation and translation channels on the skin's root joint (skin
// mode: every joint is its child, so the whole face follows) or on the mesh node (morph mode).
//
// Vertex colours (COLOR_0) are written when the mesh has them; UVs (TEXCOORD_0) and the
// texture (embedded PNG) when the mesh has one UV per vertex (FUV == F).
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"
#include "retarget/motion_io.h"
#include "rig/rig.h"

namespace facerig {

enum class GltfAnimation { kSkin, kMorphs };

struct GltfExportOptions {
  GltfAnimation mode = GltfAnimation::kSkin;
  /// Frames per second of the animation (> 0).
  double fps = 30.0;
  /// Position scale mesh units -> glTF metres.
  double scale = 0.001;
  /// Skin: influences kept per vertex, 1..8 (4 = JOINTS_0 only).
  int max_influences = 8;
  /// Morphs: use sparse accessors; a vertex whose delta is at most this (mesh units) is
  /// left out of a target.
  bool sparse = true;
  double sparse_epsilon = 1e-4;
  /// Write COLOR_0 / TEXCOORD_0 and the texture when present.
  bool colors = true;
  bool texture = true;
  /// Names of the scene's mesh node and of the animation.
  std::string name = "facerig";
  bool Check() const;
};

struct GltfExportStats {
  int vertices = 0;
  int joints = 0;         ///< skin joints including the root (0 in morph mode)
  int morph_targets = 0;  ///< 0 in skin mode
  int frames = 0;
  int truncated_vertices = 0;       ///< vertices that had more than max_influences weights
  int negative_weights = 0;         ///< negative rig weights dropped (skin mode)
  double max_dropped_weight = 0.0;  ///< largest |weight| dropped by truncation
  long long bytes = 0;              ///< file size
};

/// Writes the rig's rest mesh animated by `feature_displacements` (per frame #F by 3, mesh
/// units, in rig feature order). `.glb` -> binary, `.gltf` -> JSON with an embedded
/// base64 buffer (chosen from the extension). `root_motion`: empty, or one rigid motion per
/// frame (above). Atomic. Throws InvalidInput on bad options, shapes or extension, IoError on
/// a write failure.
GltfExportStats ExportAnimationGltf(const std::string& path, const Rig& rig,
                                    const std::vector<RowMatrixX3d>& feature_displacements,
                                    const std::vector<std::string>& frame_names,
                                    const GltfExportOptions& options = {},
                                    const std::vector<MotionHeadPose>& root_motion = {});

/// Writes `rest` with one named morph target per shape (#V by 3 absolute positions each).
GltfExportStats ExportBlendshapesGltf(const std::string& path, const Mesh& rest,
                                      const std::vector<RowMatrixX3d>& shapes,
                                      const std::vector<std::string>& names,
                                      const GltfExportOptions& options = {});

/// Writes a sequence of meshes of any topology (a take's scans) as one glTF: a mesh node per
/// frame, each shown only at its own frame (a STEP scale animation, 1 at its frame and 0
/// elsewhere; animation extras "frameNames"). Positions are mesh coordinates times
/// `options.scale`; colours as ExportAnimationGltf, no texture. Atomic. Throws InvalidInput on
/// bad options, no frames, names of another count or an empty mesh, IoError on a write failure.
GltfExportStats ExportFrameMeshesGltf(const std::string& path, const std::vector<Mesh>& frames,
                                      const std::vector<std::string>& frame_names,
                                      const GltfExportOptions& options = {});

/// Writes one mesh per frame, DIR/<frame name>.<ext> (ext "ply" or "obj"), the rig's rest
/// mesh with eq. (6) positions. Creates DIR. Frame names must be usable file names (no '/').
/// Returns the paths written.
std::vector<std::string> ExportMeshSequence(const std::string& dir, const Rig& rig,
                                            const std::vector<RowMatrixX3d>& feature_displacements,
                                            const std::vector<std::string>& frame_names,
                                            const std::string& ext = "ply");

}  // namespace facerig
