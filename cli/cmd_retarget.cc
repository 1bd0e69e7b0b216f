// `facerig correspond` and `facerig retarget`.
#include <filesystem>
#include <nlohmann/json.hpp>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/stage_common.h"
#include "cli/stage_names.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/gltf_io.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "core/safe_path.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "retarget/correspond.h"
#include "retarget/correspond_preview.h"
#include "retarget/export_gltf.h"
#include "retarget/head_motion.h"
#include "retarget/gltf_onto.h"
#include "retarget/transfer_motion.h"
#include "rig/rig.h"

namespace facerig {
namespace fs = std::filesystem;

namespace {

// Landmarks from a file when given, else detected on the mesh (mm, all cues).
LandmarkSet LandmarksFor(const Mesh& mesh, const std::string& path, const std::string& what,
                         double mm_per_unit = 1.0) {
  if (!path.empty()) {
    LandmarkSet set = ReadLandmarks(path);
    ValidateLandmarks(set, mesh, path);
    return set;
  }
  LogInfo("detecting landmarks on the " + what, true);
  DetectLandmarksOptions options;
  options.mm_per_unit = mm_per_unit;
  return MakeLandmarkSet(mesh, DetectLandmarks(mesh, options));
}

// The features a rig was fitted with.
Features RigFeatures(const Rig& rig) {
  Features f = MakeFeatures(rig.rest, rig.feature_vertices);
  for (int k = 0; k < f.size(); ++k) f.items[k].id = rig.feature_ids[k];
  return f;
}

GltfOntoStats WriteMorphsOnto(const std::string& onto, const ReadMeshOptions& read,
                              const std::string& out, const Rig& target, const RetargetResult& r,
                              const std::vector<MotionHeadPose>& poses, const GltfOntoOptions& o) {
  std::vector<RowMatrixX3d> frames;
  const RigEvaluator eval(target);
  for (const auto& d : r.feature_displacements) frames.push_back(eval.Apply(d));
  return WriteAnimationOnto(onto, read, out, target.rest.V, frames, r.frame_names, poses, o);
}

std::string DescribeOnto(const GltfOntoStats& st, bool skin) {
  std::string s = skin ? std::to_string(st.joints_added) + " joints added under '" + st.host_node +
                             "' to the skin of '" + st.face_node + "'"
                       : std::to_string(st.new_targets) + " morph targets on '" + st.face_node +
                             "' (" + std::to_string(st.primitives) + " primitives)";
  if (!st.head_node.empty()) s += ", head pose on '" + st.head_node + "'";
  if (skin && st.negative_weights > 0)
    s += "; " + std::to_string(st.negative_weights) +
         " negative rig weights left out (skins hold none): --as morphs is exact";
  if (skin && st.truncated_vertices > 0)
    s += "; " + std::to_string(st.truncated_vertices) + " vertices kept their 8 largest influences";
  return s;
}

}  // namespace

int RunCorrespond(int argc, char** argv) {
  CLI::App app{"Place the actor's feature points on a target face (similarity + thin-plate warp "
               "from corresponding landmarks, dense non-rigid registration of the actor's "
               "surface onto the target, features read off the registered surface)",
               "facerig correspond"};
  std::string source, source_features, source_lm, target, target_lm, out, report, preview,
      units = "mm", gltf_mesh;
  app.add_option("--source", source, "Actor mesh (mm)")->required();
  app.add_option("--source-features", source_features, "Actor features.json")->required();
  app.add_option("--source-landmarks", source_lm, "Actor landmarks.json (detected if absent)");
  app.add_option("--target", target, "Target mesh (mm; glTF in metres)")->required();
  AddGltfMeshOption(app, gltf_mesh);
  app.add_option("--target-landmarks", target_lm, "Target landmarks.json (detected if absent)");
  app.add_option("--out", out, "Output target features.json (same feature ids)")->required();
  app.add_option("--report", report, "Write the correspondence summary as JSON");
  app.add_option("--preview", preview,
                 "Write a PNG: target, registered actor over the target, residual heatmap");
  app.add_option("--units", units,
                 "The target mesh's units (mm, cm, dm, m; the actor is in mm): a target far "
                 "smaller or larger than the actor in these units is an error")
      ->capture_default_str();
  AddVerbosityFlags(app);
  return RunCommand("correspond", app, argc, argv, [&] {
    const Mesh actor = ReadMesh(source, FaceReadOptions());
    CheckFaceSize(actor, 1.0, source);
    Features features = ReadFeatures(source_features);
    ValidateFeatures(features, actor, source_features);
    const double mm_per_unit = UnitsToMillimetres(units);
    const Mesh tgt = ReadMesh(target, CliReadOptions(gltf_mesh, app));
    CheckFaceSize(tgt, mm_per_unit, target);
    const LandmarkSet alm = LandmarksFor(actor, source_lm, "actor");
    const LandmarkSet tlm = LandmarksFor(tgt, target_lm, "target", mm_per_unit);
    CorrespondOptions options;
    options.expected_scale = 1.0 / mm_per_unit;
    const Correspondence c = Correspond(actor, features, alm, tgt, tlm, options);
    // Everything is computed before the first file is written (an error writes nothing).
    const cv::Mat image = preview.empty() ? cv::Mat() : CorrespondPreview(actor, tgt, c);
    WriteFeatures(out, c.target_features);
    if (!report.empty()) WriteTextFileAtomically(report, CorrespondenceReportJson(c) + "\n");
    if (!preview.empty()) WriteImageAtomically(preview, image);
    LogInfo("correspond: " + std::to_string(c.target_features.size()) + " features placed, " +
            std::to_string(c.unplaced_ids.size()) + " not placed -> " + out);
  });
}

int RunRetarget(int argc, char** argv) {
  CLI::App app{"Drive the target's rig with the actor's feature motion and export the animation "
               "(glTF 2.0 .glb/.gltf skin or morph targets, or a PLY/OBJ sequence into DIR/)",
               "facerig retarget"};
  std::string source_rig_path, target_rig_path, source_lm, target_lm, out, transfer = "local",
                                                                         as = "skin",
                                                                         format = "ply";
  std::vector<std::string> motion_inputs;
  GltfExportOptions gltf;
  GltfOntoOptions onto_options;
  std::string onto, gltf_mesh;
  bool blendshapes = false, no_head_pose = false;
  app.add_option("--source-rig", source_rig_path, "Actor .rig")->required();
  app.add_option("--target-rig", target_rig_path, "Target .rig (fitted on corresponded features)")
      ->required();
  app.add_option("--motion", motion_inputs,
                 "facerig.motion JSON, or a folder / list of actor meshes (actor topology)")
      ->required();
  app.add_option("--source-landmarks", source_lm, "Actor landmarks.json (detected if absent)");
  app.add_option("--target-landmarks", target_lm, "Target landmarks.json (detected if absent)");
  app.add_option("--out", out, "Output .glb / .gltf, or a folder ending in / for a mesh sequence")
      ->required();
  app.add_option("--transfer", transfer, "local (scaled to the target's local frame) | direct")
      ->check(CLI::IsMember(Names(TransferModeNames())))
      ->capture_default_str();
  std::string local_frame = "smooth";
  app.add_option("--local-frame", local_frame,
                 "--transfer local: smooth (global rotation, per-feature neighbourhood scale; "
                 "the default) | neighbour (each neighbourhood's least-squares similarity) | warp "
                 "(the 3x3 Jacobian of the actor->target warp)")
      ->check(CLI::IsMember({"smooth", "neighbour", "warp"}))
      ->capture_default_str();
  app.add_option("--as", as, "glTF animation: skin | morphs")
      ->check(CLI::IsMember(Names(GltfAnimationNames())))
      ->capture_default_str();
  app.add_flag("--blendshapes", blendshapes,
               "Write each motion frame as a named morph target (a blendshape rig), no animation");
  app.add_option("--fps", gltf.fps, "Frames per second")->capture_default_str();
  app.add_option("--onto", onto,
                 "The character's own .glb/.gltf (the target rig fitted on its face mesh): "
                 "--out is that file with the animation added as morph targets (or, with --as "
                 "skin, as feature joints in the face mesh's skin), all else kept");
  AddGltfMeshOption(app, gltf_mesh);
  app.add_option("--name", gltf.name, "Name of the animation (and of the exported mesh node)")
      ->capture_default_str();
  app.add_option("--head-joint", onto_options.head_joint,
                 "--onto: the node that takes the motion's head pose (default: a skin joint "
                 "named *head*, else the face mesh's node)");
  app.add_flag("--no-head-pose", no_head_pose,
               "Leave a tracked motion's head pose out of the glTF (else it moves the skin's "
               "root joint, the mesh node in morph mode, or --onto's head joint)");
  std::string preview;
  app.add_option("--preview", preview,
                 "PNG: the target at rest and at the frame that moves most (--onto: the "
                 "character's face mesh, textured)");
  app.add_option("--format", format, "Mesh sequence format: ply | obj")
      ->check(CLI::IsMember({"ply", "obj"}))
      ->capture_default_str();
  AddVerbosityFlags(app);
  ReadMeshOptions read;  // the character's, picked once (--onto)
  Mesh face;             // its face mesh as read
  return RunCommand("retarget", app, argc, argv, [&] {
    const Rig source = ReadRig(source_rig_path);
    const Rig target = ReadRig(target_rig_path);
    const Features source_features = RigFeatures(source);
    if (!onto.empty()) {  // before any work: the rig must be fitted on the character's face
      read = CliReadOptions(gltf_mesh, app);
      face = ReadMesh(onto, read);
      if (!IsGltfPath(onto)) throw InvalidInput("--onto " + onto + " is not a .glb/.gltf; give the character's glTF");
      if (face.num_vertices() != target.rest.num_vertices())
        throw InvalidInput("the target rig has " + std::to_string(target.rest.num_vertices()) +
                           " vertices, the face mesh of " + onto + " " +
                           std::to_string(face.num_vertices()) +
                           "; fit the target rig on the character's face (facerig fit --in " + onto + ")");
    }

    FeatureMotion motion;
    if (motion_inputs.size() == 1 && fs::path(motion_inputs[0]).extension() == ".json") {
      motion = ReadMotion(motion_inputs[0]);
    } else {
      const std::vector<std::string> files = ExpandMeshList(motion_inputs);
      std::vector<Mesh> meshes;
      std::vector<std::string> names;
      for (const auto& f : files) {
        meshes.push_back(ReadMesh(f));
        names.push_back(FrameName(f));
      }
      motion = MotionFromMeshes(source_features, meshes, names);
    }

    const bool to_dir = !out.empty() && (out.back() == '/' || fs::is_directory(out));
    if (to_dir)  // every frame becomes a file: refuse unsafe names before any work
      CheckFileStems(motion.frame_names, "motion frame name",
                     motion_inputs.size() == 1 ? motion_inputs[0] : "--motion");
    const LandmarkSet alm = LandmarksFor(source.rest, source_lm, "actor");
    const LandmarkSet tlm = LandmarksFor(target.rest, target_lm, "target");
    const Correspondence c = Correspond(source.rest, source_features, alm, target.rest, tlm);
    TransferOptions to;
    to.mode = FromName(TransferModeNames(), transfer, "--transfer");
    to.local_frame = local_frame == "warp"        ? LocalFrame::kWarpJacobian
                     : local_frame == "neighbour" ? LocalFrame::kNeighbourSimilarity
                                                  : LocalFrame::kSmoothSimilarity;
    const FeatureTransfer ft = BuildFeatureTransfer(c, source.rest, source_features, target, to);
    const RetargetResult result = RetargetMotion(ft, motion, source_features);

    if (!onto.empty()) {
      onto_options.fps = gltf.fps;
      onto_options.name = gltf.name;
      onto_options.head_pose = !no_head_pose;
      const bool skin = app.get_option("--as")->count() > 0 &&
                        FromName(GltfAnimationNames(), as, "--as") == GltfAnimation::kSkin;
      LogInfo("retarget: " + DescribeOnto(skin ? WriteSkinOnto(onto, read, out, target,
                                                               result.feature_displacements,
                                                               result.frame_names,
                                                               motion.head_poses, onto_options)
                                               : WriteMorphsOnto(onto, read, out, target, result,
                                                                 motion.head_poses, onto_options),
                                          skin));
    } else if (to_dir) {
      ExportMeshSequence(out, target, result.feature_displacements, result.frame_names, format);
    } else if (blendshapes) {
      std::vector<RowMatrixX3d> shapes;
      const RigEvaluator eval(target);  // eq. (6): PackWeights once, ApplyPackedWeights per shape
      for (const auto& d : result.feature_displacements) shapes.push_back(eval.Apply(d));
      ExportBlendshapesGltf(out, target.rest, shapes, result.frame_names, gltf);
    } else {
      gltf.mode = FromName(GltfAnimationNames(), as, "--as");
      const std::vector<MotionHeadPose> head =
          no_head_pose ? std::vector<MotionHeadPose>()
                       : TransferHeadMotion(motion.head_poses, BoundingBoxCentre(source.rest.V),
                                            BoundingBoxCentre(target.rest.V));
      const GltfExportStats stats = ExportAnimationGltf(out, target, result.feature_displacements,
                                                        result.frame_names, gltf, head);
      if (stats.truncated_vertices > 0) {
        LogInfo("retarget: " + std::to_string(stats.truncated_vertices) +
                " vertices had more than " + std::to_string(gltf.max_influences) +
                " influences (largest dropped weight " + std::to_string(stats.max_dropped_weight) +
                "); use --as morphs for an exact animation");
      }
    }
    if (!preview.empty()) {
      const int shown = MostMovingFrame(result.feature_displacements);
      Mesh moved = onto.empty() ? target.rest : face;
      const Mesh rest = moved;
      moved.V = RigEvaluator(target).Apply(result.feature_displacements[shown]);
      WriteImageAtomically(preview, SideBySide({RenderPreview(rest), RenderPreview(moved)},
                                               {"rest", result.frame_names[shown]}));
    }
    LogInfo("retarget: " + std::to_string(result.frame_names.size()) + " frames (" + transfer +
            ") -> " + out);
  });
}

}  // namespace facerig
