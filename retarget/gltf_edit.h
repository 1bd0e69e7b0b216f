// Editing a character's glTF in place (the write-back of retarget --onto): the JSON is edited as
// JSON and new binary data appended after what the file holds, so nothing already in the file
// is re-encoded. Shared by the morph-target and the skin write-back.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/gltf_io.h"
#include "retarget/motion_io.h"

namespace facerig::gltf_edit {

/// The file as JSON plus its GLB chunks (bin: the BIN chunk's bytes; rest: any later chunks).
struct Container {
  nlohmann::json j;
  bool glb = false, has_bin = false;
  std::string bin, rest;
};

/// Reads a .glb or .gltf (at most `max_bytes`). Throws InvalidInput on a malformed container.
Container ParseContainer(const std::string& path, long long max_bytes);

/// Refuses an `out` whose extension differs from the character's container, or a .gltf
/// written away from the files it refers to.
void CheckOutputPlace(const Container& c, const std::string& character, const std::string& out);

/// Writes the container atomically (GLB chunks padded to 4 bytes).
void WriteContainer(const std::string& out, const Container& c);

/// Appends binary data to one buffer (the GLB's BIN chunk, else a new data-URI buffer) and
/// makes bufferViews and accessors for it. Finish() before writing.
class Appender {
 public:
  explicit Appender(Container* c);
  int View(const void* bytes, size_t n);
  int Accessor(nlohmann::json a);
  /// A dense float accessor with min/max (`type` "SCALAR", "VEC3", ...; `comps` its size).
  int Floats(const std::vector<float>& v, const char* type, int comps);
  /// A dense float accessor without min/max (e.g. MAT4 inverse bind matrices, WEIGHTS).
  int PlainFloats(const std::vector<float>& v, const char* type, int comps);
  /// A dense unsigned-short accessor (JOINTS_n).
  int UShorts(const std::vector<uint16_t>& v, const char* type, int comps);
  void Finish();

 private:
  nlohmann::json& j_;
  int buffer_ = 0;
  std::string* data_ = nullptr;
  std::string own_;
  bool embedded_ = false;
};

/// The node that takes the head pose: `named`, else the skin joint named *head* (not *end* or
/// *top*) nearest a root, else the face mesh's node. Throws InvalidInput for an unknown name.
int HeadNode(const GltfScene& s, const std::string& named, const std::string& path);

/// Rotation and translation channels on node `h`: the head pose relative to frame 0, turned
/// about `pivot` (world, glTF units). A node with a `matrix` gets the same TRS instead.
void AddHeadPose(Appender& app, nlohmann::json& node, const GltfScene& s, int h,
                 const Eigen::Vector3d& pivot, const std::vector<MotionHeadPose>& poses,
                 int times, nlohmann::json* samplers, nlohmann::json* channels);

/// The pivot AddHeadPose turns about for node `h`: its origin, or the face mesh's bounding-box
/// centre when `h` is the face mesh's node.
Eigen::Vector3d HeadPivot(const GltfScene& s, int h);

/// Refuses a rest mesh that is not the character's face mesh (`s.mesh`), frames of other than
/// `frame_rows` by 3, names or head poses of another number, a singular face node transform.
void CheckOntoInputs(const GltfScene& s, const RowMatrixX3d& rest,
                     const std::vector<RowMatrixX3d>& frames, int frame_rows,
                     const std::vector<std::string>& names,
                     const std::vector<MotionHeadPose>& poses, const std::string& path);

}  // namespace facerig::gltf_edit
