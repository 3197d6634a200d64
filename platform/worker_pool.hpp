#pragma once
// A fixed pool of worker threads, made once by the caller through the ThreadFactory (STYLE.md 8),
// that algorithms borrow to split a loop: parallel_for(count, body) runs body(begin, end, worker)
// over disjoint chunks of [0, count) and returns when all are done. The calling thread works too
// (as worker 0), so a pool of size 1 starts no thread at all. Work is handed out in chunks from an
// atomic counter; results must be written per index so that they do not depend on the schedule.
// parallel_for allocates nothing and is not re-entrant: one caller at a time.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "platform/thread.hpp"

namespace ishot::platform {

struct WorkerPoolConfig {
  int workers = 1;                  // total, including the calling thread (>= 1)
  std::string name = "ishot-work";  // thread names get the worker index appended
  int first_cpu = -1;               // pin worker k to first_cpu + k - 1; -1 = no pinning
};

class WorkerPool {
 public:
  // Chunk body: processes indices [begin, end) as worker `worker` (0 = the calling thread).
  using Body = void (*)(void* context, std::size_t begin, std::size_t end, int worker);

  WorkerPool(const ThreadFactory& factory, const WorkerPoolConfig& config);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  [[nodiscard]] int size() const noexcept { return static_cast<int>(threads_.size()) + 1; }

  // Runs fn(begin, end, worker) for chunks of at most `chunk` indices (>= 1). An exception thrown
  // by fn is rethrown here after every worker has stopped (the first one wins).
  template <class Fn>
  void parallel_for(std::size_t count, std::size_t chunk, Fn&& fn) {
    auto* context = static_cast<void*>(&fn);
    run(count, chunk, context, [](void* c, std::size_t b, std::size_t e, int w) {
      (*static_cast<std::remove_reference_t<Fn>*>(c))(b, e, w);
    });
  }

 private:
  void run(std::size_t count, std::size_t chunk, void* context, Body body);
  void work(int worker);  // takes chunks until the job is exhausted
  void worker_loop(std::stop_token stop, int worker);

  std::vector<std::jthread> threads_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable done_;
  uint64_t generation_ = 0;  // bumped per job, guarded by mutex_
  int busy_ = 0;             // workers still inside the current job, guarded by mutex_
  bool stopping_ = false;
  // The current job; written before generation_ is bumped, read by workers after they see it.
  std::size_t count_ = 0;
  std::size_t chunk_ = 1;
  void* context_ = nullptr;
  Body body_ = nullptr;
  std::atomic<std::size_t> next_{0};
  std::exception_ptr error_;  // guarded by mutex_
};

}  // namespace ishot::platform
