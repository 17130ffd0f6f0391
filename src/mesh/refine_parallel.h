#pragma once

// A split of index ranges over the cores, for the per-vertex and per-face loops
// of the refinement and the colouring.

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace hull_modelling {
namespace mesh {

/// Calls f(begin, end) on consecutive parts of [0, n): on the calling thread
/// alone below `min_items`, else on up to one thread per core (at most 8).
template <typename F>
void parallelRanges(size_t n, const F& f, size_t min_items = 20000) {
  const size_t threads =
      n < min_items ? 1 : std::clamp<size_t>(std::thread::hardware_concurrency(), 1, 8);
  std::vector<std::thread> workers;
  for (size_t t = 1; t < threads; ++t) {
    workers.emplace_back([&f, n, threads, t] { f(n * t / threads, n * (t + 1) / threads); });
  }
  f(0, n / threads);
  for (std::thread& w : workers) w.join();
}

}  // namespace mesh
}  // namespace hull_modelling
