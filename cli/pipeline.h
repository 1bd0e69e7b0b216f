// `facerig run --config pipeline.json`: the pipeline file (docs/pipeline.md, "Pipeline file")
// parsed to a PipelineConfig, and the runner that chains every stage for an actor and a
// target in-process, writing each stage's file, report.json, report.md and report.html.
//
// The parser (cli/pipeline_config.cc) needs only the standard library, nlohmann::json and
// core/errors: the fuzz target fuzz/fuzz_pipeline.cc links it without the pipeline's stages.
// The runner is cli/pipeline.cc.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "cli/stage_names.h"

namespace facerig {

/// One frame of a blendshape sequence: neutral + sum_s w_s (shape_s - neutral).
struct PipelineBlendFrame {
  std::string name;
  std::map<std::string, double> weights;
};

/// Actor motion ("actor.motion").
struct PipelineMotion {
  enum class Kind { kNone, kMeshes, kJson, kBlendshapes, kTake };
  Kind kind = Kind::kNone;
  /// kMeshes: folders (expanded at run time, sorted) and mesh files, in the actor input
  /// mesh's topology; frame names are the file names without extension.
  std::vector<std::string> meshes;
  /// kJson: a facerig.motion file (feature positions per frame, mm).
  std::string json;
  /// kBlendshapes: the folder of `<shape>.ply` meshes (actor topology) and the frames
  /// (when the file gives none: every shape of the folder at weight 1, named as the shape).
  std::string shapes_dir;
  std::vector<PipelineBlendFrame> frames;
  /// kTake: a take folder that `facerig track` reads (frame meshes or capture folders), the
  /// units of its meshes, an optional facerig.take truth (take.json; needs the actor as a
  /// mesh of the truth's topology) and the most frames that may be flagged (-1: any).
  std::string take, take_units = "mm", take_truth;
  int max_bad_frames = -1;
};

struct PipelineActor {
  /// Exactly one of `mesh` and a capture (`captured`) is given.
  std::string mesh;
  /// A captured actor: how, and its folder (a file for kPoints).
  bool captured = false;
  CaptureKind capture_kind = CaptureKind::kStructuredLight;
  std::string capture_path;
  /// mm | cm | dm | m: the input mesh's (or a COLMAP/points capture's) units.
  std::string units = "mm";
  /// Optional landmarks.json of the input mesh (given instead of detected).
  std::string landmarks;
  /// Optional ground truth: landmarks (a facerig.landmarks file, mm) and, for a captured
  /// actor, the true surface (a mesh in the capture's frame, in `units`).
  std::string landmarks_truth, surface_truth;
  PipelineMotion motion;
};

struct PipelineTarget {
  bool present = false;
  std::string mesh;
  std::string units = "mm";
  std::string landmarks, landmarks_truth;
  /// The mesh is a character's glTF: its face mesh is rigged as read (not cleaned) and the
  /// animation is also written back into a copy of the file, `<stem>_animated.glb|gltf`.
  bool onto = false;
  /// How: morph targets (`"onto": true` or "morphs") or feature joints in the face mesh's skin
  /// (`"onto": "skin"`), retarget/gltf_onto.h.
  bool onto_skin = false;
  /// Ground truth of the retargeted frames: kMeshes = a folder of target-topology meshes
  /// named like the motion frames; kShapes = `<shape>.ply` of the target's topology, with
  /// the actor's blendshape weights applied (the same linear rule).
  enum class Truth { kNone, kMeshes, kShapes };
  Truth truth = Truth::kNone;
  std::string truth_dir;
};

/// "stages": defaults are those of the single-stage commands.
struct PipelineStages {
  // clean (actor and target)
  int clean_target_vertices = 0;
  double clean_max_hole_diameter_mm = 12.0;
  bool clean_fill_holes = true;
  // landmarks (detection on actor and target)
  bool landmarks_dlib = true;
  bool landmarks_colour = true;
  // sample (actor)
  int sample_count = 300;
  double sample_spacing_mm = 0.0;
  bool sample_whole_mesh = false;
  double sample_margin_mm = 80.0;
  // segment (actor)
  SegmentMethod segment_method = SegmentMethod::kCombined;
  // fit (actor and target); empty = the fit command's default (bezier2)
  std::string fit_method;
  // fit (actor): folder of training shapes in the actor rig's topology; empty = untrained
  std::string fit_train;
  // retarget + export
  TransferMode transfer = TransferMode::kLocal;
  GltfAnimation as = GltfAnimation::kSkin;
  /// A tracked motion's head pose on the glTF's root joint (or mesh node).
  bool head_pose = true;
  double fps = 30.0;
  // report.html
  bool viewer = true;
};

struct PipelineConfig {
  /// The config file (for error messages) and the folder relative paths were resolved in.
  std::string where, base_dir;
  /// Output folder (resolved; empty when the file names none and --out must give it).
  std::string out;
  PipelineActor actor;
  PipelineTarget target;
  PipelineStages stages;
};

/// Parses a pipeline file. `where` names it in errors; relative paths are resolved against
/// `base_dir`. Throws InvalidInput (bad JSON, another format or version, an unknown key, a
/// value of the wrong type or range, a captured actor with mesh motion, ...) or IoError (an
/// input that does not exist), each with the one-line message of docs/pipeline.md.
PipelineConfig ParsePipelineConfig(const std::string& json_text, const std::string& where,
                                   const std::string& base_dir);

/// Reads and parses `path` (relative paths against its folder).
PipelineConfig ReadPipelineConfig(const std::string& path);

/// Extras for callers that wrap the runner (`facerig demo`).
struct PipelineRunOptions {
  /// Prefix of the progress lines ("run: actor clean (1.2 s)").
  std::string log_prefix = "run";
  /// report.html's title (default: derived from the inputs).
  std::string title;
  /// Stages run elsewhere, put first in report.json / report.md (each an object with
  /// "stage" and "seconds").
  nlohmann::json extra_stages = nlohmann::json::array();
  /// More previews for report.html: (file relative to the output folder, caption).
  std::vector<std::pair<std::string, std::string>> extra_previews;
};

/// Runs every stage of `config` (config.out must be set) and returns report.json's contents.
/// Checks everything it can (inputs, frame names, truth files, the viewer's assets) before
/// the first stage; report.json / report.md / report.html are written last, so a failed run
/// leaves none of them.
nlohmann::json RunPipeline(const PipelineConfig& config, const PipelineRunOptions& options = {});

/// The report as Markdown: a table of the stages (seconds, what each did) and a table of
/// every error summary (objects with at least two of mean/median/p95/max/rms).
std::string PipelineReportMarkdown(const nlohmann::json& report);

}  // namespace facerig
