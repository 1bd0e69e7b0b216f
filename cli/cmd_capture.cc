// `facerig capture` and `facerig clean`.
#include <nlohmann/json.hpp>

#include "capture/clean_mesh.h"
#include "cli/cli_common.h"
#include "cli/commands.h"
#include "cli/stage_common.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "core/topology.h"

namespace facerig {

void WritePreviewIfAsked(const std::string& path, const Mesh& mesh) {
  if (path.empty()) return;
  WriteImageAtomically(path, RenderPreview(mesh));
}

int RunCapture(int argc, char** argv) {
  CLI::App app{"Turn a reconstruction input (stereo pair, Gray-code captures, multi-view images, "
               "a COLMAP workspace or a point cloud) into one coloured face mesh (mm, in the "
               "calibration's world frame)",
               "facerig capture"};
  std::string stereo, sl, mv, colmap, points, out, preview, units = "mm";
  auto* group = app.add_option_group("input", "exactly one input");
  group->add_option("--stereo", stereo, "Stereo folder: left.png right.png calibration.yml");
  group->add_option("--structured-light", sl,
                    "Structured-light folder: cam0/ cam1/ Gray-code frames, calibration.yml");
  group->add_option("--multiview", mv, "Multi-view folder: images/ (+ calibration.yml, sparse/)");
  group->add_option("--colmap", colmap, "COLMAP workspace (sparse/, dense/fused.ply, meshes)");
  group->add_option("--points", points, "Point cloud PLY (with or without normals/colours)");
  group->require_option(1);
  app.add_option("--out", out, "Output mesh (PLY/OBJ)")->required();
  app.add_option("--units", units, "Units of a COLMAP workspace or point cloud: mm|cm|dm|m")
      ->capture_default_str();
  app.add_option("--preview", preview, "Write a PNG rendering of the result");
  AddVerbosityFlags(app);
  return RunCommand("capture", app, argc, argv, [&] {
    const auto [kind, path] = !stereo.empty() ? std::pair{CaptureKind::kStereo, stereo}
                              : !sl.empty()   ? std::pair{CaptureKind::kStructuredLight, sl}
                              : !mv.empty()   ? std::pair{CaptureKind::kMultiview, mv}
                              : !colmap.empty() ? std::pair{CaptureKind::kColmap, colmap}
                                                : std::pair{CaptureKind::kPoints, points};
    const Mesh mesh = CaptureFace(kind, path, units);
    WriteMesh(out, mesh);
    WritePreviewIfAsked(preview, mesh);
    LogInfo("capture: " + std::to_string(mesh.num_vertices()) + " vertices, " +
            std::to_string(mesh.num_faces()) + " faces -> " + out);
  });
}

int RunClean(int argc, char** argv) {
  CLI::App app{"Fix the scan defects: islands, non-manifold edges and vertices, degenerate and "
               "duplicate faces, spiky borders, holes up to a size limit; optional denoising "
               "and decimation",
               "facerig clean"};
  std::string in, out, report_path, preview, units = "mm";
  CleanOptions options;
  app.add_option("--in", in, "Input mesh")->required();
  app.add_option("--out", out, "Output mesh")->required();
  app.add_option("--report", report_path, "Write what was fixed as JSON");
  app.add_option("--units", units, "Units of the input mesh: mm|cm|dm|m")->capture_default_str();
  app.add_option("--max-hole-edges", options.max_hole_edges, "Fill holes up to this many edges")
      ->capture_default_str();
  app.add_option("--max-hole-diameter", options.max_hole_diameter_mm,
                 "Fill holes up to this diameter (mm)")
      ->capture_default_str();
  app.add_option("--min-component-fraction", options.min_component_fraction,
                 "Drop pieces smaller than this share of the faces")
      ->capture_default_str();
  app.add_option("--trim-border", options.border_trim_width_mm,
                 "Trim a band of this width (mm) along the border")
      ->capture_default_str();
  app.add_option("--denoise", options.denoise_iterations, "Bilateral denoising iterations")
      ->capture_default_str();
  app.add_option("--target-vertices", options.target_vertices,
                 "Decimate to about this many vertices (0 = off)")
      ->capture_default_str();
  app.add_option("--preview", preview, "Write a PNG rendering of the result");
  AddVerbosityFlags(app);
  return RunCommand("clean", app, argc, argv, [&] {
    if (!options.Check()) throw InvalidInput("invalid clean options; see 'facerig clean --help'");
    ReadMeshOptions ro = CliReadOptions("", app);
    ro.scale = UnitsToMillimetres(units);
    Mesh mesh = ReadMesh(in, ro);
    CheckFaceSize(mesh, 1.0, in);
    const CleanReport report = CleanMesh(mesh, options);
    WriteMesh(out, mesh);
    if (!report_path.empty()) {
      nlohmann::json j = ToJson(report);
      j["format"] = "facerig.clean_report";
      j["version"] = 1;
      j["input"] = in;
      j["output"] = out;
      WriteTextFileAtomically(report_path, j.dump(2) + "\n");
    }
    WritePreviewIfAsked(preview, mesh);
    LogInfo("clean: " + std::to_string(mesh.num_vertices()) + " vertices -> " + out);
  });
}

}  // namespace facerig
