// Data-parallel loops on std::thread: [0, n) split into one contiguous band per thread.
#pragma once

#include <functional>

namespace facerig {

/// Runs fn(begin, end) over [0, n) in one band per hardware thread (at most 8), using fewer
/// threads when a band would hold under `min_band` items (one band: fn(0, n) on this thread).
/// fn must be safe to run concurrently on disjoint bands.
void ParallelFor(int n, const std::function<void(int, int)>& fn, int min_band = 512);

}  // namespace facerig
