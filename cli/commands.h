// The facerig commands: one Run<Command>(argc, argv) per command (argv[0] is the command
// name), each only parsing options and calling the library. See docs/pipeline.md.
#pragma once

#include <string>
#include <vector>

#include "core/mesh.h"

namespace facerig {

struct CommandEntry {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);
};

/// The commands that exist, in pipeline order.
const std::vector<CommandEntry>& Commands();

int RunSynth(int argc, char** argv);
int RunCapture(int argc, char** argv);
int RunClean(int argc, char** argv);
int RunLandmarks(int argc, char** argv);
int RunSample(int argc, char** argv);
int RunSegment(int argc, char** argv);
int RunFit(int argc, char** argv);
int RunReconstruct(int argc, char** argv);
int RunEval(int argc, char** argv);
int RunCorrespond(int argc, char** argv);
int RunRetarget(int argc, char** argv);
int RunTrack(int argc, char** argv);
int RunInfo(int argc, char** argv);
int RunMotionJoin(int argc, char** argv);
int RunBatch(int argc, char** argv);
int RunRun(int argc, char** argv);
int RunDemo(int argc, char** argv);

/// Mesh files of a folder (sorted) or a list of files; throws InvalidInput when empty.
std::vector<std::string> ExpandMeshList(const std::vector<std::string>& inputs);
/// A frame's name: its file name without extension.
std::string FrameName(const std::string& path);
/// Writes a frontal PNG preview of `mesh` to `path` unless `path` is empty.
void WritePreviewIfAsked(const std::string& path, const Mesh& mesh);

/// Library side of `facerig info`: the JSON summary of a mesh or facerig file.
std::string InfoJson(const std::string& path);

/// Library side of `facerig demo`.
void RunDemoImpl(const std::string& out);

}  // namespace facerig
