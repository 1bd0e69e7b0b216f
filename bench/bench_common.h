// Helpers shared by the benchmarks: medians, a wall clock, the streaming reference kernels of
// the roofline (copy and triad) and a face-sized test surface that needs no data files.
#pragma once

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <vector>

#include "core/mesh.h"

namespace facerig::bench {

inline double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

inline double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// CPU time of this thread (s): unlike wall time it does not count the time the thread waits
/// while other processes run on the shared cores (caches are still shared).
inline double ThreadCpuNow() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

/// Thread CPU seconds per call of f(), averaged over `reps` back-to-back calls.
template <class F>
double TimePerCall(F&& f, int reps) {
  const double t0 = ThreadCpuNow();
  for (int r = 0; r < reps; ++r) f();
  return (ThreadCpuNow() - t0) / reps;
}

/// Evicts the caches by writing `buffer` (make it several times the last-level cache).
inline void FlushCaches(std::vector<char>& buffer) {
  static char fill = 0;
  std::memset(buffer.data(), ++fill, buffer.size());
  asm volatile("" : : "r"(buffer.data()) : "memory");
}

/// The reference stream kernels. Copy: dst = src (n bytes read, n written). Triad (STREAM):
/// a = b + s c (2n doubles read, n written).
inline void CopyKernel(const char* src, char* dst, size_t bytes) { std::memcpy(dst, src, bytes); }
inline void TriadKernel(const double* b, const double* c, double* a, size_t n, double s) {
  for (size_t i = 0; i < n; ++i) a[i] = b[i] + s * c[i];
}

/// (n+1)^2-vertex height field, 0.7 mm cells (n = 315: 99,856 vertices, a 220 mm square, the
/// size of a face) with a spherical bulge and wrinkles.
inline Mesh BigSurface(int n = 315) {
  const double h = 0.7;
  const double half = 0.5 * n * h;
  Mesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const double x = i * h - half, y = j * h - half;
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

}  // namespace facerig::bench
