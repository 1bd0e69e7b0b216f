#include <sstream>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "core/progress.h"
#include "fixtures/synth_dataset.h"
#include "fixtures/synthface.h"

namespace facerig {

int RunSynth(int argc, char** argv) {
  CLI::App app{"Write a built-in synthetic face: neutral and expression meshes, ground-truth "
               "landmarks, and rendered stereo / structured-light / multi-view captures "
               "(see docs/pipeline.md)",
               "facerig synth"};
  std::string out;
  SynthDatasetOptions options;
  std::string expressions;
  bool no_captures = false, no_obj = false;
  app.add_option("--out", out, "Output folder (created if missing)")->required();
  std::ostringstream ids;
  for (const auto& n : BuiltinIdentityNames()) ids << (ids.tellp() ? ", " : "") << n;
  app.add_option("--identity", options.identity_name, "Built-in identity: " + ids.str());
  app.add_option("--identity-index", options.identity_index, "Built-in identity by index")
      ->check(CLI::Range(0, NumBuiltinIdentities() - 1));
  app.add_option("--resolution", options.face.resolution, "Target vertex count")
      ->check(CLI::Range(2000, 2000000));
  app.add_option("--texture-size", options.face.texture_size, "Texture size in pixels");
  app.add_option("--expressions", expressions,
                 "Comma-separated expression names to write (default: all)");
  app.add_option("--weight", options.expression_weight, "Weight of each expression, (0, 1]");
  app.add_flag("--no-captures", no_captures, "Do not render the capture rigs");
  app.add_flag("--no-obj", no_obj, "Do not write neutral.obj with texture");
  AddVerbosityFlags(app);
  return RunCommand("synth", app, argc, argv, [&] {
    std::stringstream ss(expressions);
    for (std::string name; std::getline(ss, name, ',');)
      if (!name.empty()) options.expressions.push_back(name);
    options.captures = !no_captures;
    options.write_obj = !no_obj;
    WriteSynthDataset(out, options);
    LogInfo("synth: wrote " + out);
  });
}

}  // namespace facerig
