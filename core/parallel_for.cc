#include "core/parallel_for.h"

#include <algorithm>
#include <thread>
#include <vector>

namespace facerig {

void ParallelFor(int n, const std::function<void(int, int)>& fn, int min_band) {
  const int hw = static_cast<int>(std::max(1u, std::min(8u, std::thread::hardware_concurrency())));
  const int threads = std::max(1, std::min(hw, n / std::max(1, min_band)));
  if (threads == 1) return fn(0, n);
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back(fn, static_cast<int>(static_cast<long>(n) * t / threads),
                      static_cast<int>(static_cast<long>(n) * (t + 1) / threads));
  for (std::thread& th : pool) th.join();
}

}  // namespace facerig
