// Kernels of the stages before the rig, on the built-in synthetic face:
//   curvature  quadric fit over a 4 mm ball at every vertex (landmarks/curvature.h), 100k vertices
//   sampling   geodesic FPS of 300 features seeded with the 15 fiducials (landmarks), 100k vertices
//   landmarks  every fiducial plus dlib's 68 points on three rendered views (landmarks/
//              detect_fiducials.h), 100k textured vertices, the dlib model loaded once before
//   decode     structured light: Gray-code and phase-shift decoding of one 1280x960 camera
//              (capture/structured_light_capture.h), frames already in memory
#include <benchmark/benchmark.h>

#include <filesystem>

#include "capture/structured_light_capture.h"
#include "fixtures/capture_rigs.h"
#include "fixtures/synthface.h"
#include "landmarks/curvature.h"
#include "landmarks/detect_fiducials.h"
#include "landmarks/dlib_landmarks.h"
#include "landmarks/sample_features.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;

const SynthFace& Face100k() {
  static const SynthFace f = [] {
    SynthFaceOptions o;
    o.resolution = 100000;
    o.texture_size = 0;
    return GenerateSynthFace(Identity{}, {}, o);
  }();
  return f;
}

void BM_Curvature(benchmark::State& state) {
  const Mesh& m = Face100k().mesh;
  CurvatureOptions o;
  o.radius_mm = static_cast<double>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(ComputeCurvature(m, o));
  state.counters["vertices"] = m.num_vertices();
}
BENCHMARK(BM_Curvature)->Arg(4)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

void BM_SampleFeatures300(benchmark::State& state) {
  const SynthFace& f = Face100k();
  std::vector<int> seeds;
  std::vector<std::string> names;
  for (const auto& l : f.landmarks) {
    seeds.push_back(l.vertex);
    names.push_back(l.name);
  }
  SampleFeaturesOptions o;
  o.count = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(SampleFeatures(f.mesh, seeds, names, {}, o));
  state.counters["vertices"] = f.mesh.num_vertices();
  state.counters["features"] = o.count;
}
BENCHMARK(BM_SampleFeatures300)->Arg(300)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

// Target: landmarks on a 100k-vertex mesh <= 3 s including the image cue (model loaded once).
void BM_DetectLandmarks(benchmark::State& state) {
  static const SynthFace face = [] {
    SynthFaceOptions o;
    o.resolution = 100000;
    o.texture_size = 1024;
    return GenerateSynthFace(BuiltinIdentity(0), {}, o);
  }();
  DetectLandmarksOptions opt;
  PreloadDlibModel(opt.dlib.model_path);
  DetectLandmarksReport rep;
  for (auto _ : state) benchmark::DoNotOptimize(DetectLandmarks(face.mesh, opt, &rep));
  state.counters["vertices"] = face.mesh.num_vertices();
  state.counters["dlib_views"] = rep.dlib.views;
}
BENCHMARK(BM_DetectLandmarks)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);

struct Frames {
  StructuredLightFrames cam0;
  int projector_width = 0, projector_height = 0;
};

const Frames& GetFrames() {
  static const Frames fr = [] {
    SynthFaceOptions o;
    o.resolution = 50000;
    o.texture_size = 1024;
    const Mesh face = MakeFace(Identity{}, {}, o);
    const fs::path dir = fs::temp_directory_path() / "facerig_bench_kernels_sl";
    fs::remove_all(dir);
    fs::create_directories(dir);
    StructuredLightRigOptions ro;
    WriteStructuredLightCapture(face, dir.string(), ro);
    Frames x;
    x.cam0 = ReadStructuredLightFrames((dir / "cam0").string(), ro.phase_period_px, true);
    x.projector_width = ro.projector_width;
    x.projector_height = ro.projector_height;
    fs::remove_all(dir);
    return x;
  }();
  return fr;
}

void BM_DecodeGrayCode(benchmark::State& state) {
  const Frames& f = GetFrames();
  DecodedCodes codes;
  for (auto _ : state)
    codes = DecodeGrayCode(f.cam0.patterns, f.cam0.white, f.cam0.black, f.projector_width,
                           f.projector_height);
  state.counters["pixels"] = f.cam0.white.total();
  state.counters["decoded"] = codes.num_decoded;
  state.counters["patterns"] = f.cam0.patterns.size();
}
BENCHMARK(BM_DecodeGrayCode)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

void BM_DecodePhaseShift(benchmark::State& state) {
  const Frames& f = GetFrames();
  const DecodedCodes codes = DecodeGrayCode(f.cam0.patterns, f.cam0.white, f.cam0.black,
                                            f.projector_width, f.projector_height);
  cv::Mat uv;
  for (auto _ : state) uv = DecodePhaseShift(f.cam0, codes);
  state.counters["pixels"] = f.cam0.white.total();
  state.counters["steps"] = f.cam0.phase_col.size();
}
BENCHMARK(BM_DecodePhaseShift)->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();

}  // namespace
}  // namespace facerig

BENCHMARK_MAIN();
