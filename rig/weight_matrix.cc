#include "rig/weight_matrix.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>

#include "core/errors.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define FACERIG_PACKED_X86 1
#endif

namespace facerig {

WeightMatrix WeightsFromTriplets(int rows, int cols, const std::vector<WeightTriplet>& triplets) {
  WeightMatrix w(rows, cols);
  w.setFromTriplets(triplets.begin(), triplets.end());
  w.prune(0.0, 0.0);
  w.makeCompressed();
  return w;
}

WeightMatrix PruneAndNormalize(const WeightMatrix& weights, double threshold) {
  std::vector<WeightTriplet> out;
  out.reserve(weights.nonZeros());
  for (int r = 0; r < weights.outerSize(); ++r) {
    double big = 0.0;
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it)
      big = std::max(big, std::abs(it.value()));
    double sum = 0.0;
    const size_t first = out.size();
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it) {
      if (std::abs(it.value()) >= threshold * big && it.value() != 0.0) {
        out.emplace_back(r, static_cast<int>(it.col()), it.value());
        sum += it.value();
      }
    }
    if (out.size() > first && std::abs(sum) > 1e-12) {
      for (size_t i = first; i < out.size(); ++i)
        out[i] = WeightTriplet(out[i].row(), out[i].col(), out[i].value() / sum);
    }
  }
  return WeightsFromTriplets(static_cast<int>(weights.rows()), static_cast<int>(weights.cols()),
                             out);
}

WeightMatrix PinFeatures(const WeightMatrix& weights, const std::vector<int>& feature_vertices) {
  std::vector<int> feature_of(weights.rows(), -1);
  for (size_t f = 0; f < feature_vertices.size(); ++f) feature_of[feature_vertices[f]] = f;
  std::vector<WeightTriplet> out;
  out.reserve(weights.nonZeros());
  for (int r = 0; r < weights.outerSize(); ++r) {
    if (feature_of[r] >= 0) {
      out.emplace_back(r, feature_of[r], 1.0);
      continue;
    }
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it)
      out.emplace_back(r, static_cast<int>(it.col()), it.value());
  }
  return WeightsFromTriplets(static_cast<int>(weights.rows()), static_cast<int>(weights.cols()),
                             out);
}

InfluenceStats ComputeInfluenceStats(const WeightMatrix& weights) {
  InfluenceStats s;
  long long total = 0;
  int rows = 0;
  for (int r = 0; r < weights.outerSize(); ++r) {
    int n = 0;
    double sum = 0.0;
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it) {
      ++n;
      sum += it.value();
      s.min_weight = std::min(s.min_weight, it.value());
    }
    if (n == 0) {
      ++s.empty_rows;
      continue;
    }
    ++rows;
    total += n;
    s.max = std::max(s.max, n);
    s.max_row_sum_error = std::max(s.max_row_sum_error, std::abs(sum - 1.0));
  }
  s.mean = rows ? static_cast<double>(total) / rows : 0.0;
  return s;
}

// ---- PackedWeights (eq. 6 fast path) ----

size_t PackedWeights::Bytes() const {
  return weight.size() * sizeof(double) + offset.size() * sizeof(int) +
         overflow_rows.size() * sizeof(int) + overflow_offset.size() * sizeof(int) +
         overflow_feature.size() * sizeof(int) + overflow_weight.size() * sizeof(double);
}

PackedWeights PackWeights(const WeightMatrix& weights) {
  if (weights.cols() > PackedWeights::kMaxCols) {
    throw InvalidInput("rig has " + std::to_string(weights.cols()) + " features, more than the " +
                       std::to_string(PackedWeights::kMaxCols) +
                       " the packed eq. (6) layout addresses; use fewer features");
  }
  PackedWeights p;
  p.rows = static_cast<int>(weights.rows());
  p.cols = static_cast<int>(weights.cols());
  int widest = 1;
  for (int r = 0; r < p.rows; ++r)
    widest = std::max<int>(widest, weights.outerIndexPtr()[r + 1] - weights.outerIndexPtr()[r]);
  const int S = p.slots = std::min(widest, PackedWeights::kMaxSlots);
  constexpr int B = PackedWeights::kFeatureBytes;
  p.weight.assign(static_cast<size_t>(p.rows) * S, 0.0);
  p.offset.assign(static_cast<size_t>(p.rows) * S, 0);
  p.overflow_offset.push_back(0);
  for (int r = 0; r < p.rows; ++r) {
    int s = 0;
    int last = 0;
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it, ++s) {
      last = static_cast<int>(it.col());
      if (s < S) {
        p.weight[static_cast<size_t>(r) * S + s] = it.value();
        p.offset[static_cast<size_t>(r) * S + s] = B * last;
      } else {
        if (s == S) p.overflow_rows.push_back(r);
        p.overflow_feature.push_back(last);
        p.overflow_weight.push_back(it.value());
      }
    }
    for (int k = s; k < S; ++k) p.offset[static_cast<size_t>(r) * S + k] = B * last;
    if (s > S) p.overflow_offset.push_back(static_cast<int>(p.overflow_feature.size()));
  }
  return p;
}

namespace {

// Vertices [first, last). `stride` 3: disp as given; 4: the padded table (x, y, z, 0).
template <int S>
void ApplyPackedScalar(const PackedWeights& p, int first, int last, const double* rest,
                       const double* disp, int stride, double* out) {
  constexpr int kShift = 5;  // log2(kFeatureBytes)
  static_assert(PackedWeights::kFeatureBytes == 1 << kShift, "offsets are 32 * feature");
  const double* w = p.weight.data() + static_cast<size_t>(first) * S;
  const int* o = p.offset.data() + static_cast<size_t>(first) * S;
  for (int v = first; v < last; ++v, w += S, o += S) {
    double x = rest[3 * v], y = rest[3 * v + 1], z = rest[3 * v + 2];
    for (int s = 0; s < S; ++s) {
      const double* d = disp + stride * (o[s] >> kShift);
      x += w[s] * d[0];
      y += w[s] * d[1];
      z += w[s] * d[2];
    }
    out[3 * v] = x;
    out[3 * v + 1] = y;
    out[3 * v + 2] = z;
  }
}

void ApplyPackedScalarAny(const PackedWeights& p, int first, int last, const double* rest,
                          const double* disp, int stride, double* out) {
  switch (p.slots) {
    case 1: return ApplyPackedScalar<1>(p, first, last, rest, disp, stride, out);
    case 2: return ApplyPackedScalar<2>(p, first, last, rest, disp, stride, out);
    case 3: return ApplyPackedScalar<3>(p, first, last, rest, disp, stride, out);
    case 4: return ApplyPackedScalar<4>(p, first, last, rest, disp, stride, out);
    case 5: return ApplyPackedScalar<5>(p, first, last, rest, disp, stride, out);
    default: return ApplyPackedScalar<6>(p, first, last, rest, disp, stride, out);
  }
}

#ifdef FACERIG_PACKED_X86
// The AVX2/FMA loop. disp4: the padded table (x, y, z, 0), 64-byte aligned, so that one aligned
// 4-wide load fetches a feature. Each vertex: acc = (rest x, y, z, one more value), one FMA per
// slot with the weight broadcast (the fourth lane adds w * 0 and is never stored).
//
// Vertices go in pairs, stored as exactly their 6 doubles (one 4-wide and one 2-wide store).
// A 4-wide store per vertex would write the next vertex's x, which the next iteration's 4-wide
// rest load then reads at the same address bits when `out` and `rest` lie at the same offset in
// their pages (two large allocations usually do): the load waits for the partially overlapping
// store (~15% slower in a test harness). The rest loads of the pair read 4 doubles at 3v and
// 3v + 3, one past the pair, so the pair loop stops while a vertex follows and the last one or
// two vertices go through the scalar loop.
//
// AVX-512 (AMD Zen 5) did not pay in a test harness of the bench_rig rig's shape: two slots per
// zmm (vinsertf64x4 of two features, weights by vpermpd) 10% slower with the data in L2 and 2.6x
// slower from L3; a vertex pair's weights in one zmm spread by vpermpd (fewer loads) 20% slower
// in L2; one masked 6-double store per pair instead of the 4 + 2 stores 25% slower. So AVX-512
// CPUs run this AVX2 loop too.

__attribute__((target("avx2,fma"))) inline __m256d Feature4(const char* d4, uint64_t byte_offset) {
  return _mm256_load_pd(reinterpret_cast<const double*>(d4 + byte_offset));
}

template <int S>
__attribute__((target("avx2,fma"))) inline __m256d AccumulateAvx2(const double* w, const int* o,
                                                                  const char* d4, __m256d acc) {
  for (int s = 0; s < S; ++s) {
    acc = _mm256_fmadd_pd(_mm256_broadcast_sd(w + s),
                          _mm256_load_pd(reinterpret_cast<const double*>(d4 + o[s])), acc);
  }
  return acc;
}

// Six slots (the Bézier rigs): the offsets two at a time in 64-bit loads (split by a move and a
// shift, integer ops the core has plenty of), weights 0-3 in one 4-wide load spread by vpermpd,
// weights 4-5 in one 2-wide broadcast spread by in-lane vpermilpd: 12 loads per vertex (with the
// rest position) instead of 19 with a load per offset and per weight, and no vector-to-integer
// moves (the previous loop's pextrd).
template <>
__attribute__((target("avx2,fma"))) inline __m256d AccumulateAvx2<6>(const double* w,
                                                                     const int* o,
                                                                     const char* d4,
                                                                     __m256d acc) {
  uint64_t o01, o23, o45;
  std::memcpy(&o01, o, 8);
  std::memcpy(&o23, o + 2, 8);
  std::memcpy(&o45, o + 4, 8);
  const __m256d w03 = _mm256_loadu_pd(w);
  const __m256d w45 = _mm256_broadcast_pd(reinterpret_cast<const __m128d*>(w + 4));
  // Two accumulators (slots 0, 2, 4 and 1, 3, 5): a dependency chain of three FMAs and an add
  // per vertex instead of six FMAs (a few % faster in a test harness).
  __m256d odd = _mm256_mul_pd(_mm256_permute4x64_pd(w03, 0x55), Feature4(d4, o01 >> 32));
  acc = _mm256_fmadd_pd(_mm256_permute4x64_pd(w03, 0x00), Feature4(d4, o01 & 0xffffffffu), acc);
  acc = _mm256_fmadd_pd(_mm256_permute4x64_pd(w03, 0xAA), Feature4(d4, o23 & 0xffffffffu), acc);
  odd = _mm256_fmadd_pd(_mm256_permute4x64_pd(w03, 0xFF), Feature4(d4, o23 >> 32), odd);
  acc = _mm256_fmadd_pd(_mm256_permute_pd(w45, 0x0), Feature4(d4, o45 & 0xffffffffu), acc);
  odd = _mm256_fmadd_pd(_mm256_permute_pd(w45, 0xF), Feature4(d4, o45 >> 32), odd);
  acc = _mm256_add_pd(acc, odd);
  return acc;
}

// Vertices [0, end) with end even and end < rows (see above).
template <int S>
__attribute__((target("avx2,fma"))) void ApplyPackedAvx2(const PackedWeights& p, int end,
                                                          const double* rest,
                                                          const double* disp4, double* out) {
  const double* w = p.weight.data();
  const int* o = p.offset.data();
  const char* d4 = reinterpret_cast<const char*>(disp4);
  for (int v = 0; v < end; v += 2, w += 2 * S, o += 2 * S) {
    __m256d a0 = _mm256_loadu_pd(rest + 3 * v);
    __m256d a1 = _mm256_loadu_pd(rest + 3 * v + 3);
    a0 = AccumulateAvx2<S>(w, o, d4, a0);
    a1 = AccumulateAvx2<S>(w + S, o + S, d4, a1);
    // (x0, y0, z0, x1) and (y1, z1).
    const __m256d t = _mm256_permute4x64_pd(a1, 0x09);  // (y1, z1, x1, x1)
    _mm256_storeu_pd(out + 3 * v, _mm256_blend_pd(a0, t, 0x8));
    _mm_storeu_pd(out + 3 * v + 4, _mm256_castpd256_pd128(t));
  }
}

void ApplyPackedAvx2Any(const PackedWeights& p, const double* rest, const double* disp4,
                        double* out) {
  // Pairs while a vertex follows the pair: end even, end + 1 <= rows - 1.
  const int end = p.rows >= 3 ? ((p.rows - 1) & ~1) : 0;
  switch (p.slots) {
    case 1: ApplyPackedAvx2<1>(p, end, rest, disp4, out); break;
    case 2: ApplyPackedAvx2<2>(p, end, rest, disp4, out); break;
    case 3: ApplyPackedAvx2<3>(p, end, rest, disp4, out); break;
    case 4: ApplyPackedAvx2<4>(p, end, rest, disp4, out); break;
    case 5: ApplyPackedAvx2<5>(p, end, rest, disp4, out); break;
    default: ApplyPackedAvx2<6>(p, end, rest, disp4, out); break;
  }
  ApplyPackedScalarAny(p, end, p.rows, rest, disp4, 4, out);
}

bool CpuHasAvx2Fma() {
  static const bool yes = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return yes;
}
#endif

}  // namespace

const char* PackedWeightsKernel() {
#ifdef FACERIG_PACKED_X86
  if (CpuHasAvx2Fma()) return "avx2-fma";
#endif
  return "scalar";
}

void ApplyPackedWeights(const PackedWeights& p, const double* rest, const double* disp,
                        double* out, bool simd) {
  if (p.cols == 0) {
    std::copy(rest, rest + 3 * static_cast<size_t>(p.rows), out);
    return;
  }
  bool done = false;
#ifdef FACERIG_PACKED_X86
  if (simd && CpuHasAvx2Fma()) {
    // The padded table, 64-byte aligned (a 4-wide load never splits a cache line).
    thread_local std::vector<double> buffer;
    buffer.resize(4 * static_cast<size_t>(p.cols) + 8);
    const uintptr_t a = reinterpret_cast<uintptr_t>(buffer.data());
    double* disp4 = buffer.data() + ((64 - a % 64) % 64) / sizeof(double);
    for (int c = 0; c < p.cols; ++c) {
      disp4[4 * c] = disp[3 * c];
      disp4[4 * c + 1] = disp[3 * c + 1];
      disp4[4 * c + 2] = disp[3 * c + 2];
      disp4[4 * c + 3] = 0.0;
    }
    ApplyPackedAvx2Any(p, rest, disp4, out);
    done = true;
  }
#endif
  if (!done) ApplyPackedScalarAny(p, 0, p.rows, rest, disp, 3, out);
  (void)simd;
  for (size_t i = 0; i < p.overflow_rows.size(); ++i) {
    const int v = p.overflow_rows[i];
    double x = out[3 * v], y = out[3 * v + 1], z = out[3 * v + 2];
    for (int k = p.overflow_offset[i]; k < p.overflow_offset[i + 1]; ++k) {
      const double w = p.overflow_weight[k];
      const double* d = disp + 3 * p.overflow_feature[k];
      x += w * d[0];
      y += w * d[1];
      z += w * d[2];
    }
    out[3 * v] = x;
    out[3 * v + 1] = y;
    out[3 * v + 2] = z;
  }
}

WeightMatrix SkinWeights(const WeightMatrix& weights, int max_influences, SkinWeightStats* stats) {
  SkinWeightStats st;
  std::vector<WeightTriplet> out;
  for (int v = 0; v < weights.rows(); ++v) {
    std::vector<std::pair<double, int>> inf;  // (weight, feature); feature -1 = the root
    double sum = 0.0;
    for (WeightMatrix::InnerIterator it(weights, v); it; ++it) {
      if (it.value() < 0) {
        ++st.negative_weights;
        st.max_dropped_weight = std::max(st.max_dropped_weight, -it.value());
      } else if (it.value() > 0) {
        inf.emplace_back(it.value(), static_cast<int>(it.col()));
        sum += it.value();
      }
    }
    if (1.0 - sum > 1e-6) inf.emplace_back(1.0 - sum, -1);
    std::sort(inf.begin(), inf.end(), [](const auto& a, const auto& b) {
      return a.first > b.first || (a.first == b.first && a.second < b.second);
    });
    if (static_cast<int>(inf.size()) > max_influences) {
      ++st.truncated_rows;
      st.max_dropped_weight = std::max(st.max_dropped_weight, inf[max_influences].first);
      inf.resize(max_influences);
    }
    double total = 0.0;
    for (const auto& p : inf) total += p.first;
    for (const auto& [w, f] : inf)
      if (f >= 0) out.emplace_back(v, f, w / total);
  }
  if (stats) *stats = st;
  return WeightsFromTriplets(static_cast<int>(weights.rows()), static_cast<int>(weights.cols()), out);
}

}  // namespace facerig
