#pragma once
// The one thread pool of theatergen: a flat list of independent jobs over std::thread workers
// taking the next index from an atomic counter (tiles of a level, adaptive mesher leaves).
// Why no oneTBB: the work is a flat list of independent items; an atomic counter is all it needs.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace tg {

// No per-worker state (parallelFor<NoState>).
struct NoState {};

// Runs fn(i, state) for i in [0, n) on `threads` workers (0 = one per core, never more than n),
// each with its own State made (and destroyed) in its own thread: e.g. PROJ transformations,
// which belong to the thread that made them. One worker runs in the calling thread. The first
// exception thrown by fn stops the remaining jobs and is rethrown here. Jobs run in no fixed
// order: results are deterministic when each job writes its own slot.
template <class State, class Fn>
void parallelFor(std::size_t n, int threads, Fn&& fn) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t workers = std::min<std::size_t>(n, threads > 0 ? static_cast<std::size_t>(threads) : hw);
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex errorMutex;
  const auto work = [&] {
    State state{};
    for (;;) {
      const std::size_t i = next.fetch_add(1);
      if (i >= n || failed) return;
      try {
        fn(i, state);
      } catch (...) {
        std::lock_guard<std::mutex> lock(errorMutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  if (workers <= 1) {
    work();
  } else {
    std::vector<std::thread> pool;
    for (std::size_t w = 0; w < workers; ++w) pool.emplace_back(work);
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace tg
