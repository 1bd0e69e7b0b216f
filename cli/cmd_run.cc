// `facerig run --config pipeline.json`: every stage for an actor and a target, from a
// pipeline file (docs/pipeline.md, "Pipeline file"; cli/pipeline.h).
#include <cstdio>
#include <nlohmann/json.hpp>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/pipeline.h"
#include "core/progress.h"

namespace facerig {

int RunRun(int argc, char** argv) {
  CLI::App app{"Run the whole pipeline from a pipeline file: capture -> clean -> landmarks -> "
               "sample -> segment -> fit for the actor, clean -> landmarks -> correspond -> fit "
               "for the target, then retarget -> export; every stage's file, report.json, "
               "report.md and report.html in one output folder",
               "facerig run"};
  std::string config_path, out;
  app.add_option("--config", config_path, "Pipeline file (facerig.pipeline JSON)")->required();
  app.add_option("--out", out, "Output folder (overrides the file's \"out\")");
  AddVerbosityFlags(app);
  return RunCommand("run", app, argc, argv, [&] {
    PipelineConfig config = ReadPipelineConfig(config_path);
    if (!out.empty()) config.out = out;
    const nlohmann::json report = RunPipeline(config);
    LogInfo("run: " + std::to_string(report["stages"].size()) + " stages in " +
            std::to_string(report.value("total_seconds", 0.0)).substr(0, 5) + " s -> " +
            config.out + "/report.json");
  });
}

}  // namespace facerig
