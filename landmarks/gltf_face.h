// Which mesh of a character's glTF holds the face: the face frame (landmarks/face_frame.h) is
// found on all the scene's mesh instances together (a character's head, eyes, teeth, hair and
// body as placed in the world), and the face is the instance with the most vertices whose
// bounding box, grown by `margin_mm`, holds the detected nose tip. Without a detected face (no
// face-like protrusion) or with no instance around the tip, the largest instance, as
// core/gltf_io.h reads without a picker.
#pragma once

#include <Eigen/Core>
#include <string>

#include "core/mesh_io.h"

namespace facerig {

struct GltfFaceOptions {
  /// Growth of each instance's bounding box when testing the nose tip (mm).
  double margin_mm = 5.0;
  bool Check() const;
};

struct GltfFacePick {
  int node = -1;
  std::string node_name;
  /// True when the face frame was found and an instance held its nose tip.
  bool detected = false;
  /// Nose tip found on the joined instances (mm, world), when detected.
  Eigen::Vector3d nose_tip_mm = Eigen::Vector3d::Zero();
  /// Mesh instances in the scene.
  int instances = 0;
};

/// Picks the face's node. Throws InvalidInput as ReadGltfScene does on a bad file.
GltfFacePick PickGltfFace(const std::string& path, const ReadMeshOptions& options,
                          const GltfFaceOptions& face = {});

/// PickGltfFace's node, in the form ReadMeshOptions::gltf_face_picker takes.
int PickGltfFaceNode(const std::string& path, const ReadMeshOptions& options);

}  // namespace facerig
