// Write-back: a character's own glTF file with a retargeted animation added, everything else
// kept as it was (retarget --onto).
//
// The face mesh is the one ReadGltfScene picks with the same read options (core/gltf_io.h), so
// vertex i of the target rig is vertex i of its joined primitives. Per frame, every primitive
// of the face mesh gets one morph target (POSITION deltas in the primitive's own frame: the
// node's world transform and the mm scale undone; sparse over the vertices that move more than
// `epsilon_mm`, an all-zero target for a primitive that does not move); existing targets are
// kept and the mesh's default weights extended with zeros. The animation (`name`) has a weights
// channel on the face mesh's node (one-hot per frame, LINEAR, t = frame / fps; existing targets
// stay at their default weight) and, when head poses are given, rotation and translation
// channels on the head node: the pose relative to the first frame, R0^T Rk and R0^T (tk - t0),
// turned about the head joint's origin (or the face mesh's bounding-box centre when the pose goes
// onto the face mesh's node).
//
// Kept: the JSON of every other node, mesh, material, texture, image, skin, accessor, bufferView
// and animation, and every existing byte of every buffer. An existing animation of the face
// mesh's weights gets, per sampler, a new output accessor with zero weights for the added
// targets (glTF needs one weight per target; its old accessor stays in the file, unused). New binary data is appended after the
// GLB's BIN chunk (or, when the file has no GLB-stored buffer or is a .gltf, put in a new buffer
// with a base64 data URI). The head node's `matrix`, when it has one, becomes the same
// translation/rotation/scale (glTF forbids animating a node with a matrix).
//
// Skin mode (WriteSkinOnto, retarget --onto --as skin): the features become joints of the face
// mesh's skin instead (eq. (6) as linear blend skinning with translation-only joints, as
// export_gltf.h's skin mode). Nodes "feature_<id>" are added as children of the host joint: the
// head joint (as for the head pose) when it is a joint of the face mesh's skin, else that
// skin's joint with the largest weight over the face; for an unskinned face mesh, a new node
// "facerig_face" under the face mesh's node. Each feature joint rests at its feature, with the
// inverse bind matrix T(-rest) times the host's. A new skin (the face skin's joints, then the
// added ones) goes onto the face mesh's node; the old skin stays in the file. Per vertex, the
// host's share of the old weights is split over the rig row's non-negative weights
// (renormalised; negative weights cannot be skin weights and are counted), other joints keep
// theirs; the largest `max_influences` are kept and renormalised (JOINTS_0/1 unsigned short,
// WEIGHTS_0/1 float, new accessors). The animation has one translation channel per feature
// joint and the head pose as in morph mode.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"
#include "core/mesh_io.h"
#include "retarget/motion_io.h"
#include "rig/rig.h"

namespace facerig {

struct GltfOntoOptions {
  double fps = 30.0;
  /// Name of the added animation.
  std::string name = "facerig";
  /// Node that takes the head pose ("" = a skin joint whose name holds "head", nearest the
  /// root; else the face mesh's node).
  std::string head_joint;
  /// Write the head pose channels when head poses are given.
  bool head_pose = true;
  /// A vertex that moves at most this (mm) is left out of a frame's sparse target.
  double epsilon_mm = 1e-4;
  /// Skin mode: influences kept per vertex (1..8).
  int max_influences = 8;
  bool Check() const;
};

struct GltfOntoStats {
  int frames = 0;
  int new_targets = 0;       ///< morph targets added per primitive (= frames)
  int primitives = 0;        ///< primitives of the face mesh
  int moved_vertices = 0;    ///< most vertices written in one frame's targets
  std::string face_node;     ///< name of the animated face node
  std::string head_node;     ///< name of the node given the head pose ("" = none)
  long long bytes = 0;       ///< output file size
  // Skin mode:
  int joints_added = 0;         ///< feature joints (and the host, for an unskinned face)
  std::string host_node;        ///< the node the feature joints hang from
  int negative_weights = 0;     ///< negative rig weights left out
  int truncated_vertices = 0;   ///< vertices that had more than max_influences weights
};

/// Writes `out` (.glb for a .glb character, .gltf for a .gltf one): the character with the
/// animation `frames` (absolute face positions per frame, mm, as ReadGltfScene(character, read)
/// reads the face) against `rest` (the same, at rest: the target rig's rest mesh). `head_poses`
/// empty or one per frame. Atomic. Throws InvalidInput when the rig's rest mesh is not the
/// character's face mesh or on a mismatch of counts; IoError on a write failure.
GltfOntoStats WriteAnimationOnto(const std::string& character, const ReadMeshOptions& read,
                                 const std::string& out, const RowMatrixX3d& rest,
                                 const std::vector<RowMatrixX3d>& frames,
                                 const std::vector<std::string>& frame_names,
                                 const std::vector<MotionHeadPose>& head_poses,
                                 const GltfOntoOptions& options = {});

/// Skin mode (see the header comment): the target rig `rig` (fitted on the character's face
/// mesh) driven by `feature_displacements` (per frame #F by 3, mm, rig feature order). Atomic.
/// Throws as WriteAnimationOnto.
GltfOntoStats WriteSkinOnto(const std::string& character, const ReadMeshOptions& read,
                            const std::string& out, const Rig& rig,
                            const std::vector<RowMatrixX3d>& feature_displacements,
                            const std::vector<std::string>& frame_names,
                            const std::vector<MotionHeadPose>& head_poses,
                            const GltfOntoOptions& options = {});

}  // namespace facerig
