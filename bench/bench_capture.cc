// Benchmarks of the capture stage on the synthetic face at the fixtures' default
// 1280x960 cameras ~500 mm away. Timing covers reading the capture folder to the mesh; the
// accuracy against ground truth is reported as counters (median_mm, p95_mm, coverage).
// Targets: stereo <= 5 s, structured light <= 5 s on the 2-core build machine.
// Multi-view (COLMAP on CPU, minutes) runs only when selected:
//   bench_capture --benchmark_filter=Multiview
#include <benchmark/benchmark.h>

#include <filesystem>

#include "capture/multiview_capture.h"
#include "capture/stereo_capture.h"
#include "capture/structured_light_capture.h"
#include "capture/surface_distance.h"
#include "fixtures/capture_rigs.h"
#include "fixtures/synthface.h"

namespace facerig {
namespace {

namespace fs = std::filesystem;

const Mesh& Face() {
  static const Mesh face = MakeFace(Identity{});
  return face;
}

std::string Dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("facerig_bench_capture_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

void Report(benchmark::State& state, const Mesh& scan, const std::vector<bool>& region) {
  const SurfaceDistanceReport r = MeasureSurfaceDistance(scan, Face(), region);
  state.counters["median_mm"] = r.median_mm;
  state.counters["p95_mm"] = r.p95_mm;
  state.counters["coverage"] = r.coverage;
  state.counters["vertices"] = scan.num_vertices();
}

void BM_StereoCapture(benchmark::State& state) {
  const std::string dir = Dir("stereo");
  const StereoRig rig = WriteStereoCapture(Face(), dir);
  Mesh scan;
  for (auto _ : state) scan = CaptureStereo(dir);
  Report(state, scan, FacesVisibleFrom(Face(), {rig.left, rig.right}, 2));
}
BENCHMARK(BM_StereoCapture)->Unit(benchmark::kMillisecond)->Iterations(3)->MeasureProcessCPUTime();

void BM_StructuredLightCapture(benchmark::State& state) {
  const std::string dir = Dir("structured_light");
  const StructuredLightRig rig = WriteStructuredLightCapture(Face(), dir);
  Mesh scan;
  for (auto _ : state) scan = CaptureStructuredLight(dir);
  Report(state, scan, FacesVisibleFrom(Face(), {rig.cam0, rig.projector}, 2));
}
BENCHMARK(BM_StructuredLightCapture)
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3)
    ->MeasureProcessCPUTime();

// The full default ring (10 cameras, 1280x960) through COLMAP; arg 0: given poses
// (point_triangulator), 1: mapper + similarity alignment.
void BM_MultiviewCapture(benchmark::State& state) {
  const std::string dir = Dir("multiview");
  const auto cams = WriteMultiviewCapture(Face(), dir);
  MultiviewCaptureOptions o;
  o.use_given_poses = state.range(0) == 0;
  MultiviewResult r;
  for (auto _ : state) r = ReconstructMultiview(dir, o);
  std::vector<PinholeCamera> pc;
  for (const auto& c : cams) pc.push_back(c.camera);
  Report(state, r.mesh, FacesVisibleFrom(Face(), pc, 2));
  state.counters["centre_rms_mm"] = r.centre_rms_mm;
  state.counters["centre_max_mm"] = r.centre_max_mm;
  state.counters["sparse_points"] = r.num_sparse_points;
  state.counters["pairs"] = r.num_pairs;
}
BENCHMARK(BM_MultiviewCapture)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace facerig

int main(int argc, char** argv) {
  // Multi-view takes minutes: only when asked for by a filter (checked before Initialize
  // consumes the flag).
  bool filtered = false;
  for (int i = 1; i < argc; ++i)
    if (std::string(argv[i]).rfind("--benchmark_filter", 0) == 0) filtered = true;
  benchmark::Initialize(&argc, argv);
  if (!filtered) {
    benchmark::RunSpecifiedBenchmarks(std::string("StereoCapture|StructuredLight"));
  } else {
    benchmark::RunSpecifiedBenchmarks();
  }
  return 0;
}
