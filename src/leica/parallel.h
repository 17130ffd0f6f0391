#pragma once

// Helpers for filling large outputs quickly: huge pages for big vectors and a
// split of index ranges over the cores.

#include <sys/mman.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <thread>
#include <vector>

namespace hull_modelling {
namespace leica {

/// Sizes a vector that is about to be overwritten, asking for transparent huge
/// pages first: filling a large output is otherwise dominated by one page fault
/// per 4 KiB.
template <typename T>
void sizeForOutput(std::vector<T>* v, size_t n) {
  constexpr uintptr_t kHuge = uintptr_t{2} << 20;
  v->reserve(n);
  const uintptr_t start = reinterpret_cast<uintptr_t>(v->data());
  const uintptr_t begin = (start + kHuge - 1) & ~(kHuge - 1);
  const uintptr_t end = (start + n * sizeof(T)) & ~(kHuge - 1);
  if (end > begin) ::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
  v->resize(n);
}

/// Below this many items one thread does the work.
constexpr size_t kParallelItems = size_t{1} << 20;

/// Threads to use for n items: one for small n, else the cores (at most 8).
inline size_t threadsFor(size_t n) {
  return n < kParallelItems ? 1 : std::clamp<size_t>(std::thread::hardware_concurrency(), 1, 8);
}

/// Calls f(begin, end, thread) on `threads` consecutive parts of [0, n), the
/// first part on the calling thread.
template <typename F>
void parallelRanges(size_t n, size_t threads, const F& f) {
  std::vector<std::thread> workers;
  for (size_t t = 1; t < threads; ++t) {
    workers.emplace_back([&f, n, threads, t] { f(n * t / threads, n * (t + 1) / threads, t); });
  }
  f(0, n / threads, size_t{0});
  for (std::thread& w : workers) w.join();
}

}  // namespace leica
}  // namespace hull_modelling
