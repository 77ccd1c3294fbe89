// A fixed-size pool of worker threads (oneTBB task arena) for data-parallel loops and background jobs.
// TBB is already in the process through Embree and LibTorch, so one scheduler serves all of them.
#pragma once

#include <cstddef>
#include <functional>
#include <future>
#include <memory>

namespace smnet {

class WorkerPool {
 public:
  // `num_threads` > 0 caps the concurrency; 0 uses every hardware thread.
  explicit WorkerPool(int num_threads);
  // Waits for every submitted task to finish.
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  int num_threads() const;

  // Runs fn(i) for every i in [0, n) on the pool and returns when all are done; an exception
  // thrown by fn is rethrown here (remaining iterations are cancelled).
  void ParallelFor(size_t n, const std::function<void(size_t)>& fn);

  // Runs `fn` on the pool without blocking; the future carries its completion or its exception.
  std::future<void> Submit(std::function<void()> fn);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace smnet
