// `facerig track`: a take (a folder of frame meshes or capture folders) into the actor's
// feature motion in the rig's frame, with the head pose per frame (track/track_take.h).
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/track_outputs.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "core/safe_path.h"
#include "retarget/motion_io.h"
#include "rig/evaluate.h"
#include "rig/rig.h"
#include "track/take_frames.h"
#include "track/track_take.h"

namespace facerig {
namespace fs = std::filesystem;

namespace {

// A mesh per frame (the rig's topology) into a fresh folder, renamed into place at the end:
// all frames or none. `dir` must not exist or be empty.
class MeshFolderWriter {
 public:
  explicit MeshFolderWriter(std::string dir) : dir_(std::move(dir)) {
    // "rom/" and "rom" name the same folder; the temporary one goes beside it, not inside.
    while (dir_.size() > 1 && dir_.back() == '/') dir_.pop_back();
    std::error_code ec;
    if (fs::exists(dir_, ec) && !(fs::is_directory(dir_, ec) && fs::is_empty(dir_, ec)))
      throw InvalidInput("mesh folder exists and is not empty, " + dir_ +
                         "; give a new folder (frames are written all or none)");
    tmp_ = dir_ + ".tmp-" + std::to_string(::getpid());
    fs::remove_all(tmp_, ec);
    MakeDirectories(tmp_);
  }
  ~MeshFolderWriter() {
    std::error_code ec;
    if (!tmp_.empty()) fs::remove_all(tmp_, ec);
  }
  void Write(const std::string& name, const Mesh& mesh) {
    WriteMesh(PathInFolder(tmp_, name, ".ply", "take frame name", dir_), mesh);
  }
  void Commit() {
    std::error_code ec;
    fs::remove(dir_, ec);  // an empty folder given by the user
    fs::rename(tmp_, dir_, ec);
    if (ec) throw IoError("cannot move the meshes into " + dir_ + " (" + ec.message() + ")");
    tmp_.clear();
  }

 private:
  std::string dir_, tmp_;
};

// --frames FIRST:COUNT: that many frames from FIRST (0-based) of the take, all inside it.
std::vector<TakeFrame> FrameRange(const std::vector<TakeFrame>& frames, const std::string& range,
                                  const std::string& take) {
  const size_t colon = range.find(':');
  long first = -1, count = -1;
  try {
    size_t a = 0, b = 0;
    if (colon != std::string::npos) {
      first = std::stol(range.substr(0, colon), &a);
      count = std::stol(range.substr(colon + 1), &b);
    }
    if (colon == std::string::npos || a != colon || b != range.size() - colon - 1) first = -1;
  } catch (const std::exception&) {
    first = -1;
  }
  if (first < 0 || count < 1)
    throw InvalidInput("frame range '" + PrintableName(range) +
                       "' is not FIRST:COUNT (FIRST >= 0, COUNT >= 1), --frames; e.g. 0:50");
  if (first + count > static_cast<long>(frames.size()))
    throw InvalidInput("frame range " + range + " ends after the take's " +
                       std::to_string(frames.size()) + " frames, " + take +
                       "; give FIRST + COUNT <= the number of frames");
  return {frames.begin() + first, frames.begin() + first + count};
}

}  // namespace

int RunTrack(int argc, char** argv) {
  CLI::App app{
      "Track a take (a folder of frame meshes or capture folders, head moving) with "
      "the actor's rig: feature motion in the rig's frame and the head pose per frame",
      "facerig track"};
  std::string rig_path, take, out, meshes, dense, preview, report, frame_range, units = "mm";
  bool world = false;
  int max_bad = -1;
  TrackOptions options;
  app.add_option("--rig", rig_path, "The actor's .rig")->required();
  app.add_option("--take", take, "Take folder: one mesh file or capture folder per frame")
      ->required();
  app.add_option("--out", out, "Output facerig.motion (.json)")->required();
  app.add_option("--meshes", meshes, "Write the tracked mesh per frame (rig topology, eq. 6) here");
  app.add_option("--dense", dense,
                 "Write the rest mesh registered densely onto each frame (rig topology, beyond "
                 "eq. 6; what `fit --train` learns from) here");
  app.add_flag("--world", world, "Write --meshes / --dense in the take's frame (default: rig's)");
  app.add_option("--preview", preview, "PNG: scan and tracked surface (residual) of a few frames");
  app.add_option("--report", report, "JSON: per-frame residuals, flags and time per part");
  app.add_option("--frames", frame_range,
                 "Track only frames FIRST..FIRST+COUNT-1 of the take (0-based, name order), "
                 "FIRST:COUNT: a chunk of a take (facerig batch)");
  app.add_option("--units", units, "Units of the frame meshes: mm|cm|dm|m")->capture_default_str();
  app.add_option("--max-bad-frames", max_bad,
                 "Fail when more frames than this are flagged (-1: never)")
      ->capture_default_str();
  app.add_option("--iterations", options.frame.iterations, "Closest-point rounds per frame")
      ->capture_default_str();
  app.add_option("--max-distance", options.frame.max_distance_mm,
                 "Reject correspondences farther than this (mm)")
      ->capture_default_str();
  app.add_flag("--landmarks-every-frame", options.landmarks_every_frame,
               "Detect the fiducials on every frame and pull the rig's onto them (else only on "
               "frames that start afresh)");
  app.add_option("--flag-p95", options.flag_p95_mm, "Flag a frame whose residual p95 is above (mm)")
      ->capture_default_str();
  AddVerbosityFlags(app);
  return RunCommand("track", app, argc, argv, [&] {
    const Rig rig = ReadRig(rig_path);
    const double scale = UnitsToMillimetres(units);
    std::vector<TakeFrame> frames = ListTakeFrames(take);
    if (!frame_range.empty()) frames = FrameRange(frames, frame_range, take);
    std::vector<std::string> names;
    for (const auto& f : frames) names.push_back(f.name);
    std::unique_ptr<MeshFolderWriter> mesh_out, dense_out;
    options.dense = !dense.empty();
    const TrackResult r = TrackTake(
        rig, names,
        [&](int i) { return LoadCheckedTakeFrame(frames[i], scale); },
        options);
    if (max_bad >= 0 && r.flagged > max_bad)
      throw InvalidInput(std::to_string(r.flagged) +
                         " frames flagged (more than --max-bad-frames " + std::to_string(max_bad) +
                         "), " + take + "; see --report for which");
    const RigEvaluator eval(rig);
    if (!meshes.empty()) {
      MeshFolderWriter w(meshes);
      for (const auto& f : r.frames)
        w.Write(f.name, PosedRigMesh(rig, eval.Apply(f.displacements), world ? &f.pose : nullptr));
      w.Commit();
    }
    if (!dense.empty()) {
      MeshFolderWriter w(dense);
      for (const auto& f : r.frames)
        w.Write(f.name, PosedRigMesh(rig, f.dense, world ? &f.pose : nullptr));
      w.Commit();
    }
    if (!preview.empty()) WriteImageAtomically(preview, TrackPreview(rig, frames, scale, r));
    if (!report.empty())
      WriteTextFileAtomically(
          report, TrackReport(r, take, TakeFrameKindName(frames[0].kind)).dump(2) + "\n");
    WriteMotion(out, TrackedMotion(rig, r));
    LogInfo("track: " + std::to_string(r.frames.size()) + " frames (" + std::to_string(r.flagged) +
            " flagged) -> " + out);
  });
}

}  // namespace facerig
