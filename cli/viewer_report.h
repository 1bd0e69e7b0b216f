// The report viewer: `report.html` beside the .glb files of an output folder, a
// self-contained page that plays the animations side by side (three.js, copied into the folder)
// with feature points, the segmentation mesh and an error heatmap, the stage report and the
// preview images. It opens from disk (file://) or from a local web server and loads nothing
// from the internet.
//
// Files written under OUT (docs/pipeline.md, "Report viewer"):
//   report.html                 the page (template viewer/src/report.html)
//   viewer/boot.js, report.js, report.css     the viewer (templates in viewer/src/)
//   viewer/three/...            three.js: build/three.module.js, build/three.core.js,
//                               examples/jsm/{loaders/GLTFLoader.js, controls/OrbitControls.js,
//                               utils/BufferGeometryUtils.js, utils/SkeletonUtils.js}, LICENSE
//   viewer/data.js              window.FACERIG_VIEWER = {"format":"facerig.viewer","version":1,
//                               "title","generator","three","report":<report.json>,
//                               "folder","folder_abs" (OUT as given and absolute),
//                               "error_scale_mm","offline":"viewer/offline.js",
//                               "models":[{"label","glb","vertices","frames","joints",
//                                 "animation","focus" (when given),
//                                 "features":{"ids","vertices","segments"}|null,
//                                 "error":{"file","frames","vertices","unit_mm","not_evaluated"}|null}],
//                               "previews":[{"file","caption"}]}
//   viewer/error_<i>.u16        model i's per-frame per-vertex error: little-endian uint16,
//                               frame-major (frames x vertices), micrometres (unit_mm 0.001),
//                               saturating at 65534; 65535 = not evaluated
//   viewer/offline.js           window.FACERIG_OFFLINE = {"modules":{path: source},
//                               "files":{path: base64}}: the same modules and files for a page
//                               opened from disk, where browsers refuse module scripts and fetch
// Every file is written atomically; report.html last.
//
// Where the viewer's own files come from: viewer/src/ and three.js (npm package `three`,
// `npm ci --prefix viewer`), configured at build time (CMake FACERIG_VIEWER_DIR and
// FACERIG_THREE_DIR); the environment variables of the same names override them at run time.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "rig/rig.h"

namespace facerig {

struct ViewerModel {
  /// Shown above the view.
  std::string label;
  /// glTF 2.0 binary written by ExportAnimationGltf (or a character written back by
  /// WriteAnimationOnto / WriteSkinOnto), relative to the output folder (or absolute inside
  /// it). Must have an animation.
  std::string glb;
  /// The animation to play ("" = the file's first) and the node whose mesh the view frames
  /// ("" = the first mesh): a character's own file written back by retarget --onto has its own
  /// nodes and animations beside facerig's.
  std::string animation, focus;
  /// Optional: the rig the glb was written from; gives the feature points (joints
  /// "feature_<id>") and the segmentation triangles of the overlays. Must match the glb's
  /// vertex and joint counts.
  const Rig* rig = nullptr;
  /// Optional ground truth: per animation frame, #V errors (mm) of the shown mesh...
  std::vector<Eigen::VectorXd> frame_errors_mm;
  /// ...over these vertices (#V, empty = all); the others are drawn grey.
  std::vector<bool> error_mask;
};

struct ViewerPreview {
  /// PNG relative to the output folder (or absolute inside it).
  std::string file;
  std::string caption;
};

struct ViewerInputs {
  std::string title;
  std::vector<ViewerModel> models;
  std::vector<ViewerPreview> previews;
  /// Error shown red in the heatmap (mm); the ramp is that of HeatmapColors.
  double error_scale_mm = 2.0;
};

/// Where the viewer's templates and three.js are read from (see the header comment).
std::string ViewerTemplateDir();
std::string ViewerThreeDir();

/// Throws the IoError WriteViewerReport would throw when three.js or the templates are
/// missing: a pipeline can call it before its first stage rather than fail at the end.
void CheckViewerAssets();

/// Writes report.html and viewer/ into `out_dir` (which holds the models and previews).
/// `report` is the stage report (report.json's contents), embedded as is. Returns a summary
/// {"html","files","bytes","offline_bytes","three"}. Throws IoError when three.js or the
/// templates are missing (naming the path and the fix), InvalidInput on inconsistent inputs
/// (a missing model or preview, errors of another size than the model, a rig that does not
/// match its glb).
nlohmann::json WriteViewerReport(const std::string& out_dir, const nlohmann::json& report,
                                 const ViewerInputs& inputs);

}  // namespace facerig
