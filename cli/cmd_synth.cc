#include <sstream>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "core/errors.h"
#include "core/progress.h"
#include "core/safe_path.h"
#include "fixtures/synth_dataset.h"
#include "fixtures/synth_take.h"
#include "fixtures/synth_take_writer.h"
#include "fixtures/synthface.h"

namespace facerig {
namespace {

std::vector<std::string> SplitList(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream ss(text);
  for (std::string name; std::getline(ss, name, ',');)
    if (!name.empty()) out.push_back(name);
  return out;
}

// --captures: "stereo", "structured_light" (comma-separated) or "none".
void ParseCaptures(const std::string& text, SynthTakeWriteOptions& w) {
  w.stereo = w.structured_light = false;
  for (const std::string& c : SplitList(text)) {
    if (c == "stereo") w.stereo = true;
    else if (c == "structured_light") w.structured_light = true;
    else if (c != "none")
      throw InvalidInput("unknown capture '" + c +
                         "', --captures; use stereo, structured_light (comma-separated) or none");
  }
}

}  // namespace

int RunSynth(int argc, char** argv) {
  CLI::App app{"Write a built-in synthetic face: neutral and expression meshes, ground-truth "
               "landmarks, and rendered stereo / structured-light / multi-view captures; or, "
               "with --take, a synthetic performance (see docs/pipeline.md)",
               "facerig synth"};
  std::string out, take_name, expressions, captures = "stereo,structured_light";
  SynthDatasetOptions options;
  SynthTakeOptions take;
  SynthTakeWriteOptions write;
  int resolution = 0, texture_size = -1, supersample = 0;
  double weight = 0;
  bool no_captures = false, no_obj = false, no_meshes = false;
  app.add_option("--out", out, "Output folder (created if missing)")->required();
  std::ostringstream ids;
  for (const auto& n : BuiltinIdentityNames()) ids << (ids.tellp() ? ", " : "") << n;
  app.add_option("--identity", options.identity_name, "Built-in identity: " + ids.str());
  app.add_option("--identity-index", options.identity_index, "Built-in identity by index")
      ->check(CLI::Range(0, NumBuiltinIdentities() - 1));
  app.add_option("--resolution", resolution,
                 "Target vertex count (default 50000; 20000 for a take)")
      ->check(CLI::Range(2000, 2000000));
  app.add_option("--texture-size", texture_size, "Texture size in pixels (default 1024; 512 "
                                                 "for a take)");
  app.add_option("--expressions", expressions,
                 "Comma-separated expression names to write, or to play in a take (default: "
                 "all; a take: jaw_open,smile_l,brow_raise,pucker,smile_r,blink_l)");
  app.add_option("--weight", weight, "Weight of each expression (a take: its peak), (0, 1]");
  app.add_flag("--no-captures", no_captures, "Do not render the capture rigs");
  app.add_flag("--no-obj", no_obj, "Do not write neutral.obj with texture");
  app.add_option("--take", take_name,
                 "Write a synthetic performance into OUT/takes/NAME instead of the face dataset");
  app.add_option("--frames", take.frames, "Take: number of frames (default 60)");
  app.add_option("--fps", take.fps, "Take: frame rate, sets the head motion's speed (30)");
  app.add_option("--seed", take.seed, "Take: seed of the head motion and the noise (1)");
  app.add_option("--max-yaw", take.max_yaw_deg, "Take: largest head yaw, degrees (15)");
  app.add_option("--max-pitch", take.max_pitch_deg, "Take: largest head pitch, degrees (10)");
  app.add_option("--max-roll", take.max_roll_deg, "Take: largest head roll, degrees (5)");
  app.add_option("--max-translation", take.max_translation_mm,
                 "Take: largest head translation per axis, mm (20)");
  app.add_option("--captures", captures,
                 "Take: captures per frame, comma-separated: stereo, structured_light, or none "
                 "(default both)");
  app.add_option("--camera-scale", write.camera_scale,
                 "Take: scale of camera image sizes and focal lengths, 0.2..1 (1)");
  app.add_option("--supersample", supersample,
                 "Take: anti-aliasing samples per pixel side of the cameras, 1, 3 or 5 (3)");
  app.add_flag("--no-meshes", no_meshes, "Take: do not write the scan-like meshes/");
  AddVerbosityFlags(app);
  return RunCommand("synth", app, argc, argv, [&] {
    if (take_name.empty()) {
      options.expressions = SplitList(expressions);
      if (resolution > 0) options.face.resolution = resolution;
      if (texture_size >= 0) options.face.texture_size = texture_size;
      if (weight != 0) options.expression_weight = weight;
      options.captures = !no_captures;
      options.write_obj = !no_obj;
      WriteSynthDataset(out, options);
      LogInfo("synth: wrote " + out);
      return;
    }
    CheckFileStem(take_name, "take name", "--take");
    take.identity_index = options.identity_index;
    take.identity_name = options.identity_name;
    take.expressions = SplitList(expressions);
    if (resolution > 0) take.face.resolution = resolution;
    if (texture_size >= 0) take.face.texture_size = texture_size;
    if (weight != 0) take.peak_weight = weight;
    ParseCaptures(no_captures ? "none" : captures, write);
    write.meshes = !no_meshes;
    if (supersample != 0) {
      if (supersample != 1 && supersample != 3 && supersample != 5)
        throw InvalidInput("supersample " + std::to_string(supersample) +
                           " is not 1, 3 or 5, --supersample; use an odd count up to 5");
      write.stereo_rig.imaging.supersample = supersample;
      write.structured_light_rig.imaging.supersample = supersample;
    }
    write.progress = true;
    CheckSynthTakeWriteOptions(write);
    const std::string dir = out + "/takes/" + take_name;
    WriteSynthTake(dir, MakeSynthTake(take), write);
    LogInfo("synth: wrote take " + dir);
  });
}

}  // namespace facerig
