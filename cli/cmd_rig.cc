// `facerig segment`, `fit`, `reconstruct` and `eval`.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/stage_names.h"
#include "cli/train_shapes.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "core/safe_path.h"
#include "landmarks/features_io.h"
#include "retarget/transfer_motion.h"
#include "rig/evaluate.h"
#include "rig/fit_rig.h"
#include "rig/reconstruct.h"
#include "rig/rig.h"
#include "rig/segment.h"
#include "rig/segments_io.h"

namespace facerig {
namespace fs = std::filesystem;

std::vector<std::string> ExpandMeshList(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const auto& in : inputs) {
    std::error_code ec;
    if (fs::is_directory(in, ec)) {
      std::vector<std::string> found;
      for (const auto& e : fs::directory_iterator(in)) {
        if (e.is_regular_file() && FormatFromPath(e.path().string()) != MeshFormat::kAuto)
          found.push_back(e.path().string());
      }
      std::sort(found.begin(), found.end());
      if (found.empty()) {
        throw InvalidInput("no mesh file (PLY/OBJ/STL/OFF) in folder " + in +
                           "; give a folder of frames or a list of meshes");
      }
      files.insert(files.end(), found.begin(), found.end());
    } else {
      files.push_back(in);
    }
  }
  if (files.empty()) throw InvalidInput("no frames given; pass a folder or a list of meshes");
  return files;
}

std::string FrameName(const std::string& path) { return fs::path(path).stem().string(); }

namespace {

Features ReadFeaturesFor(const std::string& path, const Mesh& mesh) {
  Features features = ReadFeatures(path);
  ValidateFeatures(features, mesh, path);
  return features;
}

}  // namespace

int RunSegment(int argc, char** argv) {
  CLI::App app{"Build the segmentation mesh over the features and assign every vertex to a "
               "segment (A* paths + BFS, slerp-plane pyramids, combined)",
               "facerig segment"};
  std::string in, features_path, out, method = "combined", preview, gltf_mesh;
  SegmentOptions options;
  app.add_option("--in", in, "Mesh (mm; glTF in metres)")->required();
  AddGltfMeshOption(app, gltf_mesh);
  app.add_option("--features", features_path, "features.json of this mesh")->required();
  app.add_option("--out", out, "Output segments.json")->required();
  app.add_option("--method", method, "combined | geometric | topological")
      ->check(CLI::IsMember(Names(SegmentMethodNames())))
      ->capture_default_str();
  app.add_option("--preview", preview, "Write a PNG with every segment in its own colour");
  AddVerbosityFlags(app);
  return RunCommand("segment", app, argc, argv, [&] {
    options.method = FromName(SegmentMethodNames(), method, "--method");
    const Mesh mesh = ReadMesh(in, CliReadOptions(gltf_mesh, app));
    CheckFaceSize(mesh, 1.0, in);
    const Features features = ReadFeaturesFor(features_path, mesh);
    const Segmentation seg = SegmentMesh(mesh, features, options);
    WriteSegmentation(out, seg, features);
    if (!preview.empty()) {
      Mesh shown = mesh;
      shown.C = LabelColors(seg.vertex_segment);
      shown.texture = cv::Mat();
      WriteImageAtomically(preview, RenderPointsPreview(shown, features.vertices()));
    }
    LogInfo("segment: " + std::to_string(seg.triangles.rows()) + " segments, " +
            std::to_string(seg.disagreements) + " vertices where the methods disagree -> " + out);
  });
}

int RunFit(int argc, char** argv) {
  std::string methods;
  for (const auto& m : FitMethods()) methods += (methods.empty() ? "" : " | ") + m;
  CLI::App app{"Fit the rig: per-vertex weights over the features, written as a self-contained "
               ".rig file. Default bezier2: eqs. 1-5 of the paper; sparse-biharmonic: at most 8 "
               "weights per vertex, the best sparse approximation of the dense biharmonic "
               "interpolant (docs/method/rig.md; its negative weights need retarget --as morphs); "
               "the others are baselines",
               "facerig fit"};
  std::string in, features_path, segments_path, out, train, gltf_mesh;
  FitOptions options;
  app.add_option("--in", in, "Mesh (mm; glTF in metres)")->required();
  AddGltfMeshOption(app, gltf_mesh);
  app.add_option("--features", features_path, "features.json of this mesh")->required();
  app.add_option("--segments", segments_path, "segments.json (computed when not given)");
  app.add_option("--out", out, "Output .rig")->required();
  app.add_option("--method", options.method, methods)
      ->check(CLI::IsMember(FitMethods()))
      ->capture_default_str();
  app.add_option("--seam-blend", options.bezier.seam_blend,
                 "bezier2/bezier3: blend the weights of neighbouring segments within this "
                 "fraction (0..1] of the band at each shared side (smooth across segment edges, at "
                 "most 8 influences, docs/method/rig-segmentation.md); 0 = off")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  app.add_option("--train", train,
                 "Folder of the actor's expressions in this mesh's topology (track --dense "
                 "output, or a blendshape set): refit each vertex's weights on its support to "
                 "reproduce them, regularised toward the geometric weights, the strength by "
                 "cross-validation (docs/method/rig.md)");
  AddVerbosityFlags(app);
  return RunCommand("fit", app, argc, argv, [&] {
    const Mesh mesh = ReadMesh(in, CliReadOptions(gltf_mesh, app));
    CheckFaceSize(mesh, 1.0, in);
    const Features features = ReadFeaturesFor(features_path, mesh);
    Segmentation seg;
    const Segmentation* seg_ptr = nullptr;
    if (!segments_path.empty()) {
      seg = ReadSegmentation(segments_path, features);
      seg_ptr = &seg;
    }
    Rig rig = FitRig(mesh, features, seg_ptr, options);
    if (!train.empty()) TrainRigOnFolder(train, "--train", &rig);
    WriteRig(out, rig);
    LogInfo("fit: " + rig.method + " rig, " + std::to_string(rig.num_vertices()) + " vertices, " +
            std::to_string(rig.num_features()) + " features, " +
            std::to_string(rig.weights.nonZeros()) + " weights -> " + out);
  });
}

// Motion from mesh frames (folder or list) on the rig's rest topology.
Motion LoadMeshMotion(const Rig& rig, const std::vector<std::string>& inputs,
                      std::vector<Mesh>* meshes_out) {
  const std::vector<std::string> files = ExpandMeshList(inputs);
  std::vector<Mesh> meshes;
  std::vector<std::string> names;
  Progress progress("reading frames", static_cast<long long>(files.size()));
  for (size_t i = 0; i < files.size(); ++i) {
    meshes.push_back(ReadMesh(files[i]));
    if (meshes.back().num_vertices() != rig.num_vertices()) {
      throw InvalidInput("frame has " + std::to_string(meshes.back().num_vertices()) +
                         " vertices but the rig's mesh has " + std::to_string(rig.num_vertices()) +
                         ", " + files[i] + "; frames must have the actor's neutral topology");
    }
    names.push_back(FrameName(files[i]));
    progress.Update(static_cast<long long>(i + 1));
  }
  Motion motion = MotionFromMeshes(rig, meshes, names);
  if (meshes_out) *meshes_out = std::move(meshes);
  return motion;
}

// Motion from a facerig.motion file (absolute feature positions, by feature id when the
// file names them): the same Motion (#F by 3 positions per frame) as from meshes.
Motion LoadJsonMotion(const Rig& rig, const std::string& path) {
  const FeatureMotion fm = ReadMotion(path);
  Features rig_features;
  const RowMatrixX3d rest = rig.FeatureRestPositions();
  for (int k = 0; k < rig.num_features(); ++k) {
    Feature f;
    f.id = rig.feature_ids[k];
    f.vertex = rig.feature_vertices[k];
    f.position = rest.row(k).transpose();
    rig_features.items.push_back(f);
  }
  Motion motion;
  motion.names = fm.frame_names;
  for (RowMatrixX3d d : ActorDisplacements(fm, rig_features)) motion.frames.push_back(d + rest);
  return motion;
}

int RunReconstruct(int argc, char** argv) {
  CLI::App app{"Apply a rig to feature motion (eq. 6): one mesh per frame, named as the input "
               "frames",
               "facerig reconstruct"};
  std::string rig_path, out, format = "ply";
  std::vector<std::string> motion;
  app.add_option("--rig", rig_path, "The .rig file")->required();
  app.add_option("--motion", motion,
                 "facerig.motion JSON, or a folder / list of meshes with the rig's topology")
      ->required();
  app.add_option("--out", out, "Output folder")->required();
  app.add_option("--format", format, "ply | obj")
      ->check(CLI::IsMember({"ply", "obj"}))
      ->capture_default_str();
  AddVerbosityFlags(app);
  return RunCommand("reconstruct", app, argc, argv, [&] {
    const Rig rig = ReadRig(rig_path);
    const Motion m = motion.size() == 1 && fs::path(motion[0]).extension() == ".json"
                         ? LoadJsonMotion(rig, motion[0])
                         : LoadMeshMotion(rig, motion, nullptr);
    const std::string where = motion.size() == 1 ? motion[0] : "--motion";
    CheckFileStems(m.names, "motion frame name", where);
    const std::vector<Mesh> frames = Reconstruct(rig, m);
    MakeDirectories(out);
    for (size_t i = 0; i < frames.size(); ++i)
      WriteMesh(PathInFolder(out, m.names[i], "." + format, "motion frame name", where), frames[i]);
    LogInfo("reconstruct: " + std::to_string(frames.size()) + " frames -> " + out);
  });
}

int RunEval(int argc, char** argv) {
  CLI::App app{"Compare a rig's reconstruction of ground-truth meshes with those meshes: RMS / "
               "mean / p95 / max (mm) over the expressive region, feature vertices excluded; "
               "with --train, the cross-validation of training the rig on a folder of shapes",
               "facerig eval"};
  std::string rig_path, heatmap, train;
  std::vector<std::string> truth;
  double heat_max = 2.0;
  app.add_option("--rig", rig_path, "The .rig file")->required();
  auto* truth_opt =
      app.add_option("--truth", truth, "Folder or list of true meshes (rig topology)");
  app.add_option("--train", train,
                 "Folder of training shapes (rig topology): print the K-fold cross-validation "
                 "of fit --train, trained vs untrained on held-out shapes, per fold and pooled")
      ->excludes(truth_opt);
  app.add_option("--heatmap", heatmap, "Write a PNG heatmap of the worst frame");
  app.add_option("--heatmap-max", heat_max, "Error (mm) shown red in the heatmap")
      ->capture_default_str();
  AddVerbosityFlags(app);
  return RunCommand("eval", app, argc, argv, [&] {
    if (truth.empty() && train.empty())
      throw InvalidInput("nothing to evaluate, eval; give --truth meshes or --train shapes");
    const Rig rig = ReadRig(rig_path);
    if (!train.empty()) {
      const nlohmann::json rep = nlohmann::json::parse(rig.report_json, nullptr, false);
      if (rep.is_object() && rep.contains("train"))
        LogInfo("eval: this rig was trained already; its weights saw its training shapes, so "
                "cross-validate the untrained rig");
      std::vector<std::string> names;
      const auto shapes = ReadTrainingShapes(rig, train, "--train", &names);
      std::cout << TrainReportJson(TrainRig(rig, shapes, names)).dump(2) << "\n";
      return;
    }
    std::vector<Mesh> meshes;
    const Motion m = LoadMeshMotion(rig, truth, &meshes);
    const EvalReport report = EvaluateRig(rig, meshes, m.names);
    if (!heatmap.empty() && report.worst_frame >= 0) {
      Mesh shown = Reconstruct(rig, Motion{{m.names[report.worst_frame]},
                                           {m.frames[report.worst_frame]}})
                       .front();
      shown.C = HeatmapColors(report.worst_errors, heat_max, EvaluationMask(rig));
      shown.texture = cv::Mat();
      WriteImageAtomically(heatmap,
                           SideBySide({RenderPreview(shown)},
                                      {m.names[report.worst_frame] + " (0-" +
                                       std::to_string(heat_max).substr(0, 4) + " mm)"}));
    }
    std::cout << EvalReportToJson(report).dump(2) << "\n";
  });
}

}  // namespace facerig
