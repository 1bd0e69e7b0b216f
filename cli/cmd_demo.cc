// `facerig demo`: every stage that exists, on the built-in synthetic faces.
//
// Two tracks, each scored against the synthetic ground truth:
//  - scan: the actor's structured-light capture -> capture -> clean -> landmarks; reports the
//    reconstruction's surface distance and the landmark errors;
//  - rig: the actor's mesh (known topology, so its expressions are exact truth) -> clean ->
//    landmarks -> sample -> segment -> fit -> reconstruct every expression from its features
//    -> eval.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "capture/clean_mesh.h"
#include "capture/structured_light_capture.h"
#include "capture/surface_distance.h"
#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/viewer_report.h"  // issue 9: report.html (see the block before report.json)
#include "core/atomic_file.h"
#include "core/camera.h"
#include "core/errors.h"
#include "core/landmark_names.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "core/topology.h"
#include "fixtures/synth_dataset.h"
#include "fixtures/synthface.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/expressive_region.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "landmarks/preview.h"
#include "landmarks/sample_features.h"
#include "rig/evaluate.h"
#include "rig/fit_rig.h"
#include "rig/reconstruct.h"
#include "rig/rig.h"
#include "rig/segment.h"
#include "rig/segments_io.h"
#include "retarget/correspond.h"
#include "retarget/export_gltf.h"
#include "retarget/transfer_motion.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) {
  return std::chrono::duration<double>(Clock::now() - since).count();
}

std::string Path(const std::string& dir, const std::string& name) {
  return (fs::path(dir) / name).string();
}

// Landmark errors (mm) against the synthetic ground truth, by name.
nlohmann::json LandmarkErrors(const std::vector<Landmark>& found,
                              const std::vector<GroundTruthLandmark>& truth) {
  nlohmann::json j = nlohmann::json::object();
  double sum = 0, worst = 0;
  int n = 0, missing = 0;
  for (const auto& gt : truth) {
    const Landmark* hit = nullptr;
    for (const auto& l : found)
      if (l.name == gt.name && l.found()) hit = &l;
    if (!hit) {
      j["per_landmark_mm"][gt.name] = nullptr;
      ++missing;
      continue;
    }
    const double e = (hit->position - gt.position).norm();
    j["per_landmark_mm"][gt.name] = e;
    sum += e;
    worst = std::max(worst, e);
    ++n;
  }
  j["mean_mm"] = n ? sum / n : 0.0;
  j["max_mm"] = worst;
  j["missing"] = missing;
  return j;
}

void Stage(nlohmann::json& report, const std::string& name, Clock::time_point t0,
           nlohmann::json details = nlohmann::json::object()) {
  details["stage"] = name;
  details["seconds"] = Seconds(t0);
  LogInfo("demo: " + name + " (" + std::to_string(Seconds(t0)).substr(0, 5) + " s)");
  report["stages"].push_back(details);
}

}  // namespace

void RunDemoImpl(const std::string& out) {
  const auto start = Clock::now();
  MakeDirectories(out);
  nlohmann::json report;
  report["format"] = "facerig.report";
  report["version"] = 1;

  // synth: the actor (built-in identity 0) with its expressions and rendered captures.
  auto t0 = Clock::now();
  SynthDatasetOptions synth;
  synth.identity_index = 0;
  synth.face.resolution = 30000;
  const std::string actor_dir = Path(out, "actor");
  WriteSynthDataset(actor_dir, synth);
  const SynthFace truth = GenerateSynthFace(BuiltinIdentity(0), {}, synth.face);
  Stage(report, "synth", t0, {{"out", actor_dir}});

  // Preview of the actor: neutral and two expressions.
  {
    const Mesh smile = ReadMesh(Path(actor_dir, "expressions/smile_l.ply"));
    const Mesh jaw = ReadMesh(Path(actor_dir, "expressions/jaw_open.ply"));
    PreviewOptions po;
    const PinholeCamera cam = FramingCamera(truth.mesh, po);
    WriteImageAtomically(Path(out, "preview_synth.png"),
                         SideBySide({RenderPreview(truth.mesh, po, &cam),
                                     RenderPreview(smile, po, &cam), RenderPreview(jaw, po, &cam)},
                                    {"neutral", "smile_l", "jaw_open"}));
  }

  // ---- scan track -------------------------------------------------------------------------
  const std::string scan_dir = Path(out, "scan");
  MakeDirectories(scan_dir);
  t0 = Clock::now();
  Mesh scan = CaptureStructuredLight(Path(actor_dir, "captures/structured_light"));
  WriteMesh(Path(scan_dir, "scan.ply"), scan);
  Stage(report, "capture (structured light)", t0,
        {{"out", Path(scan_dir, "scan.ply")}, {"vertices", scan.num_vertices()}});

  t0 = Clock::now();
  CleanOptions clean_options;
  clean_options.target_vertices = 60000;  // keep the demo quick; scans decimate well
  const CleanReport scan_clean = CleanMesh(scan, clean_options);
  WriteMesh(Path(scan_dir, "clean.ply"), scan);
  WriteTextFileAtomically(Path(scan_dir, "clean_report.json"), ToJson(scan_clean).dump(2));
  WriteImageAtomically(Path(scan_dir, "clean.png"), RenderPreview(scan));
  const SurfaceDistanceReport dist = MeasureSurfaceDistance(scan, truth.mesh, {});
  Stage(report, "clean (scan)", t0,
        {{"out", Path(scan_dir, "clean.ply")},
         {"vertices", scan.num_vertices()},
         {"holes_filled", scan_clean.holes_filled},
         {"distance_to_truth_mm", {{"median", dist.median_mm}, {"p95", dist.p95_mm}}}});

  t0 = Clock::now();
  DetectLandmarksReport scan_lm_report;
  const std::vector<Landmark> scan_lm = DetectLandmarks(scan, {}, &scan_lm_report);
  WriteLandmarks(Path(scan_dir, "landmarks.json"), MakeLandmarkSet(scan, scan_lm));
  WriteLandmarkPreview(Path(scan_dir, "landmarks.png"), scan, scan_lm_report.frame, scan_lm);
  Stage(report, "landmarks (scan)", t0,
        {{"out", Path(scan_dir, "landmarks.json")},
         {"error_vs_truth", LandmarkErrors(scan_lm, truth.landmarks)}});

  // ---- rig track --------------------------------------------------------------------------
  const std::string rig_dir = Path(out, "rig");
  MakeDirectories(rig_dir);
  t0 = Clock::now();
  Mesh actor = truth.mesh;
  const CleanReport actor_clean = CleanMesh(actor, {});
  if (actor.num_vertices() != truth.mesh.num_vertices()) {
    throw SolverError("cleaning changed the synthetic actor's vertex count, demo; report a bug");
  }
  WriteMesh(Path(rig_dir, "actor.ply"), actor);
  Stage(report, "clean (actor mesh)", t0, {{"holes_filled", actor_clean.holes_filled}});

  t0 = Clock::now();
  DetectLandmarksReport lm_report;
  const std::vector<Landmark> landmarks = DetectLandmarks(actor, {}, &lm_report);
  WriteLandmarks(Path(rig_dir, "landmarks.json"), MakeLandmarkSet(actor, landmarks));
  WriteLandmarkPreview(Path(rig_dir, "landmarks.png"), actor, lm_report.frame, landmarks);
  Stage(report, "landmarks", t0,
        {{"out", Path(rig_dir, "landmarks.json")},
         {"error_vs_truth", LandmarkErrors(landmarks, truth.landmarks)}});

  t0 = Clock::now();
  std::vector<int> seeds;
  std::vector<std::string> names;
  for (const auto& l : landmarks) {
    if (!l.found() || std::find(seeds.begin(), seeds.end(), l.vertex) != seeds.end()) continue;
    seeds.push_back(l.vertex);
    names.push_back(l.name);
  }
  SampleFeaturesOptions sample_options;
  sample_options.count = 300;
  SamplingStats stats;
  const Features features =
      SampleFeatures(actor, seeds, names, {}, sample_options, &stats);
  WriteFeatures(Path(rig_dir, "features.json"), features);
  Stage(report, "sample", t0,
        {{"features", stats.count},
         {"mean_spacing_mm", stats.mean_spacing_mm},
         {"coverage_radius_mm", stats.coverage_radius_mm}});

  t0 = Clock::now();
  const Segmentation seg = SegmentMesh(actor, features, {});
  WriteSegmentation(Path(rig_dir, "segments.json"), seg, features);
  Stage(report, "segment", t0,
        {{"segments", seg.triangles.rows()}, {"disagreements", seg.disagreements}});

  t0 = Clock::now();
  const Rig rig = FitRig(actor, features, &seg, {});
  WriteRig(Path(rig_dir, "actor.rig"), rig);
  Stage(report, "fit", t0, {{"method", rig.method}, {"weights", rig.weights.nonZeros()}});

  t0 = Clock::now();
  std::vector<Mesh> frames;
  std::vector<std::string> frame_names;
  for (const auto& name : ExpressionNames()) {
    frames.push_back(ReadMesh(Path(actor_dir, "expressions/" + name + ".ply")));
    frame_names.push_back(name);
  }
  const EvalReport eval = EvaluateRig(rig, frames, frame_names);
  const nlohmann::json eval_json = EvalReportToJson(eval);
  WriteTextFileAtomically(Path(rig_dir, "eval.json"), eval_json.dump(2));
  if (eval.worst_frame >= 0) {
    const Motion m = MotionFromMeshes(rig, {frames[eval.worst_frame]}, {"worst"});
    Mesh shown = Reconstruct(rig, m).front();
    shown.C = HeatmapColors(eval.worst_errors, 2.0, EvaluationMask(rig));
    shown.texture = cv::Mat();
    WriteImageAtomically(Path(rig_dir, "heatmap.png"),
                         SideBySide({RenderPreview(shown)},
                                    {frame_names[eval.worst_frame] + " error, 0-2 mm"}));
  }
  Stage(report, "reconstruct + eval", t0, {{"summary", eval_json["summary"]}});

  // ---- retarget track: onto a different built-in identity with another resolution -------
  const std::string tgt_dir = Path(out, "target");
  MakeDirectories(tgt_dir);
  t0 = Clock::now();
  SynthFaceOptions target_face = synth.face;
  target_face.resolution = 24000;
  const Identity target_identity = BuiltinIdentity(3);
  const SynthFace target_truth = GenerateSynthFace(target_identity, {}, target_face);
  Mesh target = target_truth.mesh;
  WriteMesh(Path(tgt_dir, "target.ply"), target);
  DetectLandmarksReport tlm_report;
  const std::vector<Landmark> target_lm = DetectLandmarks(target, {}, &tlm_report);
  const LandmarkSet target_set = MakeLandmarkSet(target, target_lm);
  WriteLandmarks(Path(tgt_dir, "landmarks.json"), target_set);
  const Correspondence corr =
      Correspond(actor, features, MakeLandmarkSet(actor, landmarks), target, target_set);
  WriteFeatures(Path(tgt_dir, "features.json"), corr.target_features);
  const Rig target_rig = FitRig(target, corr.target_features, nullptr, {});
  WriteRig(Path(tgt_dir, "target.rig"), target_rig);
  Stage(report, "correspond + fit (target)", t0,
        {{"identity", target_identity.name},
         {"features_placed", corr.target_features.size()},
         {"features_unplaced", corr.unplaced_ids.size()},
         {"landmark_error_vs_truth", LandmarkErrors(target_lm, target_truth.landmarks)}});

  t0 = Clock::now();
  // A few seconds of motion: each expression eased in and out, 10 frames each at 30 fps.
  FeatureMotion motion;
  const RowMatrixX3d rest_features = features.positions();
  std::vector<std::string> shown = {"smile_l", "jaw_open", "brow_raise", "pucker", "blink_r"};
  std::vector<ExpressionWeights> truth_weights;
  for (const auto& name : shown) {
    const Mesh full = ReadMesh(Path(actor_dir, "expressions/" + name + ".ply"));
    for (int k = 0; k < 10; ++k) {
      const double w = std::sin(M_PI * (k + 0.5) / 10.0);
      RowMatrixX3d p = rest_features;
      for (int i = 0; i < features.size(); ++i)
        p.row(i) += w * (full.V.row(features.items[i].vertex) - rest_features.row(i));
      motion.frames.push_back(p);
      motion.frame_names.push_back(name + "_" + std::to_string(k));
      truth_weights.push_back({{name, w}});
    }
  }
  WriteMotion(Path(tgt_dir, "motion.json"), motion);
  const FeatureTransfer transfer = BuildFeatureTransfer(corr, actor, features, target_rig, {});
  const RetargetResult retargeted = RetargetMotion(transfer, motion, features);
  GltfExportOptions gltf;
  const GltfExportStats glb = ExportAnimationGltf(
      Path(out, "animation.glb"), target_rig, retargeted.feature_displacements,
      retargeted.frame_names, gltf);
  // Error against the truth: the same expression weights on the target identity.
  std::vector<Eigen::VectorXd> errors;
  const std::vector<bool> mask = EvaluationMask(target_rig);
  for (size_t f = 0; f < retargeted.feature_displacements.size(); ++f) {
    const RowMatrixX3d got = target_rig.Apply(retargeted.feature_displacements[f]);
    const SynthFace want = GenerateSynthFace(target_identity, truth_weights[f], target_face);
    errors.push_back(VertexErrors(got, want.mesh.V));
  }
  const ErrorStats retarget_err = PoolErrors(errors, mask);
  {
    const int mid = 15;  // jaw_open at full weight
    Mesh frame = target;
    frame.V = target_rig.Apply(retargeted.feature_displacements[mid]);
    const SynthFace want = GenerateSynthFace(target_identity, truth_weights[mid], target_face);
    WriteImageAtomically(Path(out, "preview_retarget.png"),
                         SideBySide({RenderPreview(target), RenderPreview(frame),
                                     RenderPreview(want.mesh)},
                                    {"target", "retargeted jaw_open", "truth"}));
  }
  Stage(report, "retarget + export", t0,
        {{"out", Path(out, "animation.glb")},
         {"frames", glb.frames},
         {"joints", glb.joints},
         {"truncated_vertices", glb.truncated_vertices},
         {"error_vs_truth_mm",
          {{"mean", retarget_err.mean_mm}, {"p95", retarget_err.p95_mm}, {"max", retarget_err.max_mm}}}});

  report["total_seconds"] = Seconds(start);
  // ---- viewer (issue 9, cli/viewer_report.h): the actor's reconstructed motion as actor.glb,
  // and report.html beside the .glb files. The pipeline runner takes this call over later.
  {
    const auto t_viewer = Clock::now();
    CheckViewerAssets();  // three.js installed? (before writing actor.glb)
    const std::vector<RowMatrixX3d> actor_disp = ActorDisplacements(motion, features);
    GltfExportOptions actor_gltf;
    actor_gltf.name = "actor";
    ExportAnimationGltf(Path(out, "actor.glb"), rig, actor_disp, motion.frame_names, actor_gltf);
    ViewerModel actor_view{"actor '" + BuiltinIdentity(0).name + "': its rig's reconstruction",
                           "actor.glb", &rig, {}, EvaluationMask(rig)};
    for (size_t f = 0; f < actor_disp.size(); ++f)
      actor_view.frame_errors_mm.push_back(VertexErrors(
          rig.Apply(actor_disp[f]),
          GenerateSynthFace(BuiltinIdentity(0), truth_weights[f], synth.face).mesh.V));
    ViewerInputs viewer;
    viewer.title = "demo: actor '" + BuiltinIdentity(0).name + "' retargeted onto '" +
                   target_identity.name + "'";
    viewer.models = {actor_view, {"target '" + target_identity.name + "': retargeted",
                                  "animation.glb", &target_rig, errors, mask}};
    viewer.previews = {{"preview_synth.png", "actor: neutral, smile_l, jaw_open"},
                       {"scan/clean.png", "scan track: the cleaned scan"},
                       {"scan/landmarks.png", "scan track: landmarks"},
                       {"rig/landmarks.png", "rig track: landmarks on the actor mesh"},
                       {"rig/heatmap.png", "rig track: error of the worst expression"},
                       {"preview_retarget.png", "retarget: target, retargeted jaw_open, truth"}};
    report["viewer"] = WriteViewerReport(out, report, viewer);
    report["viewer"]["seconds"] = Seconds(t_viewer);
    LogInfo("demo: viewer (" + std::to_string(Seconds(t_viewer)).substr(0, 5) + " s)");
  }
  WriteTextFileAtomically(Path(out, "report.json"), report.dump(2) + "\n");
  const auto& s = eval_json["summary"];
  std::printf(
      "demo: rig error over %zu expressions: mean %.3f mm, p95 %.3f mm, max %.3f mm; "
      "retargeted onto '%s': mean %.3f mm, p95 %.3f mm; scan median distance %.3f mm; "
      "%.1f s in all; report %s\n",
      frames.size(), s.value("mean_mm", 0.0), s.value("p95_mm", 0.0), s.value("max_mm", 0.0),
      target_identity.name.c_str(), retarget_err.mean_mm, retarget_err.p95_mm, dist.median_mm,
      Seconds(start), Path(out, "report.json").c_str());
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
