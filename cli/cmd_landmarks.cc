// `facerig landmarks` and `facerig sample`.
#include <nlohmann/json.hpp>

#include "cli/cli_common.h"
#include "cli/commands.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/landmark_names.h"
#include "core/mesh_io.h"
#include "core/preview.h"
#include "core/progress.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/expressive_region.h"
#include "landmarks/features_io.h"
#include "landmarks/landmarks_io.h"
#include "landmarks/preview.h"
#include "landmarks/sample_features.h"

namespace facerig {
namespace {

// Mesh units given by --units (1 for mm), or 0 for `auto` (estimated from the face).
double UnitsOrAuto(const std::string& units) {
  return units == "auto" ? 0.0 : UnitsToMillimetres(units);
}

}  // namespace

int RunLandmarks(int argc, char** argv) {
  CLI::App app{"Find the fiducial landmarks automatically from curvature, colour, anthropometry "
               "and dlib's 68-point detector on rendered views",
               "facerig landmarks"};
  std::string in, out, preview, units = "auto", gltf_mesh;
  DetectLandmarksOptions options;
  bool no_dlib = false, no_colour = false;
  app.add_option("--in", in, "Input mesh (colour or texture used where present)")->required();
  AddGltfMeshOption(app, gltf_mesh);
  app.add_option("--out", out, "Output landmarks.json")->required();
  app.add_option("--units", units, "Units of the mesh: mm|cm|dm|m|auto")->capture_default_str();
  app.add_option("--preview", preview, "Write a PNG with every landmark marked and labelled");
  app.add_flag("--no-dlib", no_dlib, "Skip the image cue (dlib 68-point detector)");
  app.add_flag("--no-colour", no_colour, "Ignore vertex colour and texture");
  AddVerbosityFlags(app);
  return RunCommand("landmarks", app, argc, argv, [&] {
    options.mm_per_unit = UnitsOrAuto(units);
    options.use_dlib = !no_dlib;
    options.output_dlib68 = !no_dlib;
    options.use_colour = !no_colour;
    const Mesh mesh = ReadMesh(in, CliReadOptions(gltf_mesh, app));
    CheckFaceSize(mesh, options.mm_per_unit, in);
    DetectLandmarksReport report;
    const std::vector<Landmark> landmarks = DetectLandmarks(mesh, options, &report);
    WriteLandmarks(out, MakeLandmarkSet(mesh, landmarks));
    if (!preview.empty()) WriteLandmarkPreview(preview, mesh, report.frame, landmarks);
    int found = 0, missing = 0;
    for (const auto& l : landmarks) (l.found() ? found : missing) += 1;
    for (const auto& note : report.notes) LogInfo("landmarks: " + note, true);
    LogInfo("landmarks: " + std::to_string(found) + " found, " + std::to_string(missing) +
            " missing -> " + out);
  });
}

int RunSample(int argc, char** argv) {
  CLI::App app{"Sample dense, evenly spaced feature points (geodesic farthest-point sampling "
               "seeded with the fiducials) over the expressive face region",
               "facerig sample"};
  std::string in, landmarks_path, out;
  SampleFeaturesOptions options;
  ExpressiveRegionOptions region_options;
  bool whole = false;
  std::string preview, gltf_mesh;
  app.add_option("--in", in, "Input mesh (mm; glTF in metres)")->required();
  AddGltfMeshOption(app, gltf_mesh);
  app.add_option("--landmarks", landmarks_path, "landmarks.json of this mesh")->required();
  app.add_option("--out", out, "Output features.json")->required();
  app.add_option("--count", options.count, "Number of features (0 = use --spacing)")
      ->capture_default_str();
  app.add_option("--spacing", options.spacing_mm, "Target spacing (mm)");
  app.add_option("--margin", region_options.margin_mm,
                 "Geodesic margin (mm) of the region around the landmarks")
      ->capture_default_str();
  app.add_flag("--whole-mesh", whole, "Sample the whole mesh instead of the landmark region");
  app.add_option("--preview", preview, "Write a PNG with the features marked (seeds in red)");
  AddVerbosityFlags(app);
  return RunCommand("sample", app, argc, argv, [&] {
    if (options.spacing_mm > 0 && app.count("--count") == 0) options.count = 0;
    const Mesh mesh = ReadMesh(in, CliReadOptions(gltf_mesh, app));
    CheckFaceSize(mesh, 1.0, in);
    const LandmarkSet set = ReadLandmarks(landmarks_path);
    ValidateLandmarks(set, mesh, landmarks_path);
    std::vector<int> seeds;
    std::vector<std::string> names;
    for (const auto& l : set.landmarks) {
      if (!l.found()) continue;
      if (std::find(seeds.begin(), seeds.end(), l.vertex) != seeds.end()) continue;
      seeds.push_back(l.vertex);
      names.push_back(l.name);
    }
    if (seeds.empty()) {
      throw InvalidInput("no landmark was found, " + landmarks_path +
                         "; run facerig landmarks on this mesh first");
    }
    std::vector<bool> region;
    if (!whole) region = ExpressiveRegion(mesh, seeds, region_options);
    SamplingStats stats;
    const Features features = SampleFeatures(mesh, seeds, names, region, options, &stats);
    WriteFeatures(out, features);
    if (!preview.empty()) {
      std::vector<cv::Scalar> colors;
      for (const auto& f : features.items)
        colors.push_back(f.landmark.empty() ? cv::Scalar(0, 230, 255) : cv::Scalar(40, 40, 230));
      WriteImageAtomically(preview, RenderPointsPreview(mesh, features.vertices(), colors));
    }
    LogInfo("sample: " + std::to_string(stats.count) + " features, spacing min/mean/max " +
            std::to_string(stats.min_spacing_mm) + "/" + std::to_string(stats.mean_spacing_mm) +
            "/" + std::to_string(stats.max_spacing_mm) + " mm, coverage radius " +
            std::to_string(stats.coverage_radius_mm) + " mm -> " + out);
  });
}

}  // namespace facerig
