// Benchmark of the clean stage (capture/clean_mesh.h) on a synthetic 200k-vertex scan with the
// defects clean handles (holes, fins, islands, border spikes, duplicate faces, noise).
// Target: <= 5 s on the 2-core build machine.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "capture/clean_mesh.h"
#include "capture/mesh_edit.h"

namespace facerig {
namespace {

// n x n height field with spacing `step` (mm), coloured, CCW from +z.
Mesh Scan(int n, double step) {
  Mesh m;
  m.V.resize(n * n, 3);
  m.C.resize(n * n, 3);
  const double x0 = -0.5 * (n - 1) * step;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.03);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const double x = x0 + i * step, y = x0 + j * step;
      const double z =
          60 * std::exp(-(x * x + y * y) / 8000.0) + 2 * std::sin(x / 9) * std::cos(y / 11);
      m.V.row(j * n + i) << x, y, z + noise(rng);
      m.C.row(j * n + i) << static_cast<std::uint8_t>(128 + 100 * std::sin(x / 25)),
          static_cast<std::uint8_t>(128 + 100 * std::cos(y / 30)), 128;
    }
  }
  m.F.resize(2 * (n - 1) * (n - 1), 3);
  int f = 0;
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const int a = j * n + i;
      m.F.row(f++) << a, a + 1, a + n + 1;
      m.F.row(f++) << a, a + n + 1, a + n;
    }
  }
  // 30 holes of 1 to 5 mm radius (a few above the 12 mm diameter limit are not in this set).
  std::uniform_real_distribution<double> pos(x0 + 20, -x0 - 20), radius(1.0, 5.0);
  std::vector<bool> remove(m.num_faces(), false);
  for (int h = 0; h < 30; ++h) {
    const double cx = pos(rng), cy = pos(rng), r = radius(rng);
    for (int g = 0; g < m.num_faces(); ++g) {
      const Eigen::Vector3d c =
          (m.V.row(m.F(g, 0)) + m.V.row(m.F(g, 1)) + m.V.row(m.F(g, 2))).transpose() / 3.0;
      if (std::hypot(c.x() - cx, c.y() - cy) < r) remove[g] = true;
    }
  }
  RemoveFaces(m, remove);
  // Fins, spikes, floating islands and duplicated faces.
  auto add_vertex = [&m](const Eigen::Vector3d& p) {
    const int v = m.num_vertices();
    m.V.conservativeResize(v + 1, 3);
    m.V.row(v) = p;
    m.C.conservativeResize(v + 1, 3);
    m.C.row(v) << 0, 0, 0;
    return v;
  };
  auto add_face = [&m](int a, int b, int c) {
    const int k = m.num_faces();
    m.F.conservativeResize(k + 1, 3);
    m.F.row(k) << a, b, c;
  };
  const int nf = m.num_faces();
  std::uniform_int_distribution<int> face(0, nf - 1);
  for (int k = 0; k < 50; ++k) {
    const int g = face(rng);
    const int p = add_vertex(m.V.row(m.F(g, 0)).transpose() + Eigen::Vector3d(0, 0, 3));
    add_face(m.F(g, 0), m.F(g, 1), p);
  }
  for (int k = 0; k < 500; ++k) {
    const int g = face(rng);
    add_face(m.F(g, 1), m.F(g, 2), m.F(g, 0));
  }
  for (int k = 0; k < 20; ++k) {
    const int i = 10 + 20 * k;
    m.V.row(i) += Eigen::RowVector3d(0, -6, 2);  // bottom border row
  }
  for (int k = 0; k < 20; ++k) {
    const Eigen::Vector3d c(pos(rng), pos(rng), 90);
    const int a = add_vertex(c), b = add_vertex(c + Eigen::Vector3d(1, 0, 0)),
              d = add_vertex(c + Eigen::Vector3d(0, 1, 0));
    add_face(a, b, d);
  }
  return m;
}

const Mesh& TheScan() {
  static const Mesh scan = Scan(448, 0.5);  // 200704 vertices
  return scan;
}

void BM_Clean200k(benchmark::State& state) {
  const Mesh& scan = TheScan();
  CleanOptions options;
  options.denoise_iterations = static_cast<int>(state.range(0));
  options.target_vertices = static_cast<int>(state.range(1));
  CleanReport report;
  for (auto _ : state) {
    state.PauseTiming();
    Mesh mesh = scan;
    state.ResumeTiming();
    report = CleanMesh(mesh, options);
    benchmark::DoNotOptimize(mesh.V.data());
  }
  state.counters["vertices_in"] = report.vertices_before;
  state.counters["vertices_out"] = report.vertices_after;
  state.counters["holes_filled"] = report.holes_filled;
  state.counters["islands"] = report.islands_removed;
  state.counters["spikes"] = report.border_spikes_trimmed;
  for (const auto& [step, seconds] : report.step_seconds) state.counters[step + "_s"] = seconds;
}
// Args: denoise iterations, target vertices (0 = no decimation).
BENCHMARK(BM_Clean200k)
    ->Args({0, 0})
    ->Args({2, 0})
    ->Args({0, 50000})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2)
    ->MeasureProcessCPUTime();

}  // namespace
}  // namespace facerig

BENCHMARK_MAIN();
