// `facerig demo`: every stage that exists, on the built-in synthetic faces.
#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "core/atomic_file.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "core/topology.h"
#include "fixtures/synth_dataset.h"
#include "fixtures/synthface.h"

namespace facerig {
namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

}  // namespace

void RunDemoImpl(const std::string& out) {
  namespace fs = std::filesystem;
  MakeDirectories(out);
  nlohmann::json report;
  report["format"] = "facerig.report";
  report["version"] = 1;

  // Stage 1: the synthetic actor (identity 0) with its expressions and captures.
  auto t0 = Clock::now();
  SynthDatasetOptions synth;
  synth.identity_index = 0;
  synth.face.resolution = 50000;
  const std::string actor_dir = (fs::path(out) / "actor").string();
  LogInfo("demo: synth -> " + actor_dir);
  WriteSynthDataset(actor_dir, synth);
  report["stages"].push_back({{"stage", "synth"}, {"out", actor_dir}, {"seconds", Seconds(t0)}});

  // Preview: neutral and one expression, read back from the files the stage wrote.
  t0 = Clock::now();
  const Mesh neutral = ReadMesh((fs::path(actor_dir) / "neutral.ply").string());
  const Mesh smile = ReadMesh((fs::path(actor_dir) / "expressions" / "smile_l.ply").string());
  const Mesh jaw = ReadMesh((fs::path(actor_dir) / "expressions" / "jaw_open.ply").string());
  PreviewOptions po;
  const PinholeCamera cam = FramingCamera(neutral, po);
  const cv::Mat preview =
      SideBySide({RenderPreview(neutral, po, &cam), RenderPreview(smile, po, &cam),
                  RenderPreview(jaw, po, &cam)},
                 {"neutral", "smile_l", "jaw_open"});
  const std::string preview_path = (fs::path(out) / "preview_synth.png").string();
  WriteImageAtomically(preview_path, preview);
  report["stages"].push_back({{"stage", "preview"},
                              {"out", preview_path},
                              {"seconds", Seconds(t0)},
                              {"actor", ToJson(ComputeTopologyStats(neutral))}});

  WriteTextFileAtomically((fs::path(out) / "report.json").string(), report.dump(2) + "\n");
  LogInfo("demo: wrote " + out + "/report.json");
}

int RunDemo(int argc, char** argv) {
  CLI::App app{"Run every stage on the built-in synthetic faces and write previews and a report",
               "facerig demo"};
  std::string out = "out/demo";
  app.add_option("--out", out, "Output folder")->capture_default_str();
  AddVerbosityFlags(app);
  return RunCommand("demo", app, argc, argv, [&] { RunDemoImpl(out); });
}

}  // namespace facerig
