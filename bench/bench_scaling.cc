// Scaling of the rig: fit and apply time against the vertex count (synthetic faces of
// fixtures/synthface.h at resolutions 10k .. 1M, 300 features) and against the feature count
// (100 .. 5000 features on the 100k face). Fit = the `fit` stage without a given segmentation:
// SegmentMesh + FitRig with the paper's method (bezier2, one Ceres thread); apply = eq. (6) for
// one frame (Rig::ApplyInto, one thread; the packed product of `facerig reconstruct` as the
// counter packed_us). Features: geodesic FPS seeded with the 15 fiducials
// (its time is reported as the counter sample_s, not part of the fit).
//
// Arguments of every benchmark: (target vertex count, feature count). Large fits run once
// (Repetitions(1)); bench/run fits the growth exponents (log-log least squares).
#include <benchmark/benchmark.h>

#include <map>
#include <memory>

#include "bench/bench_common.h"
#include "fixtures/synthface.h"
#include "landmarks/sample_features.h"
#include "rig/fit_rig.h"

namespace facerig {
namespace {

const SynthFace& Face(int resolution) {
  static std::map<int, std::unique_ptr<SynthFace>> cache;
  auto& f = cache[resolution];
  if (!f) {
    // Keep one face at a time: the 1M face is about 100 MB with its rigs.
    cache.clear();
    SynthFaceOptions o;
    o.resolution = resolution;
    o.texture_size = 0;
    auto& g = cache[resolution];
    g = std::make_unique<SynthFace>(GenerateSynthFace(Identity{}, {}, o));
    return *g;
  }
  return *f;
}

struct Case {
  Features features;
  double sample_s = 0.0;
  Rig rig;
  bool fitted = false;
};

Case& GetCase(int resolution, int count) {
  static std::map<std::pair<int, int>, std::unique_ptr<Case>> cache;
  auto& c = cache[{resolution, count}];
  if (!c) {
    // Rigs of other resolutions are not needed any more.
    for (auto it = cache.begin(); it != cache.end();)
      it = it->first.first != resolution ? cache.erase(it) : std::next(it);
    auto& d = cache[{resolution, count}];
    d = std::make_unique<Case>();
    const SynthFace& f = Face(resolution);
    std::vector<int> seeds;
    std::vector<std::string> names;
    for (const auto& l : f.landmarks) {
      seeds.push_back(l.vertex);
      names.push_back(l.name);
    }
    SampleFeaturesOptions o;
    o.count = count;
    const double t0 = bench::Now();
    d->features = SampleFeatures(f.mesh, seeds, names, {}, o);
    d->sample_s = bench::Now() - t0;
    return *d;
  }
  return *c;
}

void Fit(Case& c, int resolution) {
  FitOptions o;
  o.method = "bezier2";
  c.rig = FitRig(Face(resolution).mesh, c.features, nullptr, o);
  c.fitted = true;
}

void Counters(benchmark::State& state, const Case& c, int resolution) {
  state.counters["vertices"] = Face(resolution).mesh.num_vertices();
  state.counters["features"] = c.features.size();
  state.counters["sample_s"] = c.sample_s;
  if (c.fitted) state.counters["nnz"] = c.rig.weights.nonZeros();
}

void BM_ScaleFit(benchmark::State& state) {
  const int resolution = static_cast<int>(state.range(0));
  Case& c = GetCase(resolution, static_cast<int>(state.range(1)));
  for (auto _ : state) Fit(c, resolution);
  Counters(state, c, resolution);
}

void BM_ScaleApply(benchmark::State& state) {
  const int resolution = static_cast<int>(state.range(0));
  Case& c = GetCase(resolution, static_cast<int>(state.range(1)));
  if (!c.fitted) Fit(c, resolution);
  std::vector<double> disp(3 * c.rig.num_features()), out(3 * c.rig.num_vertices());
  for (size_t i = 0; i < disp.size(); ++i) disp[i] = std::sin(0.37 * i);
  for (auto _ : state) {
    c.rig.ApplyInto(disp.data(), out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  // The packed product of `facerig reconstruct`: thread CPU time per frame, median of 15 rounds
  // of back-to-back calls (about 10 ms each).
  const PackedWeights packed = PackWeights(c.rig.weights);
  const int reps = std::max(1, static_cast<int>(2e6 / c.rig.num_vertices()));
  std::vector<double> t;
  for (int r = 0; r < 15; ++r)
    t.push_back(bench::TimePerCall(
        [&] {
          ApplyPackedWeights(packed, c.rig.rest.V.data(), disp.data(), out.data());
          benchmark::DoNotOptimize(out.data());
          benchmark::ClobberMemory();
        },
        reps));
  state.counters["packed_us"] = bench::Median(t) * 1e6;
  Counters(state, c, resolution);
}

}  // namespace
}  // namespace facerig

int main(int argc, char** argv) {
  using namespace facerig;
  struct Point {
    int vertices, features, fit_repetitions;
  };
  // Vertex sweep at 300 features and feature sweep at 100k vertices, ordered so that each face
  // is generated once; fit and apply of one case run next to each other (one rig each).
  const std::vector<Point> points = {
      {10000, 300, 3},   {30000, 300, 3},  {100000, 100, 3},  {100000, 300, 3},
      {100000, 1000, 1}, {100000, 3000, 1}, {100000, 5000, 1}, {300000, 300, 1},
      {1000000, 300, 1},
  };
  for (const Point& p : points) {
    benchmark::RegisterBenchmark("BM_ScaleFit", BM_ScaleFit)
        ->Args({p.vertices, p.features})
        ->Iterations(1)
        ->Repetitions(p.fit_repetitions)
        ->Unit(benchmark::kSecond);
    benchmark::RegisterBenchmark("BM_ScaleApply", BM_ScaleApply)
        ->Args({p.vertices, p.features})
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
