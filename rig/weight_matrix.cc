#include "rig/weight_matrix.h"

#include <algorithm>
#include <cmath>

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
  return weight.size() * sizeof(double) + feature.size() * sizeof(int) +
         overflow_rows.size() * sizeof(int) + overflow_offset.size() * sizeof(int) +
         overflow_feature.size() * sizeof(int) + overflow_weight.size() * sizeof(double);
}

PackedWeights PackWeights(const WeightMatrix& weights) {
  PackedWeights p;
  p.rows = static_cast<int>(weights.rows());
  p.cols = static_cast<int>(weights.cols());
  int widest = 1;
  for (int r = 0; r < p.rows; ++r)
    widest = std::max<int>(widest, weights.outerIndexPtr()[r + 1] - weights.outerIndexPtr()[r]);
  const int S = p.slots = std::min(widest, PackedWeights::kMaxSlots);
  p.weight.assign(static_cast<size_t>(p.rows) * S, 0.0);
  p.feature.assign(static_cast<size_t>(p.rows) * S, 0);
  p.overflow_offset.push_back(0);
  for (int r = 0; r < p.rows; ++r) {
    int s = 0;
    int last = 0;
    for (WeightMatrix::InnerIterator it(weights, r); it; ++it, ++s) {
      last = static_cast<int>(it.col());
      if (s < S) {
        p.weight[static_cast<size_t>(r) * S + s] = it.value();
        p.feature[static_cast<size_t>(r) * S + s] = last;
      } else {
        if (s == S) p.overflow_rows.push_back(r);
        p.overflow_feature.push_back(last);
        p.overflow_weight.push_back(it.value());
      }
    }
    for (int k = s; k < S; ++k) p.feature[static_cast<size_t>(r) * S + k] = last;
    if (s > S) p.overflow_offset.push_back(static_cast<int>(p.overflow_feature.size()));
  }
  return p;
}

namespace {

// `stride` 3: disp as given; 4: padded (x, y, z, 0).
template <int S>
void ApplyPackedScalar(const PackedWeights& p, int first, const double* rest, const double* disp,
                       int stride, double* out) {
  const double* w = p.weight.data() + static_cast<size_t>(first) * S;
  const int* f = p.feature.data() + static_cast<size_t>(first) * S;
  for (int v = first; v < p.rows; ++v, w += S, f += S) {
    double x = rest[3 * v], y = rest[3 * v + 1], z = rest[3 * v + 2];
    for (int s = 0; s < S; ++s) {
      const double* d = disp + stride * f[s];
      x += w[s] * d[0];
      y += w[s] * d[1];
      z += w[s] * d[2];
    }
    out[3 * v] = x;
    out[3 * v + 1] = y;
    out[3 * v + 2] = z;
  }
}

void ApplyPackedScalarAny(const PackedWeights& p, int first, const double* rest,
                          const double* disp, int stride, double* out) {
  switch (p.slots) {
    case 1: return ApplyPackedScalar<1>(p, first, rest, disp, stride, out);
    case 2: return ApplyPackedScalar<2>(p, first, rest, disp, stride, out);
    case 3: return ApplyPackedScalar<3>(p, first, rest, disp, stride, out);
    case 4: return ApplyPackedScalar<4>(p, first, rest, disp, stride, out);
    case 5: return ApplyPackedScalar<5>(p, first, rest, disp, stride, out);
    default: return ApplyPackedScalar<6>(p, first, rest, disp, stride, out);
  }
}

#ifdef FACERIG_PACKED_X86
// disp4: displacements padded to (x, y, z, 0). Each vertex: acc = (rest x, y, z, next x), one FMA
// per slot (the fourth lane adds w * 0), one 4-wide store whose fourth lane the next vertex
// overwrites; the last vertex goes through the scalar loop.
template <int S>
__attribute__((target("avx2,fma"))) void ApplyPackedAvx2(const PackedWeights& p,
                                                          const double* rest,
                                                          const double* disp4, double* out) {
  const double* w = p.weight.data();
  const int* f = p.feature.data();
  for (int v = 0; v + 1 < p.rows; ++v, w += S, f += S) {
    __m256d acc = _mm256_loadu_pd(rest + 3 * v);
    for (int s = 0; s < S; ++s)
      acc = _mm256_fmadd_pd(_mm256_broadcast_sd(w + s), _mm256_loadu_pd(disp4 + 4 * f[s]), acc);
    _mm256_storeu_pd(out + 3 * v, acc);
  }
}

// Six slots (the Bézier rigs): weights and feature ids in wide loads, spread by shuffles (fewer
// loads than one broadcast per slot; the loop is bound by loads).
template <>
__attribute__((target("avx2,fma"))) void ApplyPackedAvx2<6>(const PackedWeights& p,
                                                             const double* rest,
                                                             const double* disp4, double* out) {
  const double* w = p.weight.data();
  const int* f = p.feature.data();
  for (int v = 0; v + 1 < p.rows; ++v, w += 6, f += 6) {
    const __m256d w03 = _mm256_loadu_pd(w);
    const __m256d w45 = _mm256_castpd128_pd256(_mm_loadu_pd(w + 4));
    const __m128i f03 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(f));
    const __m128i f45 = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(f + 4));
    const double* d0 = disp4 + 4 * _mm_cvtsi128_si32(f03);
    const double* d1 = disp4 + 4 * _mm_extract_epi32(f03, 1);
    const double* d2 = disp4 + 4 * _mm_extract_epi32(f03, 2);
    const double* d3 = disp4 + 4 * _mm_extract_epi32(f03, 3);
    const double* d4 = disp4 + 4 * _mm_cvtsi128_si32(f45);
    const double* d5 = disp4 + 4 * _mm_extract_epi32(f45, 1);
    __m256d acc = _mm256_loadu_pd(rest + 3 * v);
    acc = _mm256_fmadd_pd(_mm256_permute4x64_pd(w03, 0x00), _mm256_loadu_pd(d0), acc);
    acc = _mm256_fmadd_pd(_mm256_permute4x64_pd(w03, 0x55), _mm256_loadu_pd(d1), acc);
    acc = _mm256_fmadd_pd(_mm256_permute4x64_pd(w03, 0xAA), _mm256_loadu_pd(d2), acc);
    acc = _mm256_fmadd_pd(_mm256_permute4x64_pd(w03, 0xFF), _mm256_loadu_pd(d3), acc);
    acc = _mm256_fmadd_pd(_mm256_permute4x64_pd(w45, 0x00), _mm256_loadu_pd(d4), acc);
    acc = _mm256_fmadd_pd(_mm256_permute4x64_pd(w45, 0x55), _mm256_loadu_pd(d5), acc);
    _mm256_storeu_pd(out + 3 * v, acc);
  }
}

void ApplyPackedAvx2Any(const PackedWeights& p, const double* rest, const double* disp4,
                        double* out) {
  switch (p.slots) {
    case 1: ApplyPackedAvx2<1>(p, rest, disp4, out); break;
    case 2: ApplyPackedAvx2<2>(p, rest, disp4, out); break;
    case 3: ApplyPackedAvx2<3>(p, rest, disp4, out); break;
    case 4: ApplyPackedAvx2<4>(p, rest, disp4, out); break;
    case 5: ApplyPackedAvx2<5>(p, rest, disp4, out); break;
    default: ApplyPackedAvx2<6>(p, rest, disp4, out); break;
  }
  if (p.rows > 0) ApplyPackedScalarAny(p, p.rows - 1, rest, disp4, 4, out);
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
    thread_local std::vector<double> disp4;
    disp4.resize(4 * static_cast<size_t>(p.cols));
    for (int c = 0; c < p.cols; ++c) {
      disp4[4 * c] = disp[3 * c];
      disp4[4 * c + 1] = disp[3 * c + 1];
      disp4[4 * c + 2] = disp[3 * c + 2];
      disp4[4 * c + 3] = 0.0;
    }
    ApplyPackedAvx2Any(p, rest, disp4.data(), out);
    done = true;
  }
#endif
  if (!done) ApplyPackedScalarAny(p, 0, rest, disp, 3, out);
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

}  // namespace facerig
