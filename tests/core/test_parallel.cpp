// The thread pool (core/parallel.hpp): when worker threads cannot be started, the work is done
// by fewer threads, down to the calling thread alone, with one warning (issue 11, item 10).
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/parallel.hpp"

namespace {
struct Hooks {
  std::vector<std::string> warnings;
  explicit Hooks(int failAt) {
    tg::parallelFailThreadStartAt() = failAt;
    tg::parallelWarningSink() = [this](const std::string& m) { warnings.push_back(m); };
  }
  ~Hooks() {
    tg::parallelFailThreadStartAt() = -1;
    tg::parallelWarningSink() = nullptr;
  }
  Hooks(const Hooks&) = delete;
  Hooks& operator=(const Hooks&) = delete;
};
}  // namespace

TEST(Parallel, ThreadStartFailureFallsBackToFewerThreads) {
  for (const int failAt : {0, 1, 3}) {
    Hooks hooks(failAt);
    std::vector<int> done(1000, 0);
    std::mutex m;
    std::set<std::thread::id> ids;
    tg::parallelFor<tg::NoState>(done.size(), 8, [&](std::size_t i, tg::NoState&) {
      done[i] += 1;
      std::lock_guard<std::mutex> lock(m);
      ids.insert(std::this_thread::get_id());
    });
    for (std::size_t i = 0; i < done.size(); ++i) ASSERT_EQ(done[i], 1) << "job " << i << " with failAt " << failAt;
    EXPECT_LE(ids.size(), static_cast<std::size_t>(failAt) + 1);
    if (failAt == 0) {
      EXPECT_EQ(ids, std::set<std::thread::id>{std::this_thread::get_id()}) << "the calling thread alone";
    }
    ASSERT_EQ(hooks.warnings.size(), 1u);
    EXPECT_NE(hooks.warnings[0].find("could only start " + std::to_string(failAt + 1) + " of 8 worker threads"), std::string::npos)
        << hooks.warnings[0];
  }
}

TEST(Parallel, NoWarningWhenEveryThreadStartsAndErrorsStillPropagate) {
  Hooks hooks(-1);
  std::atomic<int> count{0};
  tg::parallelFor<tg::NoState>(64, 4, [&](std::size_t, tg::NoState&) { ++count; });
  EXPECT_EQ(count.load(), 64);
  EXPECT_TRUE(hooks.warnings.empty());
  tg::parallelFailThreadStartAt() = 1;
  EXPECT_THROW(tg::parallelFor<tg::NoState>(64, 4, [&](std::size_t i, tg::NoState&) {
                 if (i == 10) throw std::runtime_error("job failed");
               }),
               std::runtime_error);
}
