// The pipeline runner of `facerig run` and `facerig demo` (cli/pipeline.h): the calls of the
// single-stage commands, in-process, for an actor and a target, one function a stage group
// (plan, actor, motion, actor evaluation, target, retarget, actor export, reports).
#include "cli/pipeline.h"

#include <algorithm>
#include <filesystem>
#include <memory>

#include "capture/surface_distance.h"
#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/pipeline_faces.h"
#include "cli/stage_common.h"
#include "cli/track_outputs.h"
#include "cli/train_shapes.h"
#include "cli/viewer_report.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "core/safe_path.h"
#include "landmarks/expressive_region.h"
#include "landmarks/features_io.h"
#include "landmarks/sample_features.h"
#include "retarget/correspond.h"
#include "retarget/export_gltf.h"
#include "retarget/gltf_onto.h"
#include "retarget/head_motion.h"
#include "retarget/motion_io.h"
#include "retarget/transfer_motion.h"
#include "rig/evaluate.h"
#include "rig/fit_rig.h"
#include "rig/reconstruct.h"
#include "rig/rig.h"
#include "rig/segment.h"
#include "rig/segments_io.h"
#include "track/take_truth.h"
#include "track/track_score.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;
using Clock = StageClock;
using nlohmann::json;
using Previews = std::vector<std::pair<std::string, std::string>>;

// What the checks before the first stage found: the motion's frames and their truth files, and
// whether the viewer can be written.
struct RunPlan {
  std::vector<std::string> motion_files, frame_names, truth_files;
  FeatureMotion json_motion;
  /// A take: its frames and, with a truth, each frame's truth (in frame order).
  std::vector<TakeFrame> take_frames;
  std::vector<TakeTruthFrame> take_truth;
  /// Per frame the expression weights the target's truth shapes take (blendshapes, a take's truth).
  std::vector<std::map<std::string, double>> frame_weights;
  bool has_motion = false, mesh_motion = false;
  bool viewer = false;
  std::string viewer_note;  // why the viewer is skipped, when asked for
};

// The state the stage functions share: the report being written and the previews.
struct RunContext {
  const PipelineConfig& config;
  json& report;
  StageLog log;
  Previews previews;
  std::string actor_dir, target_dir;
};

struct ActorResult {
  CleanedFace face;
  LandmarkSet landmarks;
  Features features;
  Segmentation segmentation;
  Rig rig;
};

struct MotionResult {
  FeatureMotion motion;
  std::vector<Mesh> frames;  // the actor's frames (cleaned topology) when given as meshes
  std::string take_glb;      // the take's scans for the viewer, when tracked with it on
};

struct TargetResult {
  CleanedFace face;
  Correspondence correspondence;
  std::unique_ptr<Rig> rig;
};

struct RetargetOutcome {
  std::vector<Eigen::VectorXd> errors;  // per frame, against the truth (when given)
  std::vector<bool> mask;
  std::string onto_file, onto_face_node;  // the character written back ("target.onto")
};

void CheckFitMethod(const PipelineConfig& config) {
  const std::string& method = config.stages.fit_method;
  if (method.empty()) return;
  const auto methods = FitMethods();
  if (std::find(methods.begin(), methods.end(), method) != methods.end()) return;
  std::string list;
  for (const auto& m : methods) list += (list.empty() ? "" : " | ") + m;
  throw InvalidInput("unknown fit method '" + method + "', " + config.where +
                     " \"stages.fit.method\"; use one of " + list);
}

// A take's frames and, with its truth, each frame's truth by name (before any stage).
void PlanTake(const PipelineConfig& config, RunPlan* plan) {
  const PipelineMotion& M = config.actor.motion;
  plan->take_frames = ListTakeFrames(M.take);
  for (const auto& f : plan->take_frames) plan->frame_names.push_back(f.name);
  if (M.take_truth.empty()) return;
  const TakeTruth truth = ReadTakeTruth(M.take_truth);
  std::map<std::string, const TakeTruthFrame*> by_name;
  for (const auto& f : truth.frames) by_name[f.name] = &f;
  for (const auto& n : plan->frame_names) {
    const auto it = by_name.find(n);
    if (it == by_name.end())
      throw InvalidInput("take frame '" + PrintableName(n) + "' has no truth in " + M.take_truth +
                         ", " + config.where + " \"actor.motion.truth\"; give the take's own take.json");
    plan->take_truth.push_back(*it->second);
    plan->frame_weights.push_back(it->second->weights);
  }
}

// Every shape a frame's weights name is among the target's truth shapes.
void CheckTruthShapes(const PipelineConfig& config, const RunPlan& plan) {
  for (const auto& w : plan.frame_weights)
    for (const auto& [shape, value] : w) {
      const std::string file = PathInFolder(config.target.truth_dir, shape, ".ply", "expression name",
                                            config.actor.motion.take_truth);
      std::error_code ec;
      if (!fs::is_regular_file(file, ec))
        throw IoError("truth shape " + file + " does not exist, " + config.where +
                      " \"target.truth.shapes\"; give the target's own shape for every weight");
    }
}

// Everything that can be checked before the first stage: the output folder, the fit method,
// the motion's frame names (safe file stems), each frame's truth, the viewer's assets.
RunPlan PlanRun(const PipelineConfig& config) {
  const PipelineActor& A = config.actor;
  const PipelineTarget& T = config.target;
  if (config.out.empty()) {
    throw InvalidInput("no output folder, " + config.where + "; give \"out\" in the file or --out");
  }
  CheckOutputPath(config.out + "/", config.where + " \"out\"");
  CheckFitMethod(config);
  RunPlan plan;
  if (A.motion.kind == PipelineMotion::Kind::kMeshes) {
    plan.motion_files = ExpandMeshList(A.motion.meshes);
    for (const auto& f : plan.motion_files) plan.frame_names.push_back(FrameName(f));
  } else if (A.motion.kind == PipelineMotion::Kind::kBlendshapes) {
    for (const auto& f : A.motion.frames) plan.frame_names.push_back(f.name);
  } else if (A.motion.kind == PipelineMotion::Kind::kJson) {
    plan.json_motion = ReadMotion(A.motion.json);
    plan.frame_names = plan.json_motion.frame_names;
  } else if (A.motion.kind == PipelineMotion::Kind::kTake) {
    PlanTake(config, &plan);
  }
  if (A.motion.kind == PipelineMotion::Kind::kBlendshapes)
    for (const auto& f : A.motion.frames) plan.frame_weights.push_back(f.weights);
  if (T.truth == PipelineTarget::Truth::kShapes) CheckTruthShapes(config, plan);
  // Frame names choose truth files and per-frame outputs: safe stems, each its own.
  CheckFileStems(plan.frame_names, "motion frame name",
                 A.motion.kind == PipelineMotion::Kind::kJson ? A.motion.json
                                                              : config.where + " \"actor.motion\"");
  if (T.truth == PipelineTarget::Truth::kMeshes) {
    for (const auto& n : plan.frame_names) {
      plan.truth_files.push_back(FrameFile(T.truth_dir, n, config.where + " \"target.truth\""));
      if (plan.truth_files.back().empty())
        throw IoError("no truth mesh for motion frame '" + n + "' in " + T.truth_dir + ", " +
                      config.where + " \"target.truth\"; name the truth meshes like the motion frames (" + n +
                      ".ply)");
    }
  }
  plan.has_motion = A.motion.kind != PipelineMotion::Kind::kNone;
  plan.mesh_motion = A.motion.kind == PipelineMotion::Kind::kMeshes ||
                     A.motion.kind == PipelineMotion::Kind::kBlendshapes;
  const PipelineStages& S = config.stages;
  if (S.viewer) {
    if (!plan.has_motion) plan.viewer_note = "no actor motion: nothing to play";
    else if (T.present && S.as != GltfAnimation::kSkin)
      plan.viewer_note = "the viewer plays glTF skins; \"as\": \"morphs\" was asked";
  }
  plan.viewer = S.viewer && plan.viewer_note.empty();
  if (plan.viewer) CheckViewerAssets();
  return plan;
}

// The actor as captured (scan.ply, a stage of its own) or read, in mm, with its given landmarks.
Mesh ActorInput(RunContext& ctx, LandmarkSet* given) {
  const PipelineActor& A = ctx.config.actor;
  if (!A.captured) return ReadFaceInput(A.mesh, A.units, A.landmarks, given);
  const auto t0 = Clock::now();
  Mesh input = CaptureFace(A.capture_kind, A.capture_path, A.units);
  if (!A.landmarks.empty()) {
    *given = ReadLandmarks(A.landmarks);
    ValidateLandmarks(*given, input, A.landmarks);
  }
  const std::string scan = JoinPath(ctx.actor_dir, "scan.ply");
  WriteMesh(scan, input);
  ctx.log.Done("actor: capture (" + NameOf(CaptureKindNames(), A.capture_kind) + ")", t0,
               {{"out", scan}, {"vertices", input.num_vertices()}, {"faces", input.num_faces()}});
  return input;
}

CleanedFace CleanActor(RunContext& ctx, Mesh input) {
  const PipelineActor& A = ctx.config.actor;
  const auto t0 = Clock::now();
  CleanedFace actor = CleanFace(std::move(input), ctx.config.stages);
  const std::string clean = JoinPath(ctx.actor_dir, "clean.ply");
  WriteMesh(clean, actor.mesh);
  const std::string in = A.captured ? JoinPath(ctx.actor_dir, "scan.ply") : A.mesh;
  WriteTextFileAtomically(JoinPath(ctx.actor_dir, "clean_report.json"),
                          CleanReportFile(actor.report, in, clean).dump(2) + "\n");
  // Not clean.png: that is clean.ply's texture when the mesh has one (core/ply_io.cc).
  WriteImageAtomically(JoinPath(ctx.actor_dir, "clean_preview.png"), RenderPreview(actor.mesh));
  ctx.previews.push_back({"actor/clean_preview.png", "actor: the cleaned mesh"});
  json d = CleanStageDetails(actor.report, actor.mesh, clean);
  if (!A.surface_truth.empty()) {
    const SurfaceDistanceReport dist =
        MeasureSurfaceDistance(actor.mesh, ReadScaledMesh(A.surface_truth, A.units), {});
    d["distance_to_truth_mm"] = {{"median", dist.median_mm}, {"p95", dist.p95_mm}};
  }
  ctx.log.Done("actor: clean", t0, d);
  return actor;
}

Features SampleActor(RunContext& ctx, const CleanedFace& actor, const LandmarkSet& lm) {
  const PipelineStages& S = ctx.config.stages;
  const auto t0 = Clock::now();
  std::vector<int> seeds;
  std::vector<std::string> seed_names;
  for (const auto& l : lm.landmarks) {
    if (!l.found() || std::find(seeds.begin(), seeds.end(), l.vertex) != seeds.end()) continue;
    seeds.push_back(l.vertex);
    seed_names.push_back(l.name);
  }
  if (seeds.empty()) {
    throw InvalidInput("no landmark was found on the actor, " + ctx.config.where +
                       "; give \"actor.landmarks\" or check the mesh (docs/pipeline.md)");
  }
  std::vector<bool> region;
  if (!S.sample_whole_mesh) {
    ExpressiveRegionOptions ro;
    ro.margin_mm = S.sample_margin_mm;
    region = ExpressiveRegion(actor.mesh, seeds, ro);
  }
  SampleFeaturesOptions so;
  so.count = S.sample_count;
  so.spacing_mm = S.sample_spacing_mm;
  SamplingStats stats;
  Features features = SampleFeatures(actor.mesh, seeds, seed_names, region, so, &stats);
  const std::string path = JoinPath(ctx.actor_dir, "features.json");
  WriteFeatures(path, features);
  ctx.log.Done("actor: sample", t0,
               {{"out", path},
                {"features", stats.count},
                {"mean_spacing_mm", stats.mean_spacing_mm},
                {"coverage_radius_mm", stats.coverage_radius_mm}});
  return features;
}

FitOptions PipelineFitOptions(const PipelineStages& S) {
  FitOptions fo;
  if (!S.fit_method.empty()) fo.method = S.fit_method;
  return fo;
}

json RigDetails(const Rig& rig, const std::string& path) {
  return {{"out", path},
          {"method", rig.method},
          {"vertices", rig.num_vertices()},
          {"features", rig.num_features()},
          {"weights", rig.weights.nonZeros()}};
}

// capture (when asked) -> clean -> landmarks -> sample -> segment -> fit.
ActorResult RunActorStages(RunContext& ctx) {
  const PipelineActor& A = ctx.config.actor;
  const PipelineStages& S = ctx.config.stages;
  LandmarkSet given;
  Mesh input = ActorInput(ctx, &given);
  CleanedFace face = CleanActor(ctx, std::move(input));

  auto t0 = Clock::now();
  json lm_details;
  LandmarkSet lm = FaceLandmarks(face, A.landmarks.empty() ? nullptr : &given, S, A.landmarks_truth,
                                 JoinPath(ctx.actor_dir, "landmarks.json"),
                                 JoinPath(ctx.actor_dir, "landmarks.png"), &lm_details);
  ctx.previews.push_back({"actor/landmarks.png", "actor: landmarks"});
  ctx.log.Done("actor: landmarks", t0, lm_details);

  Features features = SampleActor(ctx, face, lm);

  t0 = Clock::now();
  SegmentOptions sego;
  sego.method = S.segment_method;
  Segmentation seg = SegmentMesh(face.mesh, features, sego);
  const std::string seg_path = JoinPath(ctx.actor_dir, "segments.json");
  WriteSegmentation(seg_path, seg, features);
  ctx.log.Done("actor: segment", t0,
               {{"out", seg_path},
                {"method", NameOf(SegmentMethodNames(), S.segment_method)},
                {"segments", seg.triangles.rows()},
                {"disagreements", seg.disagreements}});

  t0 = Clock::now();
  Rig rig = FitRig(face.mesh, features, &seg, PipelineFitOptions(S));
  if (!S.fit_train.empty()) TrainRigOnFolder(S.fit_train, "stages.fit.train", &rig);
  const std::string rig_path = JoinPath(ctx.actor_dir, "actor.rig");
  WriteRig(rig_path, rig);
  json fit_details = RigDetails(rig, rig_path);
  const json fit_report = json::parse(rig.report_json, nullptr, false);
  if (fit_report.is_object() && fit_report.contains("train")) fit_details["train"] = fit_report["train"];
  ctx.log.Done("actor: fit", t0, fit_details);
  return {std::move(face), std::move(lm), std::move(features), std::move(seg), std::move(rig)};
}

// A take's true frames in the rig's topology and frame (head pose removed).
std::vector<Mesh> TakeTruthFrames(const RunPlan& plan, const CleanedFace& face) {
  std::vector<Mesh> frames;
  for (const auto& t : plan.take_truth) {
    RowMatrixX3d V = ReadFrameVertices(t.truth_mesh, "mm", face.input, "take truth mesh",
                                       "the actor's input mesh",
                                       "a take's truth needs the actor given as the take's neutral");
    for (Eigen::Index v = 0; v < V.rows(); ++v) V.row(v) = t.pose.Inverse(V.row(v).transpose()).transpose();
    Mesh m;
    m.F = face.mesh.F;
    m.V = ToCleanTopology(face, V);
    frames.push_back(std::move(m));
  }
  return frames;
}

json TrackScoreJson(const TrackScore& s) {
  return {{"features_moving",
           {{"count", s.moving}, {"mean_mm", s.moving_mean_mm}, {"p95_mm", s.moving_p95_mm}, {"max_mm", s.moving_max_mm}}},
          {"features_left_at_rest", {{"mean_mm", s.rest_mean_mm}, {"p95_mm", s.rest_p95_mm}}},
          {"features_all_mean_mm", s.all_mean_mm},
          {"head_pose",
           {{"max_deg", s.pose_max_deg}, {"mean_deg", s.pose_mean_deg}, {"max_mm", s.pose_max_mm}, {"mean_mm", s.pose_mean_mm}}},
          {"drift", {{"first_quarter_mm", s.first_quarter_mm}, {"last_quarter_mm", s.last_quarter_mm}}},
          {"surface_tracked", ErrorStatsJson(s.surface_tracked)},
          {"surface_exact_features", ErrorStatsJson(s.surface_exact)}};
}

// A take tracked with the actor's rig (motion.json, actor/track_report.json, actor/track.png),
// scored against the take's truth when given; the true frames become the actor's frames.
// Grid cell (mm) of the scans in take.glb: fine enough to read the expression, coarse enough
// that 30 frames stay a few megabytes.
constexpr double kViewerScanCellMm = 3.0;

MotionResult RunTrackStage(RunContext& ctx, const RunPlan& plan, const ActorResult& actor,
                           const std::vector<bool>& mask) {
  const PipelineMotion& M = ctx.config.actor.motion;
  const auto t0 = Clock::now();
  const double scale = UnitsToMillimetres(M.take_units);
  std::vector<Mesh> scans(plan.viewer ? plan.frame_names.size() : 0);
  const TrackResult tracked = TrackTake(actor.rig, plan.frame_names, [&](int i) {
    Mesh frame = LoadCheckedTakeFrame(plan.take_frames[i], scale);
    if (plan.viewer) scans[i] = frame;
    return frame;
  });
  if (M.max_bad_frames >= 0 && tracked.flagged > M.max_bad_frames)
    throw InvalidInput(std::to_string(tracked.flagged) + " frames flagged (more than " +
                       std::to_string(M.max_bad_frames) + "), " + ctx.config.where +
                       " \"actor.motion.max_bad_frames\"; see " + JoinPath(ctx.actor_dir, "track_report.json"));
  MotionResult r;
  r.motion = TrackedMotion(actor.rig, tracked);
  const std::string path = JoinPath(ctx.config.out, "motion.json");
  WriteMotion(path, r.motion);
  const std::string kind = TakeFrameKindName(plan.take_frames[0].kind);
  const std::string report = JoinPath(ctx.actor_dir, "track_report.json");
  WriteTextFileAtomically(report, TrackReport(tracked, M.take, kind).dump(2) + "\n");
  WriteImageAtomically(JoinPath(ctx.actor_dir, "track.png"),
                       TrackPreview(actor.rig, plan.take_frames, scale, tracked));
  ctx.previews.push_back({"actor/track.png", "track: scans and the tracked surface (residual 0-2 mm)"});
  if (plan.viewer) {
    r.take_glb = "take.glb";
    ExportTakeScans(JoinPath(ctx.config.out, r.take_glb), std::move(scans), plan.frame_names,
                    tracked.frames[0].pose, ctx.config.stages.fps, kViewerScanCellMm);
  }
  const double n = static_cast<double>(tracked.frames.size());
  json d = {{"out", path},
            {"take", M.take},
            {"frame_kind", kind},
            {"frames", static_cast<int>(tracked.frames.size())},
            {"features", r.motion.num_features()},
            {"flagged", tracked.flagged},
            {"report", report},
            {"seconds_per_frame",
             {{"load", tracked.seconds.load / n}, {"fit", tracked.seconds.fit / n}}}};
  if (!r.take_glb.empty()) d["viewer_scans"] = JoinPath(ctx.config.out, r.take_glb);
  if (!plan.take_truth.empty()) {
    r.frames = TakeTruthFrames(plan, actor.face);
    std::vector<RowMatrixX3d> positions, truth;
    std::vector<HeadPose> poses, true_poses;
    for (size_t k = 0; k < tracked.frames.size(); ++k) {
      positions.push_back(tracked.frames[k].positions);
      poses.push_back(tracked.frames[k].pose);
      truth.push_back(r.frames[k].V);
      true_poses.push_back(plan.take_truth[k].pose);
    }
    d["error_vs_truth_mm"] =
        TrackScoreJson(ScoreTrackedTake(actor.rig, positions, poses, truth, true_poses, mask));
  }
  ctx.log.Done("actor: track", t0, d);
  return r;
}

// The actor's feature motion (motion.json), and its frames (its truth) when given as meshes.
MotionResult RunMotionStage(RunContext& ctx, const RunPlan& plan, const ActorResult& actor,
                            const std::vector<bool>& mask) {
  const PipelineActor& A = ctx.config.actor;
  MotionResult r;
  if (!plan.has_motion) return r;
  if (A.motion.kind == PipelineMotion::Kind::kTake) return RunTrackStage(ctx, plan, actor, mask);
  const auto t0 = Clock::now();
  if (plan.mesh_motion) {
    BlendshapeFrames blend(actor.face.input, A.motion.shapes_dir, A.units, "actor's input");
    for (size_t f = 0; f < plan.frame_names.size(); ++f) {
      const RowMatrixX3d frame =
          A.motion.kind == PipelineMotion::Kind::kMeshes
              ? ReadFrameVertices(plan.motion_files[f], A.units, actor.face.input, "motion frame",
                                  "the actor's input mesh",
                                  "motion meshes must have the actor mesh's topology")
              : blend.Frame(A.motion.frames[f].weights);
      Mesh m;
      m.F = actor.face.mesh.F;
      m.V = ToCleanTopology(actor.face, frame);
      r.frames.push_back(std::move(m));
    }
    r.motion = MotionFromMeshes(actor.features, r.frames, plan.frame_names);
  } else {
    r.motion = plan.json_motion;
    (void)ActorDisplacements(r.motion, actor.features);  // ids and counts match the features
  }
  const std::string path = JoinPath(ctx.config.out, "motion.json");
  WriteMotion(path, r.motion);
  ctx.log.Done("actor: motion", t0,
               {{"out", path},
                {"frames", static_cast<int>(r.motion.frames.size())},
                {"features", r.motion.num_features()},
                {"from", A.motion.kind == PipelineMotion::Kind::kJson     ? "facerig.motion"
                         : A.motion.kind == PipelineMotion::Kind::kMeshes ? "meshes"
                                                                           : "blendshapes"}});
  return r;
}

// The actor's rig against its own motion frames (eval.json, heatmap.png of the worst frame).
void EvaluateActor(RunContext& ctx, const RunPlan& plan, const ActorResult& actor,
                   const MotionResult& motion, const std::vector<bool>& mask) {
  if (motion.frames.empty()) return;
  const auto t0 = Clock::now();
  const EvalReport eval = EvaluateRig(actor.rig, motion.frames, plan.frame_names, actor.face.mapped);
  const json eval_json = EvalReportToJson(eval);
  const std::string path = JoinPath(ctx.actor_dir, "eval.json");
  WriteTextFileAtomically(path, eval_json.dump(2) + "\n");
  if (eval.worst_frame >= 0) {
    const Motion m = MotionFromMeshes(actor.rig, {motion.frames[eval.worst_frame]}, {"worst"});
    Mesh shown = Reconstruct(actor.rig, m).front();
    shown.C = HeatmapColors(eval.worst_errors, 2.0, mask);
    shown.texture = cv::Mat();
    WriteImageAtomically(JoinPath(ctx.actor_dir, "heatmap.png"),
                         SideBySide({RenderPreview(shown)},
                                    {plan.frame_names[eval.worst_frame] + " error, 0-2 mm"}));
    ctx.previews.push_back({"actor/heatmap.png", "actor: rig error of the worst frame (0-2 mm)"});
  }
  ctx.log.Done("actor: eval", t0,
               {{"out", path},
                {"frames", static_cast<int>(motion.frames.size())},
                {"worst_frame", eval.worst_frame >= 0 ? plan.frame_names[eval.worst_frame] : ""},
                {"summary", eval_json["summary"]}});
}

// A character's face as read, for the write-back: its vertices must stay the file's.
CleanedFace AsRead(Mesh input) {
  CleanedFace c;
  c.input = std::move(input);
  c.mesh = c.input;
  c.report.vertices_before = c.report.vertices_after = c.mesh.num_vertices();
  c.report.faces_before = c.report.faces_after = c.mesh.num_faces();
  c.old_from_new.resize(c.mesh.num_vertices());
  for (int v = 0; v < c.mesh.num_vertices(); ++v) c.old_from_new[v] = v;
  c.mapped.assign(c.mesh.num_vertices(), true);
  return c;
}

// target: clean -> landmarks -> correspond -> fit.
TargetResult RunTargetStages(RunContext& ctx, const ActorResult& actor) {
  const PipelineTarget& T = ctx.config.target;
  const PipelineStages& S = ctx.config.stages;
  auto t0 = Clock::now();
  LandmarkSet given;
  TargetResult r;
  Mesh read = ReadFaceInput(T.mesh, T.units, T.landmarks, &given);
  r.face = T.onto ? AsRead(std::move(read)) : CleanFace(std::move(read), S);
  const std::string clean = JoinPath(ctx.target_dir, "clean.ply");
  WriteMesh(clean, r.face.mesh);
  ctx.log.Done("target: clean", t0, CleanStageDetails(r.face.report, r.face.mesh, clean));

  t0 = Clock::now();
  json lm_details;
  const LandmarkSet lm = FaceLandmarks(r.face, T.landmarks.empty() ? nullptr : &given, S,
                                       T.landmarks_truth, JoinPath(ctx.target_dir, "landmarks.json"),
                                       "", &lm_details);
  ctx.log.Done("target: landmarks", t0, lm_details);

  t0 = Clock::now();
  r.correspondence = Correspond(actor.face.mesh, actor.features, actor.landmarks, r.face.mesh, lm);
  const Correspondence& corr = r.correspondence;
  const std::string features = JoinPath(ctx.target_dir, "features.json");
  WriteFeatures(features, corr.target_features);
  WriteTextFileAtomically(JoinPath(ctx.target_dir, "correspond.json"),
                          CorrespondenceReportJson(corr) + "\n");
  ctx.log.Done("correspond", t0,
               {{"out", features},
                {"features_placed", corr.target_features.size()},
                {"features_unplaced", corr.unplaced_ids.size()},
                {"landmarks_used", corr.landmark_names.size()},
                {"similarity_rms_mm", corr.similarity_rms},
                {"mean_projection_distance_mm", corr.mean_projection_distance},
                {"residual_mean_mm", corr.residual_mean},
                {"residual_p95_mm", corr.residual_p95}});

  t0 = Clock::now();
  r.rig = std::make_unique<Rig>(FitRig(r.face.mesh, corr.target_features, nullptr, PipelineFitOptions(S)));
  const std::string rig_path = JoinPath(ctx.target_dir, "target.rig");
  WriteRig(rig_path, *r.rig);
  ctx.log.Done("target: fit", t0, RigDetails(*r.rig, rig_path));
  return r;
}


// The retargeted frames against the target's truth (meshes or its own shapes).
RetargetOutcome ScoreRetargeted(const PipelineConfig& config, const RunPlan& plan,
                                const TargetResult& target, const RetargetResult& retargeted,
                                int shown, Mesh* shown_truth) {
  const PipelineTarget& T = config.target;
  RetargetOutcome out;
  out.mask = EvaluationMask(*target.rig);
  for (size_t v = 0; v < out.mask.size(); ++v) out.mask[v] = out.mask[v] && target.face.mapped[v];
  BlendshapeFrames blend(target.face.input, T.truth_dir, T.units, "target's input");
  const RigEvaluator eval(*target.rig);  // the product `reconstruct` uses
  for (size_t f = 0; f < retargeted.feature_displacements.size(); ++f) {
    const RowMatrixX3d truth =
        T.truth == PipelineTarget::Truth::kMeshes
            ? ReadFrameVertices(plan.truth_files[f], T.units, target.face.input, "truth mesh",
                                "the target mesh", "truth meshes must have the target mesh's topology")
            : blend.Frame(plan.frame_weights[f]);
    const RowMatrixX3d want = ToCleanTopology(target.face, truth);
    out.errors.push_back(VertexErrors(eval.Apply(retargeted.feature_displacements[f]), want));
    if (static_cast<int>(f) == shown) {
      *shown_truth = target.face.mesh;
      shown_truth->V = want;
    }
  }
  return out;
}

// The retargeted frames written back into a copy of the character's glTF (target.onto).
void WriteOnto(RunContext& ctx, const Rig& rig, const RetargetResult& retargeted,
               const std::vector<MotionHeadPose>& poses, RetargetOutcome* outcome) {
  const PipelineTarget& T = ctx.config.target;
  const auto t0 = Clock::now();
  std::vector<RowMatrixX3d> frames;
  if (!T.onto_skin) {
    const RigEvaluator eval(rig);
    for (const auto& d : retargeted.feature_displacements) frames.push_back(eval.Apply(d));
  }
  ReadMeshOptions ro = FaceReadOptions();  // as ReadFaceInput read it
  if (T.units != "mm") ro.gltf_mm_per_unit = 1.0, ro.scale = UnitsToMillimetres(T.units);
  GltfOntoOptions o;
  o.fps = ctx.config.stages.fps;
  const fs::path mesh(T.mesh);
  const std::string file =
      JoinPath(ctx.config.out, mesh.stem().string() + "_animated" + mesh.extension().string());
  const GltfOntoStats st =
      T.onto_skin
          ? WriteSkinOnto(T.mesh, ro, file, rig, retargeted.feature_displacements,
                          retargeted.frame_names, poses, o)
          : WriteAnimationOnto(T.mesh, ro, file, rig.rest.V, frames, retargeted.frame_names, poses, o);
  json d = {{"out", file},          {"as", T.onto_skin ? "skin" : "morphs"},
            {"primitives", st.primitives}, {"face_node", st.face_node},
            {"head_node", st.head_node}};
  if (T.onto_skin) {
    d["joints_added"] = st.joints_added;
    d["host_node"] = st.host_node;
    d["negative_weights"] = st.negative_weights;
  } else {
    d["morph_targets"] = st.new_targets;
  }
  ctx.log.Done("retarget onto the character", t0, d);
  outcome->onto_file = file;
  outcome->onto_face_node = st.face_node;
}

// The actor's motion onto the target -> animation.glb, scored against the truth, retarget.png.
RetargetOutcome RunRetargetStage(RunContext& ctx, const RunPlan& plan, const ActorResult& actor,
                                 const MotionResult& motion, const TargetResult& target) {
  const PipelineStages& S = ctx.config.stages;
  const auto t0 = Clock::now();
  TransferOptions to;
  to.mode = S.transfer;
  const FeatureTransfer transfer =
      BuildFeatureTransfer(target.correspondence, actor.face.mesh, actor.features, *target.rig, to);
  const RetargetResult retargeted = RetargetMotion(transfer, motion.motion, actor.features);
  GltfExportOptions gltf;
  gltf.mode = S.as;
  gltf.fps = S.fps;
  const std::string glb_path = JoinPath(ctx.config.out, "animation.glb");
  const std::vector<MotionHeadPose> head =
      S.head_pose ? TransferHeadMotion(motion.motion.head_poses, BoundingBoxCentre(actor.rig.rest.V),
                                       BoundingBoxCentre(target.rig->rest.V))
                  : std::vector<MotionHeadPose>();
  const GltfExportStats glb = ExportAnimationGltf(glb_path, *target.rig, retargeted.feature_displacements,
                                                  retargeted.frame_names, gltf, head);
  json d = {{"out", glb_path},
            {"transfer", NameOf(TransferModeNames(), S.transfer)},
            {"as", NameOf(GltfAnimationNames(), S.as)},
            {"frames", glb.frames},
            {"joints", glb.joints},
            {"morph_targets", glb.morph_targets},
            {"truncated_vertices", glb.truncated_vertices},
            {"unmatched_features", transfer.unmatched.size()},
            {"head_pose", !head.empty()}};
  const int shown = MostMovingFrame(retargeted.feature_displacements);
  Mesh shown_truth;
  RetargetOutcome out;
  if (ctx.config.target.truth != PipelineTarget::Truth::kNone) {
    out = ScoreRetargeted(ctx.config, plan, target, retargeted, shown, &shown_truth);
    d["error_vs_truth_mm"] = ErrorStatsJson(PoolErrors(out.errors, out.mask));
  }
  Mesh frame = target.face.mesh;
  frame.V = RigEvaluator(*target.rig).Apply(retargeted.feature_displacements[shown]);
  std::vector<cv::Mat> images = {RenderPreview(target.face.mesh), RenderPreview(frame)};
  std::vector<std::string> captions = {"target", "retargeted " + retargeted.frame_names[shown]};
  if (shown_truth.num_vertices() > 0) {
    images.push_back(RenderPreview(shown_truth));
    captions.push_back("truth");
  }
  WriteImageAtomically(JoinPath(ctx.config.out, "retarget.png"), SideBySide(images, captions));
  ctx.previews.push_back({"retarget.png", "retarget: target, retargeted " + retargeted.frame_names[shown] +
                                              (shown_truth.num_vertices() ? ", truth" : "")});
  ctx.log.Done("retarget + export", t0, d);
  if (ctx.config.target.onto) WriteOnto(ctx, *target.rig, retargeted, motion.motion.head_poses, &out);
  return out;
}

// The actor's rig playing the same frames (actor.glb beside animation.glb); per-frame errors
// against the actor's own frames when they are meshes.
std::vector<Eigen::VectorXd> ExportActor(RunContext& ctx, const ActorResult& actor,
                                         const MotionResult& motion) {
  const auto t0 = Clock::now();
  const std::vector<RowMatrixX3d> disp = ActorDisplacements(motion.motion, actor.features);
  GltfExportOptions gltf;
  gltf.name = "actor";
  gltf.fps = ctx.config.stages.fps;
  const std::string path = JoinPath(ctx.config.out, "actor.glb");
  const Eigen::Vector3d centre = BoundingBoxCentre(actor.rig.rest.V);
  const std::vector<MotionHeadPose> head =
      ctx.config.stages.head_pose ? TransferHeadMotion(motion.motion.head_poses, centre, centre)
                                  : std::vector<MotionHeadPose>();
  const GltfExportStats glb = ExportAnimationGltf(path, actor.rig, disp, motion.motion.frame_names, gltf, head);
  std::vector<Eigen::VectorXd> errors;
  const RigEvaluator eval(actor.rig);
  for (size_t f = 0; f < motion.frames.size(); ++f)
    errors.push_back(VertexErrors(eval.Apply(disp[f]), motion.frames[f].V));
  ctx.log.Done("actor: export", t0, {{"out", path}, {"frames", glb.frames}, {"joints", glb.joints}});
  return errors;
}

// What report.html shows: the two rigs playing, their errors, the previews.
struct ViewerModels {
  std::string take_glb;  // the take's scans ("" = none)
  const Rig* actor_rig = nullptr;
  std::vector<Eigen::VectorXd> actor_errors;
  std::vector<bool> actor_mask;
  const Rig* target_rig = nullptr;
  RetargetOutcome target;
};

// report.html (when asked and possible), report.md, report.json.
void WriteReports(RunContext& ctx, const RunPlan& plan, const PipelineRunOptions& run,
                  const ViewerModels& models) {
  json& report = ctx.report;
  if (plan.viewer) {
    const auto tv = Clock::now();
    ViewerInputs vi;
    vi.title = run.title.empty() ? "facerig run: " + fs::path(ctx.config.where).filename().string()
                                 : run.title;
    vi.models.push_back({"actor: its rig's reconstruction", "actor.glb", {}, {}, models.actor_rig,
                         models.actor_errors, models.actor_mask});
    if (models.target_rig)
      vi.models.push_back({"target: retargeted", "animation.glb", {}, {}, models.target_rig,
                           models.target.errors, models.target.mask});
    const std::string& onto = models.target.onto_file;
    if (!onto.empty() && fs::path(onto).extension() == ".glb")  // a .gltf may refer to files beside it
      vi.models.push_back({"character: " + fs::path(onto).filename().string(),
                           fs::path(onto).filename().string(), "facerig",
                           models.target.onto_face_node, nullptr, {}, {}});
    if (!models.take_glb.empty())  // the scans the actor was tracked on, beside it
      vi.models.push_back({"take: its scans", models.take_glb, {}, {}, nullptr, {}, {}});
    for (const auto& [file, caption] : ctx.previews) vi.previews.push_back({file, caption});
    report["viewer"] = WriteViewerReport(ctx.config.out, report, vi);
    report["viewer"]["seconds"] = SecondsSince(tv);
    LogInfo(run.log_prefix + ": viewer (" + FixedDecimals(SecondsSince(tv), 2) + " s)");
  } else if (ctx.config.stages.viewer) {
    report["viewer"] = {{"skipped", plan.viewer_note}};
  }
  WriteTextFileAtomically(JoinPath(ctx.config.out, "report.md"), PipelineReportMarkdown(report));
  WriteTextFileAtomically(JoinPath(ctx.config.out, "report.json"), report.dump(2) + "\n");
}

}  // namespace

json RunPipeline(const PipelineConfig& config, const PipelineRunOptions& run) {
  const auto start = Clock::now();
  const RunPlan plan = PlanRun(config);

  json report;
  report["format"] = "facerig.report";
  report["version"] = 1;
  report["config"] = config.where;
  report["out"] = config.out;
  report["stages"] = json::array();
  for (const auto& st : run.extra_stages) report["stages"].push_back(st);
  RunContext ctx{config, report, StageLog{report["stages"], run.log_prefix}, run.extra_previews,
                 JoinPath(config.out, "actor"), JoinPath(config.out, "target")};
  MakeDirectories(ctx.actor_dir);
  if (config.target.present) MakeDirectories(ctx.target_dir);

  const ActorResult actor = RunActorStages(ctx);
  ViewerModels models;
  models.actor_rig = &actor.rig;
  models.actor_mask = EvaluationMask(actor.rig);
  for (size_t v = 0; v < models.actor_mask.size(); ++v)
    models.actor_mask[v] = models.actor_mask[v] && actor.face.mapped[v];
  const MotionResult motion = RunMotionStage(ctx, plan, actor, models.actor_mask);
  EvaluateActor(ctx, plan, actor, motion, models.actor_mask);
  models.take_glb = motion.take_glb;

  TargetResult target;
  if (config.target.present) {
    target = RunTargetStages(ctx, actor);
    models.target_rig = target.rig.get();
    if (plan.has_motion) models.target = RunRetargetStage(ctx, plan, actor, motion, target);
  }
  if (plan.has_motion) models.actor_errors = ExportActor(ctx, actor, motion);

  // With stages run elsewhere (the demo's synth and scan), their time counts too.
  double extra_seconds = 0;
  for (const auto& st : run.extra_stages)
    if (st.contains("seconds") && st["seconds"].is_number()) extra_seconds += st["seconds"].get<double>();
  report["total_seconds"] = SecondsSince(start) + extra_seconds;
  WriteReports(ctx, plan, run, models);
  return report;
}

}  // namespace facerig
