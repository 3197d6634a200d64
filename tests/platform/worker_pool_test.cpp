#include "platform/worker_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <numeric>
#include <stdexcept>
#include <vector>

namespace ishot::platform {
namespace {

TEST(WorkerPool, EveryIndexExactlyOnceAcrossJobs) {
  ThreadFactory factory;
  WorkerPool pool(factory, {.workers = 3, .name = "test-pool"});
  EXPECT_EQ(pool.size(), 3);
  for (std::size_t count : {1u, 7u, 1000u, 0u, 4096u}) {
    std::vector<int> hits(count, 0);
    std::atomic<int> max_worker{0};
    pool.parallel_for(count, 13, [&](std::size_t b, std::size_t e, int w) {
      for (std::size_t i = b; i < e; ++i) ++hits[i];
      int seen = max_worker.load();
      while (w > seen && !max_worker.compare_exchange_weak(seen, w)) {
      }
    });
    for (std::size_t i = 0; i < count; ++i)
      ASSERT_EQ(hits[i], 1) << "count " << count << " i " << i;
    EXPECT_LT(max_worker.load(), 3);
  }
}

TEST(WorkerPool, SizeOneRunsOnCaller) {
  ThreadFactory factory;
  WorkerPool pool(factory, {.workers = 1});
  const auto caller = std::this_thread::get_id();
  bool other_thread = false;
  long sum = 0;
  pool.parallel_for(100, 8, [&](std::size_t b, std::size_t e, int w) {
    other_thread |= std::this_thread::get_id() != caller || w != 0;
    for (std::size_t i = b; i < e; ++i) sum += static_cast<long>(i);
  });
  EXPECT_FALSE(other_thread);
  EXPECT_EQ(sum, 4950);
}

TEST(WorkerPool, ExceptionIsRethrownAndPoolStaysUsable) {
  ThreadFactory factory;
  WorkerPool pool(factory, {.workers = 2});
  EXPECT_THROW(pool.parallel_for(100, 1,
                                 [](std::size_t b, std::size_t, int) {
                                   if (b == 42) throw std::runtime_error("chunk 42");
                                 }),
               std::runtime_error);
  std::atomic<std::size_t> n{0};
  pool.parallel_for(50, 4, [&](std::size_t b, std::size_t e, int) { n += e - b; });
  EXPECT_EQ(n.load(), 50u);
}

}  // namespace
}  // namespace ishot::platform
