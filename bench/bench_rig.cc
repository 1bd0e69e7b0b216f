// Speed of the rig (issues 5 and 8): feature sampling, segmentation and fitting of a 100k-vertex
// surface with 1000 features, and eq. (6) for one frame of that rig (one thread), measured
// against the memory-bandwidth roof in the same binary: a copy and a STREAM triad that move the
// same number of bytes (read + written) as the product, and the obvious Eigen implementation.
//
// The surface is a 316 x 316 height field (99,856 vertices, 0.7 mm cells: a 220 mm square, the
// size of a face, with a spherical bulge and wrinkles), so that it needs no data files.
#include <benchmark/benchmark.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "bench/bench_common.h"
#include "landmarks/sample_features.h"
#include "rig/fit_rig.h"
#include "rig/segment.h"

namespace facerig {
namespace {

using bench::BigSurface;

struct Setup {
  Mesh mesh;
  Features features;
  Segmentation segmentation;
  Rig rig;
  std::vector<double> disp;  // #F*3 feature displacements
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
    fo.method = "bezier2";  // the per-frame rows below measure the paper's rig
    x.rig = FitRig(x.mesh, x.features, &x.segmentation, fo);
    x.disp.resize(3 * x.rig.num_features());
    for (size_t i = 0; i < x.disp.size(); ++i) x.disp[i] = std::sin(0.37 * i);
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
BENCHMARK(BM_SampleFeatures1000)->Unit(benchmark::kSecond)->Iterations(1)->Repetitions(3);

void BM_SegmentMesh1000(benchmark::State& state) {
  const Setup& s = GetSetup();
  for (auto _ : state) benchmark::DoNotOptimize(SegmentMesh(s.mesh, s.features));
  state.counters["segments"] = s.segmentation.triangles.rows();
}
BENCHMARK(BM_SegmentMesh1000)->Unit(benchmark::kSecond)->Iterations(1)->Repetitions(3);

// Segment + fit, the `fit` stage without a given segments.json (2 Ceres threads).
void BM_FitRig1000(benchmark::State& state, const char* method) {
  const Setup& s = GetSetup();
  FitOptions o;
  o.method = method;
  o.bezier.num_threads = 2;
  o.sparse.num_threads = 2;
  for (auto _ : state) benchmark::DoNotOptimize(FitRig(s.mesh, s.features, nullptr, o));
  state.counters["vertices"] = s.mesh.num_vertices();
}
BENCHMARK_CAPTURE(BM_FitRig1000, bezier2, "bezier2")
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->MeasureProcessCPUTime();
// The default: the dense biharmonic solve (1000 right-hand sides) and the per-vertex fits on
// 2 threads; wall time is what the 10 s target is about.
BENCHMARK_CAPTURE(BM_FitRig1000, sparse_biharmonic, "sparse-biharmonic")
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->MeasureProcessCPUTime()
    ->UseRealTime();
BENCHMARK_CAPTURE(BM_FitRig1000, bezier3, "bezier3")
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->Repetitions(3)
    ->MeasureProcessCPUTime();

// ---- eq. (6), one frame ----

// Bytes the CSR product moves: weights (f64 value + i32 index), row pointers, rest positions
// and feature displacements read, positions written.
size_t CsrBytes(const Rig& rig) {
  return rig.weights.nonZeros() * (sizeof(double) + sizeof(int)) +
         (rig.num_vertices() + 1) * sizeof(int) + 2 * rig.num_vertices() * 3 * sizeof(double) +
         rig.num_features() * 3 * sizeof(double);
}

// Bytes the packed product moves: its layout, rest read, positions written, displacements read
// and padded to 4 (written and read).
size_t PackedBytes(const Rig& rig, const PackedWeights& p) {
  return p.Bytes() + 2 * rig.num_vertices() * 3 * sizeof(double) +
         rig.num_features() * (3 + 2 * 4) * sizeof(double);
}

const PackedWeights& GetPacked() {
  static const PackedWeights p = PackWeights(GetSetup().rig.weights);
  return p;
}

// The obvious Eigen implementation: out = rest; out += W * D (row-major dense, as the rig
// stores positions), and the same with column-major dense matrices.
struct EigenInputs {
  Eigen::Map<const RowMatrixX3d> disp;
  Eigen::MatrixX3d disp_col, rest_col, out_col;
  RowMatrixX3d out;
};
EigenInputs& GetEigen() {
  static EigenInputs e = [] {
    const Setup& s = GetSetup();
    Eigen::Map<const RowMatrixX3d> d(s.disp.data(), s.rig.num_features(), 3);
    EigenInputs x{d, d, s.rig.rest.V, Eigen::MatrixX3d(s.rig.num_vertices(), 3),
                  RowMatrixX3d(s.rig.num_vertices(), 3)};
    return x;
  }();
  return e;
}

// The kernels compared, each a callable doing one frame (outputs kept live).
struct Kernels {
  std::vector<double> out = std::vector<double>(3 * GetSetup().rig.num_vertices());
  std::vector<char> copy_src, copy_dst;
  std::vector<double> ta, tb, tc;
  void Csr() {
    const Setup& s = GetSetup();
    s.rig.ApplyInto(s.disp.data(), out.data());
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  void Packed(bool simd = true) {
    const Setup& s = GetSetup();
    ApplyPackedWeights(GetPacked(), s.rig.rest.V.data(), s.disp.data(), out.data(), simd);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  void EigenRow() {
    const Setup& s = GetSetup();
    EigenInputs& e = GetEigen();
    e.out = s.rig.rest.V;
    e.out.noalias() += s.rig.weights * e.disp;
    benchmark::DoNotOptimize(e.out.data());
    benchmark::ClobberMemory();
  }
  void EigenCol() {
    const Setup& s = GetSetup();
    EigenInputs& e = GetEigen();
    e.out_col = e.rest_col;
    e.out_col.noalias() += s.rig.weights * e.disp_col;
    benchmark::DoNotOptimize(e.out_col.data());
    benchmark::ClobberMemory();
  }
  // Copy / triad moving `bytes` in all (read + written).
  void Copy(size_t bytes) {
    copy_src.resize(bytes / 2, 1);
    copy_dst.resize(bytes / 2);
    bench::CopyKernel(copy_src.data(), copy_dst.data(), bytes / 2);
    benchmark::DoNotOptimize(copy_dst.data());
    benchmark::ClobberMemory();
  }
  void Triad(size_t bytes) {
    const size_t n = bytes / (3 * sizeof(double));
    ta.resize(n);
    tb.resize(n, 1.0);
    tc.resize(n, 2.0);
    bench::TriadKernel(tb.data(), tc.data(), ta.data(), n, 0.5);
    benchmark::DoNotOptimize(ta.data());
    benchmark::ClobberMemory();
  }
};

void SetApplyCounters(benchmark::State& state, size_t bytes) {
  state.SetBytesProcessed(state.iterations() * bytes);
  state.counters["vertices"] = GetSetup().rig.num_vertices();
  state.counters["nnz"] = GetSetup().rig.weights.nonZeros();
}

void BM_ApplyCsr(benchmark::State& state) {
  Kernels k;
  for (auto _ : state) k.Csr();
  SetApplyCounters(state, CsrBytes(GetSetup().rig));
}
BENCHMARK(BM_ApplyCsr)->Unit(benchmark::kMicrosecond);

void BM_ApplyPacked(benchmark::State& state) {
  Kernels k;
  for (auto _ : state) k.Packed(state.range(0) != 0);
  SetApplyCounters(state, PackedBytes(GetSetup().rig, GetPacked()));
  state.SetLabel(state.range(0) ? PackedWeightsKernel() : "scalar");
}
BENCHMARK(BM_ApplyPacked)->Arg(1)->Arg(0)->Unit(benchmark::kMicrosecond);

void BM_ApplyEigenRowMajor(benchmark::State& state) {
  Kernels k;
  for (auto _ : state) k.EigenRow();
  SetApplyCounters(state, CsrBytes(GetSetup().rig));
}
BENCHMARK(BM_ApplyEigenRowMajor)->Unit(benchmark::kMicrosecond);

void BM_ApplyEigenColMajor(benchmark::State& state) {
  Kernels k;
  for (auto _ : state) k.EigenCol();
  SetApplyCounters(state, CsrBytes(GetSetup().rig));
}
BENCHMARK(BM_ApplyEigenColMajor)->Unit(benchmark::kMicrosecond);

void BM_CopySameBytes(benchmark::State& state) {
  const size_t bytes = CsrBytes(GetSetup().rig);
  Kernels k;
  for (auto _ : state) k.Copy(bytes);
  state.SetBytesProcessed(state.iterations() * bytes);
}
BENCHMARK(BM_CopySameBytes)->Unit(benchmark::kMicrosecond);

void BM_TriadSameBytes(benchmark::State& state) {
  const size_t bytes = CsrBytes(GetSetup().rig);
  Kernels k;
  for (auto _ : state) k.Triad(bytes);
  state.SetBytesProcessed(state.iterations() * bytes);
}
BENCHMARK(BM_TriadSameBytes)->Unit(benchmark::kMicrosecond);

// The roofline: every kernel timed in interleaved rounds (each round runs them back to back, so
// load from other processes hits them alike), thread CPU time, medians over the rounds and
// medians of the per-round ratios. Hot: 20 back-to-back calls per kernel and round (the data
// stays in the caches as it would frame after frame). Cold: the caches are evicted (a 256 MB
// write) before each single timed call, so the bytes come from DRAM.
void BM_Roofline(benchmark::State& state) {
  const Setup& s = GetSetup();
  const PackedWeights& packed = GetPacked();
  const size_t csr_bytes = CsrBytes(s.rig), packed_bytes = PackedBytes(s.rig, packed);
  Kernels k;
  std::vector<char> flush(256u << 20);
  struct Kernel {
    const char* name;
    std::function<void()> run;
    std::vector<double> hot, cold;
  };
  // Each product is timed right before the copy and triad of its own bytes, so that load from
  // other processes, which changes over seconds, hits a ratio's two sides alike.
  std::vector<Kernel> ks = {
      {"packed", [&] { k.Packed(); }, {}, {}},
      {"copy_packed", [&] { k.Copy(packed_bytes); }, {}, {}},
      {"triad_packed", [&] { k.Triad(packed_bytes); }, {}, {}},
      {"csr", [&] { k.Csr(); }, {}, {}},
      {"copy_csr", [&] { k.Copy(csr_bytes); }, {}, {}},
      {"triad_csr", [&] { k.Triad(csr_bytes); }, {}, {}},
      {"packed_scalar", [&] { k.Packed(false); }, {}, {}},
      {"eigen", [&] { k.EigenRow(); }, {}, {}},
      {"eigen_col", [&] { k.EigenCol(); }, {}, {}},
  };
  for (Kernel& x : ks) x.run();  // allocate and touch
  const int rounds = static_cast<int>(state.range(0));
  for (auto _ : state) {
    for (int r = 0; r < rounds; ++r) {
      for (Kernel& x : ks) x.hot.push_back(bench::TimePerCall(x.run, 20));
      for (Kernel& x : ks) {
        bench::FlushCaches(flush);
        x.cold.push_back(bench::TimePerCall(x.run, 1));
      }
    }
  }
  auto at = [&](const char* name) -> const Kernel& {
    for (const Kernel& x : ks)
      if (std::string(x.name) == name) return x;
    return ks.front();
  };
  auto best = [&](const std::vector<double> Kernel::*m, const char* a, const char* b) {
    const auto& x = at(a).*m;
    const auto& y = at(b).*m;
    return *std::min_element(x.begin(), x.end()) / *std::min_element(y.begin(), y.end());
  };
  auto ratio = [&](const std::vector<double> Kernel::*m, const char* a, const char* b) {
    std::vector<double> r;
    const auto& x = at(a).*m;
    const auto& y = at(b).*m;
    for (size_t i = 0; i < x.size(); ++i) r.push_back(x[i] / y[i]);
    return bench::Median(r);
  };
  for (const Kernel& x : ks) {
    state.counters[std::string(x.name) + "_us"] = bench::Median(x.hot) * 1e6;
    state.counters[std::string(x.name) + "_cold_us"] = bench::Median(x.cold) * 1e6;
  }
  const auto hot = &Kernel::hot;
  const auto cold = &Kernel::cold;
  state.counters["csr_over_copy"] = ratio(hot, "csr", "copy_csr");
  state.counters["csr_over_triad"] = ratio(hot, "csr", "triad_csr");
  state.counters["packed_over_copy"] = ratio(hot, "packed", "copy_packed");
  state.counters["packed_over_triad"] = ratio(hot, "packed", "triad_packed");
  state.counters["csr_over_copy_cold"] = ratio(cold, "csr", "copy_csr");
  state.counters["csr_over_triad_cold"] = ratio(cold, "csr", "triad_csr");
  state.counters["packed_over_copy_cold"] = ratio(cold, "packed", "copy_packed");
  state.counters["packed_over_triad_cold"] = ratio(cold, "packed", "triad_packed");
  // Best (minimum) times, STREAM's convention: the least disturbed round of each kernel.
  state.counters["packed_over_copy_best"] = best(hot, "packed", "copy_packed");
  state.counters["packed_over_copy_cold_best"] = best(cold, "packed", "copy_packed");
  state.counters["csr_over_copy_best"] = best(hot, "csr", "copy_csr");
  state.counters["csr_over_copy_cold_best"] = best(cold, "csr", "copy_csr");
  state.counters["csr_over_packed"] = ratio(hot, "csr", "packed");
  state.counters["eigen_over_csr"] = ratio(hot, "eigen", "csr");
  state.counters["eigen_over_packed"] = ratio(hot, "eigen", "packed");
  state.counters["eigen_col_over_packed"] = ratio(hot, "eigen_col", "packed");
  state.counters["eigen_over_packed_cold"] = ratio(cold, "eigen", "packed");
  state.counters["csr_bytes"] = csr_bytes;
  state.counters["packed_bytes"] = packed_bytes;
  state.counters["rounds"] = rounds;
  // Agreement: the packed (both loops) and Eigen products against Rig::ApplyInto.
  std::vector<double> ref(3 * s.rig.num_vertices());
  s.rig.ApplyInto(s.disp.data(), ref.data());
  auto maxdiff = [&](const double* x) {
    double d = 0.0;
    for (size_t i = 0; i < ref.size(); ++i) d = std::max(d, std::abs(ref[i] - x[i]));
    return d;
  };
  k.Packed(true);
  state.counters["packed_max_diff_mm"] = maxdiff(k.out.data());
  k.Packed(false);
  state.counters["packed_scalar_max_diff_mm"] = maxdiff(k.out.data());
  k.EigenRow();
  state.counters["eigen_max_diff_mm"] = maxdiff(GetEigen().out.data());
  state.counters["vertices"] = s.rig.num_vertices();
  state.counters["nnz"] = s.rig.weights.nonZeros();
  state.SetLabel(std::string("packed kernel ") + PackedWeightsKernel());
}
BENCHMARK(BM_Roofline)->Arg(41)->Unit(benchmark::kSecond)->Iterations(1)->Repetitions(5);

}  // namespace
}  // namespace facerig

BENCHMARK_MAIN();
