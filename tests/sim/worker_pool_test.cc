#include "sim/worker_pool.h"

#include <atomic>
#include <chrono>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace smnet {
namespace {

TEST(WorkerPool, ParallelForVisitsEveryIndexOnce) {
  WorkerPool pool(2);
  std::vector<std::atomic<int>> hits(10007);
  pool.ParallelFor(hits.size(), [&](size_t i) { hits[i].fetch_add(1); });
  for (const auto& h : hits) ASSERT_EQ(h.load(), 1);
  pool.ParallelFor(0, [&](size_t) { FAIL(); });
}

TEST(WorkerPool, ConcurrencyNeverExceedsThePoolSize) {
  for (int threads : {1, 2, 3}) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.num_threads(), threads);
    std::atomic<int> running{0}, peak{0};
    pool.ParallelFor(64, [&](size_t) {
      const int now = running.fetch_add(1) + 1;
      int seen = peak.load();
      while (now > seen && !peak.compare_exchange_weak(seen, now)) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      running.fetch_sub(1);
    });
    EXPECT_LE(peak.load(), threads);
  }
}

TEST(WorkerPool, ExceptionsReachTheCaller) {
  WorkerPool pool(2);
  EXPECT_THROW(pool.ParallelFor(100, [](size_t i) {
    if (i == 37) throw std::runtime_error("bad window");
  }),
               std::runtime_error);
  std::future<void> failed = pool.Submit([] { throw std::invalid_argument("bad job"); });
  EXPECT_THROW(failed.get(), std::invalid_argument);
}

TEST(WorkerPool, SubmittedTasksAllRunAndTheDestructorWaits) {
  std::atomic<int> done{0};
  {
    WorkerPool pool(2);
    std::vector<std::future<void>> futures;
    for (int i = 0; i < 50; ++i) {
      futures.push_back(pool.Submit([&] {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        done.fetch_add(1);
      }));
    }
    futures.front().get();
    for (int i = 0; i < 20; ++i) pool.Submit([&] { done.fetch_add(1); });
  }
  EXPECT_EQ(done.load(), 70);
}

TEST(WorkerPool, RejectsNegativeSize) { EXPECT_ANY_THROW(WorkerPool(-1)); }

}  // namespace
}  // namespace smnet
