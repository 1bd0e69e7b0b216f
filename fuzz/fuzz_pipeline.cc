// libFuzzer target: the pipeline file parser of `facerig run` (cli/pipeline.h,
// ParsePipelineConfig). Paths resolve against a small fixed tree in the fuzz temp folder, so
// inputs can get past the existence checks: actor.ply, target.ply, landmarks.json,
// motion.json, shapes/{smile_l,jaw_open}.ply, target_shapes/{smile_l,jaw_open}.ply,
// frames/f0.ply, captures/ (seeds: facerig_fuzz_seeds, "pipeline"). The frame names of a
// parsed file must never give a per-frame file outside the output folder.
#include <filesystem>

#include "cli/pipeline.h"
#include "fuzz/fuzz_common.h"

namespace {

const std::string& Tree() {
  static const std::string dir = [] {
    namespace fs = std::filesystem;
    const std::string root = facerig::fuzz::TempDir() + "/pipeline";
    for (const char* d : {"shapes", "target_shapes", "frames", "captures"}) fs::create_directories(root + "/" + d);
    for (const char* f : {"actor.ply", "target.ply", "landmarks.json", "motion.json", "shapes/smile_l.ply",
                          "shapes/jaw_open.ply", "target_shapes/smile_l.ply", "target_shapes/jaw_open.ply",
                          "frames/f0.ply"})
      std::ofstream(root + "/" + f) << "x";
    return root;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facerig::fuzz;
  const std::string text(View(data, size));
  ExpectOnlyFacerigErrors([&] {
    const facerig::PipelineConfig config =
        facerig::ParsePipelineConfig(text, "pipeline.json", Tree());
    // Blendshape frame names a parsed file accepts never give a path outside the output.
    std::vector<std::string> names;
    for (const auto& f : config.actor.motion.frames) names.push_back(f.name);
    ExpectFramePathsInsideOutput(names);
  });
  return 0;
}
