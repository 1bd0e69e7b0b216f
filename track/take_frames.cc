// Take folders (see track/take_frames.h).
#include "track/take_frames.h"

#include <algorithm>
#include <filesystem>

#include "capture/multiview_capture.h"
#include "capture/stereo_capture.h"
#include "capture/structured_light_capture.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/safe_path.h"

namespace facerig {

namespace fs = std::filesystem;

const char* TakeFrameKindName(TakeFrameKind kind) {
  switch (kind) {
    case TakeFrameKind::kMesh:
      return "mesh";
    case TakeFrameKind::kStereo:
      return "stereo";
    case TakeFrameKind::kStructuredLight:
      return "structured_light";
    case TakeFrameKind::kMultiview:
      return "multiview";
  }
  return "mesh";
}

namespace {

bool IsMeshFile(const fs::path& p) {
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return std::tolower(c); });
  return ext == ".ply" || ext == ".obj" || ext == ".stl" || ext == ".off";
}

// The capture kind of a folder, or false when it is none.
bool CaptureKind(const fs::path& d, TakeFrameKind* kind) {
  std::error_code ec;
  const bool calib = fs::is_regular_file(d / "calibration.yml", ec);
  if (calib && fs::exists(d / "left.png", ec) && fs::exists(d / "right.png", ec)) {
    *kind = TakeFrameKind::kStereo;
    return true;
  }
  if (calib && fs::is_directory(d / "cam0", ec) && fs::is_directory(d / "cam1", ec)) {
    *kind = TakeFrameKind::kStructuredLight;
    return true;
  }
  if (fs::is_directory(d / "images", ec)) {
    *kind = TakeFrameKind::kMultiview;
    return true;
  }
  return false;
}

}  // namespace

std::vector<TakeFrame> ListTakeFrames(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IoError("take folder not found, " + dir + "; pass a folder of frame meshes or captures");
  std::vector<fs::path> entries;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    entries.push_back(it->path());
  std::sort(entries.begin(), entries.end());
  std::vector<TakeFrame> frames;
  for (const auto& p : entries) {
    if (p.filename().string().front() == '.') continue;
    TakeFrame f;
    f.path = p.string();
    if (fs::is_directory(p, ec)) {
      if (!CaptureKind(p, &f.kind)) continue;
      f.name = p.filename().string();
    } else if (IsMeshFile(p)) {
      f.name = p.stem().string();
    } else {
      continue;
    }
    if (!frames.empty() && frames.front().kind != f.kind)
      throw InvalidInput("take mixes " + std::string(TakeFrameKindName(frames.front().kind)) +
                         " frames ('" + frames.front().name + "') and " +
                         TakeFrameKindName(f.kind) + " frames ('" + f.name + "'), " + dir +
                         "; give one kind of frame per take");
    frames.push_back(f);
  }
  if (frames.empty())
    throw InvalidInput("take has no frames (no mesh files or capture folders), " + dir +
                       "; put one mesh or capture folder per frame in it");
  std::vector<std::string> names;
  for (const auto& f : frames) names.push_back(f.name);
  CheckFileStems(names, "take frame name", dir);
  return frames;
}

Mesh LoadTakeFrame(const TakeFrame& frame, double mm_per_unit) {
  switch (frame.kind) {
    case TakeFrameKind::kMesh: {
      ReadMeshOptions ro;
      ro.scale = mm_per_unit;
      return ReadMesh(frame.path, ro);
    }
    case TakeFrameKind::kStereo:
      return CaptureStereo(frame.path);
    case TakeFrameKind::kStructuredLight:
      return CaptureStructuredLight(frame.path);
    case TakeFrameKind::kMultiview:
      return CaptureMultiview(frame.path);
  }
  return {};
}

}  // namespace facerig
