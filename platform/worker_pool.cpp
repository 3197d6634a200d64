#include "platform/worker_pool.hpp"

#include <algorithm>

namespace ishot::platform {

WorkerPool::WorkerPool(const ThreadFactory& factory, const WorkerPoolConfig& config) {
  const int workers = std::max(config.workers, 1);
  threads_.reserve(static_cast<std::size_t>(workers - 1));
  for (int w = 1; w < workers; ++w) {
    ThreadConfig thread;
    thread.name = config.name + "-" + std::to_string(w);
    thread.cpu = config.first_cpu < 0 ? -1 : config.first_cpu + w - 1;
    threads_.push_back(
        factory.start(thread, [this, w](std::stop_token stop) { worker_loop(stop, w); }));
  }
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  threads_.clear();  // joins
}

void WorkerPool::work(int worker) {
  for (;;) {
    const std::size_t begin = next_.fetch_add(chunk_, std::memory_order_relaxed);
    if (begin >= count_) return;
    const std::size_t end = std::min(begin + chunk_, count_);
    try {
      body_(context_, begin, end, worker);
    } catch (...) {
      std::lock_guard lock(mutex_);
      if (!error_) error_ = std::current_exception();
      next_.store(count_, std::memory_order_relaxed);  // the others stop taking chunks
      return;
    }
  }
}

void WorkerPool::worker_loop(std::stop_token stop, int worker) {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stopping_ || stop.stop_requested() || generation_ != seen; });
      if (stopping_ || stop.stop_requested()) return;
      seen = generation_;
    }
    work(worker);
    {
      std::lock_guard lock(mutex_);
      if (--busy_ == 0) done_.notify_one();
    }
  }
}

void WorkerPool::run(std::size_t count, std::size_t chunk, void* context, Body body) {
  if (count == 0) return;
  {
    std::lock_guard lock(mutex_);
    count_ = count;
    chunk_ = std::max<std::size_t>(chunk, 1);
    context_ = context;
    body_ = body;
    next_.store(0, std::memory_order_relaxed);
    error_ = nullptr;
    busy_ = static_cast<int>(threads_.size());
    ++generation_;
  }
  wake_.notify_all();
  work(0);
  std::exception_ptr error;
  {
    std::unique_lock lock(mutex_);
    done_.wait(lock, [&] { return busy_ == 0; });
    error = error_;
    error_ = nullptr;
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace ishot::platform
