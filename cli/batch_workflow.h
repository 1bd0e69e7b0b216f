// `facerig batch`'s side of the Snakemake workflow (batch/Snakefile): the workflow's config
// (every job's inputs, frame chunks and arguments, from a manifest) and the snakemake command
// line that runs it locally or on Slurm. facerig schedules nothing itself.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli/batch_manifest.h"

namespace facerig {

/// The workflow config (`facerig.batch_config` JSON, docs/pipeline.md): paths absolute, each
/// take's frames listed and cut into chunks of manifest.chunk_frames, each stage's arguments.
/// Throws what ListTakeFrames throws for a take folder without frames.
nlohmann::json BatchConfig(const BatchManifest& manifest, const std::string& facerig_binary);

struct SnakemakeOptions {
  /// Local: cores Snakemake may use (default: the machine's); Slurm: cores for local rules.
  int cores = DefaultCores();
  static int DefaultCores();
  bool slurm = false;
  /// Slurm: jobs submitted at once, partition ("" = the cluster's default).
  int jobs = 100;
  std::string partition;
  bool dry_run = false;
  /// Snakemake without its progress and rule lines (errors only).
  bool quiet = false;
  int retries = 0;
  bool Check() const;
};

/// argv of the snakemake run of the workflow in `out` (its Snakefile and config.json).
std::vector<std::string> SnakemakeCommand(const std::string& out, const SnakemakeOptions& options);

/// The Snakefile to copy into a batch folder: `explicit_path` when given, else
/// <binary's folder>/../share/facerig/batch/Snakefile, else the source tree's batch/Snakefile.
/// Throws IoError when none exists.
std::string LocateSnakefile(const std::string& explicit_path, const std::string& binary);

/// Runs argv (PATH lookup) with USER set, waits; its exit code (127 when it cannot start).
int RunProgram(const std::vector<std::string>& argv);

}  // namespace facerig
