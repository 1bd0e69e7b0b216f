// The facerig commands: one Run<Command>(argc, argv) per command (argv[0] is the command
// name), each only parsing options and calling the library. See PIPELINE.md.
#pragma once

#include <string>
#include <vector>

namespace facerig {

struct CommandEntry {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);
};

/// The commands that exist, in pipeline order.
const std::vector<CommandEntry>& Commands();

int RunInfo(int argc, char** argv);
int RunSynth(int argc, char** argv);
int RunDemo(int argc, char** argv);

/// Library side of `facerig info`: the JSON summary of a mesh or facerig file.
std::string InfoJson(const std::string& path);

/// Library side of `facerig demo`.
void RunDemoImpl(const std::string& out);

}  // namespace facerig
