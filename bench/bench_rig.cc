// Speed of the rig (issue 5): fitting a 100k-vertex face with 1000 features (target <= 10 s on
// 2 cores), and applying a rig to one frame of 100k vertices (target <= 1 ms single-threaded),
// compared with a plain copy of the same number of bytes (the memory-bandwidth floor).
//
// The surface is a 316 x 316 height field (99,856 vertices, 0.7 mm cells: a 220 mm square, the
// size of a face, with a spherical bulge and wrinkles), so that it needs no data files.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <vector>

#include "landmarks/sample_features.h"
#include "rig/fit_rig.h"
#include "rig/segment.h"

namespace facerig {
namespace {

Mesh BigSurface(int n = 315) {
  const double h = 0.7;  // mm: a 220 mm square, the size of a face
  Mesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double x = i * h - 110.0, y = j * h - 110.0;
      const double z = std::sqrt(std::max(0.0, 250.0 * 250.0 - x * x - y * y)) - 250.0 +
                       1.5 * std::sin(0.08 * x) * std::cos(0.06 * y);
      m.V.row(j * (n + 1) + i) << x, y, z;
    }
  }
  m.F.resize(2 * n * n, 3);
  int k = 0;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      m.F.row(k++) << a, b, d;
      m.F.row(k++) << a, d, c;
    }
  }
  return m;
}

struct Setup {
  Mesh mesh;
  Features features;
  Segmentation segmentation;
  Rig rig;
};

const Setup& GetSetup() {
  static const Setup s = [] {
    Setup x;
    x.mesh = BigSurface();
    SampleFeaturesOptions o;
    o.count = 1000;
    x.features = SampleFeatures(x.mesh, {}, {}, {}, o);
    x.segmentation = SegmentMesh(x.mesh, x.features);
    FitOptions fo;
    x.rig = FitRig(x.mesh, x.features, &x.segmentation, fo);
    return x;
  }();
  return s;
}

void BM_SampleFeatures1000(benchmark::State& state) {
  const Mesh mesh = BigSurface();
  SampleFeaturesOptions o;
  o.count = 1000;
  for (auto _ : state) benchmark::DoNotOptimize(SampleFeatures(mesh, {}, {}, {}, o));
  state.counters["vertices"] = mesh.num_vertices();
}
BENCHMARK(BM_SampleFeatures1000)->Unit(benchmark::kSecond)->Iterations(1);

void BM_SegmentMesh1000(benchmark::State& state) {
  const Setup& s = GetSetup();
  for (auto _ : state) benchmark::DoNotOptimize(SegmentMesh(s.mesh, s.features));
  state.counters["segments"] = s.segmentation.triangles.rows();
}
BENCHMARK(BM_SegmentMesh1000)->Unit(benchmark::kSecond)->Iterations(1);

// Segment + fit, the `fit` stage without a given segments.json.
void BM_FitRig1000(benchmark::State& state, const char* method) {
  const Setup& s = GetSetup();
  FitOptions o;
  o.method = method;
  o.bezier.num_threads = 2;
  for (auto _ : state) benchmark::DoNotOptimize(FitRig(s.mesh, s.features, nullptr, o));
  state.counters["vertices"] = s.mesh.num_vertices();
}
BENCHMARK_CAPTURE(BM_FitRig1000, bezier2, "bezier2")->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_FitRig1000, bezier3, "bezier3")->Unit(benchmark::kSecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_FitRig1000, default, kDefaultFitMethod)
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

// Bytes an application of eq. (6) must touch: weights (value + index), row pointers, the rest
// positions, the feature displacements and the output.
size_t ApplyBytes(const Rig& rig) {
  return rig.weights.nonZeros() * (sizeof(double) + sizeof(int)) +
         (rig.num_vertices() + 1) * sizeof(int) + 2 * rig.num_vertices() * 3 * sizeof(double) +
         rig.num_features() * 3 * sizeof(double);
}

void BM_ApplyRig(benchmark::State& state) {
  const Setup& s = GetSetup();
  std::vector<double> disp(3 * s.rig.num_features());
  for (size_t i = 0; i < disp.size(); ++i) disp[i] = std::sin(0.37 * i);
  std::vector<double> out(3 * s.rig.num_vertices());
  for (auto _ : state) {
    s.rig.ApplyInto(disp.data(), out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  const size_t bytes = ApplyBytes(s.rig);
  state.SetBytesProcessed(state.iterations() * bytes);
  // The same bytes copied, timed here so the ratio comes from one run on one machine.
  std::vector<char> src(bytes, 1), dst(bytes);
  const int reps = 200;
  const auto t0 = std::chrono::steady_clock::now();
  for (int r = 0; r < reps; ++r) {
    std::memcpy(dst.data(), src.data(), bytes);
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
  const double copy_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / reps;
  const auto t1 = std::chrono::steady_clock::now();
  for (int r = 0; r < reps; ++r) {
    s.rig.ApplyInto(disp.data(), out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  const double apply_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count() / reps;
  state.counters["vertices"] = s.rig.num_vertices();
  state.counters["nnz"] = s.rig.weights.nonZeros();
  state.counters["copy_us"] = copy_s * 1e6;
  state.counters["apply_over_copy"] = apply_s / copy_s;
}
BENCHMARK(BM_ApplyRig)->Unit(benchmark::kMicrosecond);

void BM_CopySameBytes(benchmark::State& state) {
  const Setup& s = GetSetup();
  const size_t bytes = ApplyBytes(s.rig);
  std::vector<char> src(bytes, 1), dst(bytes);
  for (auto _ : state) {
    std::memcpy(dst.data(), src.data(), bytes);
    benchmark::DoNotOptimize(dst.data());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(state.iterations() * bytes);
}
BENCHMARK(BM_CopySameBytes)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace facerig

BENCHMARK_MAIN();
