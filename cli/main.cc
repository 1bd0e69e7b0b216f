// facerig: from a face capture to an animatable rig, and retargeting onto other faces.
#include <opencv2/core/utils/logger.hpp>
#include <cstdio>
#include <cstring>
#include <string>

#include "cli/cli_common.h"
#include "cli/commands.h"

namespace facerig {

const std::vector<CommandEntry>& Commands() {
  static const std::vector<CommandEntry> commands = {
      {"synth", "write built-in synthetic faces, landmarks and camera captures", RunSynth},
      {"capture", "reconstruct a coloured face mesh from stereo, structured light, multi-view, "
                  "COLMAP or points", RunCapture},
      {"clean", "fix scan defects: islands, non-manifold elements, spikes, holes", RunClean},
      {"landmarks", "find fiducial landmarks (curvature, colour, dlib 68 points)", RunLandmarks},
      {"sample", "sample dense evenly spaced feature points", RunSample},
      {"segment", "segmentation mesh over the features, vertex-to-segment map", RunSegment},
      {"fit", "fit the rig: per-vertex weights over the features", RunFit},
      {"reconstruct", "apply a rig to feature motion, one mesh per frame", RunReconstruct},
      {"eval", "compare a rig's reconstruction with ground-truth meshes", RunEval},
      {"track", "track a take (one scan or capture per frame) into feature motion and head pose",
       RunTrack},
      {"motion-join", "join a take's chunks of tracked motion into one motion", RunMotionJoin},
      {"correspond", "place the actor's features on a target face", RunCorrespond},
      {"retarget", "drive the target's rig with the actor's motion; export glTF or meshes",
       RunRetarget},
      {"info", "print a JSON summary of a mesh or facerig file", RunInfo},
      {"run", "run the whole pipeline from a pipeline file (facerig.pipeline JSON)", RunRun},
      {"batch", "run a capture day (facerig.batch manifest) through Snakemake, locally or on Slurm",
       RunBatch},
      {"demo", "run every stage on the built-in synthetic faces", RunDemo},
  };
  return commands;
}

}  // namespace facerig

namespace {

void PrintUsage(std::FILE* out) {
  std::fprintf(out,
               "facerig %s: face capture to animatable rig, and expression retargeting\n\n"
               "Usage: facerig <command> [options]   (facerig <command> --help for details)\n\n"
               "Commands:\n",
               FACERIG_VERSION);
  for (const auto& c : facerig::Commands()) std::fprintf(out, "  %-12s %s\n", c.name, c.summary);
  std::fprintf(out, "\nLengths are millimetres. Exit codes: 0 ok, 1 bad input or failure, 2 bad usage.\n");
}

}  // namespace

int main(int argc, char** argv) {
  // facerig reports every problem in its own one-line error; OpenCV's log lines (e.g. a
  // warning before a failed imread) would break that contract.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  if (argc < 2) {
    PrintUsage(stderr);
    return facerig::kExitUsage;
  }
  const std::string cmd = argv[1];
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    PrintUsage(stdout);
    return facerig::kExitOk;
  }
  if (cmd == "--version" || cmd == "-V") {
    std::printf("facerig %s\n", FACERIG_VERSION);
    return facerig::kExitOk;
  }
  for (const auto& c : facerig::Commands()) {
    if (cmd == c.name) return c.run(argc - 1, argv + 1);
  }
  std::fprintf(stderr, "facerig: error: unknown command '%s'; see 'facerig --help'\n", cmd.c_str());
  return facerig::kExitUsage;
}
