#pragma once
// The one thread pool of theatergen: a flat list of independent jobs over std::thread workers
// taking the next index from an atomic counter (tiles of a level, adaptive mesher leaves).
// Why no oneTBB: the work is a flat list of independent items; an atomic counter is all it needs.
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstddef>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

namespace tg {

// Where parallelFor's warnings go (e.g. "could only start 3 of 8 worker threads"). Empty: to
// stderr. Set by the application (the CLI routes it like its other warnings; -q silences it).
inline std::function<void(const std::string&)>& parallelWarningSink() {
  static std::function<void(const std::string&)> sink;
  return sink;
}

// Test hook: when >= 0, starting worker thread number k (0-based) fails with
// std::system_error(EAGAIN) for every k >= this value, as std::thread does when the system
// cannot create a thread (an address-space cap, a thread-count limit). -1: no injected failure.
inline std::atomic<int>& parallelFailThreadStartAt() {
  static std::atomic<int> at{-1};
  return at;
}

// No per-worker state (parallelFor<NoState>).
struct NoState {};

// Runs fn(i, state) for i in [0, n) on `threads` workers (0 = one per core, never more than n),
// each with its own State made (and destroyed) in its own thread: e.g. PROJ transformations,
// which belong to the thread that made them. The calling thread is one of the workers. The first
// exception thrown by fn stops the remaining jobs and is rethrown here. Jobs run in no fixed
// order: results are deterministic when each job writes its own slot.
// When a worker thread cannot be started (std::system_error: no memory for its stack, a thread
// limit), the workers already started and the calling thread do the work, with one warning
// (parallelWarningSink): the build goes on with fewer threads, down to the calling thread alone.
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
    pool.reserve(workers - 1);
    std::string why;
    // workers - 1 threads; the calling thread is the last worker
    for (std::size_t w = 0; w + 1 < workers; ++w) {
      try {
        const int failAt = parallelFailThreadStartAt().load();
        if (failAt >= 0 && w >= static_cast<std::size_t>(failAt))
          throw std::system_error(std::make_error_code(std::errc::resource_unavailable_try_again), "injected");
        pool.emplace_back(work);
      } catch (const std::system_error& e) {
        why = e.code().message();
        break;
      }
    }
    if (!why.empty()) {
      const std::string message = "could only start " + std::to_string(pool.size() + 1) + " of " + std::to_string(workers) +
                                  " worker threads (" + why + "); going on with " + std::to_string(pool.size() + 1);
      try {
        if (const auto& sink = parallelWarningSink()) sink(message);
        else std::fprintf(stderr, "warning: %s\n", message.c_str());
      } catch (...) {  // a warning must not leave threads unjoined
      }
    }
    work();
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace tg
