// `facerig demo`: the whole pipeline on built-in synthetic faces, through the runner of
// `facerig run` (cli/pipeline.h).
//
// Writes the inputs (inputs/actor: identity 0 with its expressions, ground-truth landmarks and
// rendered captures; inputs/take: a performance of the same face, head moving, captured by a
// structured-light rig frame by frame, with its truth; inputs/target: identity 3 at another
// resolution with its expressions), two pipeline files, and runs them:
//  - pipeline_scan.json -> scan/: the actor's structured-light capture -> clean -> landmarks ->
//    sample -> segment -> fit, scored against the true surface and landmarks;
//  - stereo/: the actor's stereo capture -> clean (the scan track's options, spike rule at 12
//    median edges), and a
//    "scan accuracy" stage scoring both captures and both cleaned scans the same way (median,
//    p95 and coverage over the true surface seen by both cameras of each rig);
//  - pipeline.json -> .: the actor mesh -> clean -> landmarks -> sample -> segment -> fit; the
//    take tracked with that rig (features and head pose scored against the take's truth) ->
//    eval; the target -> clean -> landmarks -> correspond -> fit -> retarget -> animation.glb,
//    scored against the take's weights on the target's own expression shapes; actor.glb and
//    report.html.
// report.json / report.md of the main run list the synth stages and the scan run's stages first.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "capture/clean_mesh.h"
#include "capture/stereo_capture.h"
#include "capture/surface_distance.h"
#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/pipeline.h"
#include "cli/stage_common.h"
#include "core/atomic_file.h"
#include "core/camera.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "fixtures/synth_dataset.h"
#include "fixtures/synth_take.h"
#include "fixtures/synth_take_writer.h"
#include "fixtures/synthface.h"

namespace facerig {
namespace {

using Clock = StageClock;

// The demo's take: frames and the scale of its cameras (0.5: 640x480).
constexpr int kDemoTakeFrames = 30;
constexpr double kDemoTakeCameraScale = 0.5;

// The first stage whose name is `name`, or null.
const nlohmann::json* FindStage(const nlohmann::json& report, const std::string& name) {
  for (const auto& s : report["stages"])
    if (s.value("stage", std::string()) == name) return &s;
  return nullptr;
}

double At(const nlohmann::json* stage, const nlohmann::json::json_pointer& p) {
  if (!stage || !stage->contains(p) || !stage->at(p).is_number()) return NAN;
  return stage->at(p).get<double>();
}

// Distance of `scan` to the true surface over `region` (capture protocol of docs/accuracy/capture.md):
// median / p95 / mean (mm) and coverage (share of the region's area within 2 mm).
nlohmann::json Accuracy(const Mesh& scan, const Mesh& truth, const std::vector<bool>& region) {
  const SurfaceDistanceReport r = MeasureSurfaceDistance(scan, truth, region);
  return {{"distance_to_truth_mm", {{"median", r.median_mm}, {"p95", r.p95_mm}, {"mean", r.mean_mm}}},
          {"coverage", r.coverage},
          {"vertices", scan.num_vertices()}};
}

}  // namespace

void RunDemoImpl(const std::string& out) {
  const auto start = Clock::now();
  MakeDirectories(out);
  nlohmann::json extra = nlohmann::json::array();
  const StageLog log{extra, "demo"};
  auto stage = [&](const std::string& name, Clock::time_point t0, nlohmann::json details) {
    log.Done(name, t0, std::move(details));
  };

  // Inputs: the actor (built-in identity 0) with its expressions and rendered captures; the
  // target (identity 3, another resolution and topology) with its expressions as truth.
  auto t0 = Clock::now();
  SynthDatasetOptions actor;
  actor.identity_index = 0;
  actor.face.resolution = 30000;
  const std::string actor_dir = JoinPath(out, "inputs/actor");
  WriteSynthDataset(actor_dir, actor);
  stage("synth (actor)", t0, {{"out", actor_dir}, {"identity", BuiltinIdentity(0).name}});
  t0 = Clock::now();
  SynthDatasetOptions target = actor;
  target.identity_index = 3;
  target.face.resolution = 24000;
  target.captures = false;
  target.write_obj = false;
  const std::string target_dir = JoinPath(out, "inputs/target");
  WriteSynthDataset(target_dir, target);
  stage("synth (target)", t0, {{"out", target_dir}, {"identity", BuiltinIdentity(3).name}});

  // The actor's performance: a take of the same face (its expressions eased in and out, the
  // head moving), captured by a structured-light rig with half-size cameras.
  t0 = Clock::now();
  SynthTakeOptions take;
  take.identity_index = actor.identity_index;
  take.face = actor.face;
  take.frames = kDemoTakeFrames;
  SynthTakeWriteOptions take_write;
  take_write.stereo = false;
  take_write.meshes = false;
  take_write.camera_scale = kDemoTakeCameraScale;
  take_write.structured_light_rig.imaging.supersample = 1;
  const std::string take_dir = JoinPath(out, "inputs/take");
  WriteSynthTake(take_dir, MakeSynthTake(take), take_write);
  stage("synth (take)", t0,
        {{"out", take_dir}, {"frames", take.frames}, {"capture", "structured_light"},
         {"camera_scale", kDemoTakeCameraScale}});
  const nlohmann::json scan_config = {
      {"format", "facerig.pipeline"},
      {"version", 1},
      {"out", "scan"},
      {"actor",
       {{"capture", {{"structured_light", "inputs/actor/captures/structured_light"}}},
        {"surface_truth", "inputs/actor/neutral.ply"},
        {"landmarks_truth", "inputs/actor/landmarks_gt.json"}}},
      // Scans decimate well: keep the demo quick.
      {"stages", {{"clean", {{"target_vertices", 60000}}}, {"viewer", false}}}};
  const nlohmann::json config = {
      {"format", "facerig.pipeline"},
      {"version", 1},
      {"out", "."},
      {"actor",
       {{"mesh", "inputs/actor/neutral.ply"},
        {"landmarks_truth", "inputs/actor/landmarks_gt.json"},
        {"motion",
         {{"take", "inputs/take/structured_light"}, {"truth", "inputs/take/take.json"}}}}},
      {"target",
       {{"mesh", "inputs/target/neutral.ply"},
        {"landmarks_truth", "inputs/target/landmarks_gt.json"},
        {"truth", {{"shapes", "inputs/target/expressions"}}}}},
      {"stages", {{"sample", {{"count", 300}}}, {"retarget", {{"transfer", "local"}}}}}};
  const std::string scan_path = JoinPath(out, "pipeline_scan.json"), main_path = JoinPath(out, "pipeline.json");
  WriteTextFileAtomically(scan_path, scan_config.dump(2) + "\n");
  WriteTextFileAtomically(main_path, config.dump(2) + "\n");

  // The scan track, then the main run with the synth and scan stages first in its report.
  PipelineRunOptions scan_options;
  scan_options.log_prefix = "demo: scan";
  const nlohmann::json scan_report = RunPipeline(ReadPipelineConfig(scan_path), scan_options);
  for (nlohmann::json s : scan_report["stages"]) {
    s["stage"] = "scan: " + s.value("stage", std::string());
    extra.push_back(s);
  }

  // The stereo track: capture and clean only (the rig continues from the structured-light
  // scan, the more accurate of the two), then both captures scored the same way.
  t0 = Clock::now();
  const std::string stereo_dir = JoinPath(out, "stereo");
  MakeDirectories(stereo_dir);
  const std::string stereo_capture = JoinPath(actor_dir, "captures/stereo");
  const Mesh stereo_scan = CaptureStereo(stereo_capture);
  WriteMesh(JoinPath(stereo_dir, "scan.ply"), stereo_scan);
  stage("stereo: capture", t0,
        {{"out", JoinPath(stereo_dir, "scan.ply")},
         {"vertices", stereo_scan.num_vertices()},
         {"faces", stereo_scan.num_faces()}});
  t0 = Clock::now();
  Mesh stereo_clean = stereo_scan;
  CleanOptions clean_options;
  clean_options.target_vertices = scan_config["stages"]["clean"]["target_vertices"].get<int>();
  // The stereo scan's border along the grazing sides is long thin triangles by nature (mesh
  // edges up to 24 pixel footprints); the default spike rule (4 local median edges) trims
  // them and the strips it cuts off (coverage 91.8% -> 86.7%); 12 still trims real spikes.
  clean_options.spike_threshold = 12.0;
  const CleanReport stereo_clean_report = CleanMesh(stereo_clean, clean_options);
  WriteMesh(JoinPath(stereo_dir, "clean.ply"), stereo_clean);
  WriteTextFileAtomically(
      JoinPath(stereo_dir, "clean_report.json"),
      CleanReportFile(stereo_clean_report, JoinPath(stereo_dir, "scan.ply"), JoinPath(stereo_dir, "clean.ply")).dump(2) +
          "\n");
  WriteImageAtomically(JoinPath(stereo_dir, "clean_preview.png"), RenderPreview(stereo_clean));
  stage("stereo: clean", t0, CleanStageDetails(stereo_clean_report, stereo_clean, JoinPath(stereo_dir, "clean.ply")));
  t0 = Clock::now();
  {
    const Mesh truth = ReadMesh(JoinPath(actor_dir, "neutral.ply"));
    const StereoCalibration sc =
        ReadStereoCalibrationYaml(JoinPath(stereo_capture, "calibration.yml"));
    const StructuredLightCalibration slc = ReadStructuredLightCalibrationYaml(
        JoinPath(actor_dir, "captures/structured_light/calibration.yml"));
    const std::vector<bool> stereo_region = FacesVisibleFrom(truth, {sc.left, sc.right}, 2);
    const std::vector<bool> sl_region = FacesVisibleFrom(truth, {slc.cam0, slc.projector}, 2);
    const std::string scan_actor = JoinPath(out, "scan/actor");
    stage("scan accuracy", t0,
          {{"visible",
            "true faces seen by both cameras of the rig (stereo: left + right; structured "
            "light: cam0 + projector); coverage: share of their area within 2 mm of the scan"},
           {"structured_light",
            {{"capture", Accuracy(ReadMesh(JoinPath(scan_actor, "scan.ply")), truth, sl_region)},
             {"clean", Accuracy(ReadMesh(JoinPath(scan_actor, "clean.ply")), truth, sl_region)}}},
           {"stereo",
            {{"capture", Accuracy(stereo_scan, truth, stereo_region)},
             {"clean", Accuracy(stereo_clean, truth, stereo_region)}}}});
  }

  PipelineRunOptions options;
  options.log_prefix = "demo";
  options.title = "demo: actor '" + BuiltinIdentity(0).name + "' retargeted onto '" +
                  BuiltinIdentity(3).name + "'";
  options.extra_stages = extra;
  options.extra_previews = {{"scan/actor/clean_preview.png", "scan track: the cleaned scan"},
                            {"scan/actor/landmarks.png", "scan track: landmarks"},
                            {"stereo/clean_preview.png", "stereo: the cleaned scan"}};
  const nlohmann::json report = RunPipeline(ReadPipelineConfig(main_path), options);

  using P = nlohmann::json::json_pointer;
  const nlohmann::json* eval = FindStage(report, "actor: eval");
  const nlohmann::json* track = FindStage(report, "actor: track");
  const nlohmann::json* ret = FindStage(report, "retarget + export");
  const nlohmann::json* acc = FindStage(report, "scan accuracy");
  std::printf(
      "demo: tracked %d frames: moving features mean %.3f mm, p95 %.3f mm, head pose within "
      "%.3f deg / %.3f mm; rig error: mean %.3f mm, p95 %.3f mm, max %.3f mm; "
      "retargeted onto '%s': mean %.3f mm, p95 %.3f mm; cleaned scans: structured light "
      "median %.3f mm, coverage %.1f%%; stereo median %.3f mm, coverage %.1f%%; "
      "%.1f s in all; report %s\n",
      track ? track->value("frames", 0) : 0,
      At(track, P("/error_vs_truth_mm/features_moving/mean_mm")),
      At(track, P("/error_vs_truth_mm/features_moving/p95_mm")),
      At(track, P("/error_vs_truth_mm/head_pose/max_deg")),
      At(track, P("/error_vs_truth_mm/head_pose/max_mm")), At(eval, P("/summary/mean_mm")),
      At(eval, P("/summary/p95_mm")), At(eval, P("/summary/max_mm")), BuiltinIdentity(3).name.c_str(),
      At(ret, P("/error_vs_truth_mm/mean_mm")), At(ret, P("/error_vs_truth_mm/p95_mm")),
      At(acc, P("/structured_light/clean/distance_to_truth_mm/median")),
      100 * At(acc, P("/structured_light/clean/coverage")),
      At(acc, P("/stereo/clean/distance_to_truth_mm/median")),
      100 * At(acc, P("/stereo/clean/coverage")), SecondsSince(start), JoinPath(out, "report.json").c_str());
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
