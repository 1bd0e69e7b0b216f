// The batch manifest (`facerig.batch` JSON, docs/pipeline.md "Batch manifest"): a capture day
// of actors (a neutral mesh or capture, an optional ROM take, takes) and targets, with options
// per stage and resources per stage, for `facerig batch`. Names become folders, so each is a
// safe file stem (core/safe_path.h) and unique among its kind; relative paths are relative to
// the manifest's folder.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace facerig {

struct BatchTake {
  std::string name;
  /// A take folder `facerig track` reads (mesh files or capture folders, one per frame).
  std::string frames;
};

struct BatchActor {
  std::string name;
  /// Either a neutral mesh, or a capture folder of kind `capture_kind` (a `facerig capture`
  /// input flag without its dashes: structured-light, stereo, multiview, colmap).
  std::string neutral, capture, capture_kind;
  /// Optional range-of-motion take (tracked and joined like a take, not retargeted).
  std::string rom;
  std::vector<BatchTake> takes;
};

struct BatchTarget {
  std::string name, mesh;
};

/// Per-stage job resources (Snakemake threads, resources mem_mb and runtime); 0: the
/// workflow's default.
struct BatchResources {
  int threads = 0, mem_mb = 0, runtime_min = 0;
};

struct BatchManifest {
  std::vector<BatchActor> actors;
  std::vector<BatchTarget> targets;
  /// Frames per `facerig track` job.
  static constexpr int kDefaultChunkFrames = 50;
  int chunk_frames = kDefaultChunkFrames;
  /// Per stage (BatchStages()), extra command-line arguments, in manifest order.
  std::map<std::string, std::vector<std::string>> args;
  std::map<std::string, BatchResources> resources;
};

/// The stages that take options and resources: each one `facerig` command of the workflow.
const std::vector<std::string>& BatchStages();

/// The `facerig` command a stage runs ("motion_join" -> "motion-join").
std::string BatchStageCommand(const std::string& stage);

/// Parses a manifest; `where` names it in messages, `base_dir` resolves relative paths.
/// Throws InvalidInput (bad JSON, format, keys, types, names) or IoError (a path that does not
/// exist), one line naming the key.
BatchManifest ParseBatchManifest(const std::string& text, const std::string& where,
                                 const std::string& base_dir);

/// Reads and parses the manifest file `path`.
BatchManifest ReadBatchManifest(const std::string& path);

}  // namespace facerig
