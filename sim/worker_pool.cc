#include "sim/worker_pool.h"

#include <condition_variable>
#include <mutex>
#include <thread>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "common/error.h"

namespace smnet {

struct WorkerPool::Impl {
  explicit Impl(int n) : arena(n) {}
  tbb::task_arena arena;
  std::mutex mutex;
  std::condition_variable idle;
  size_t pending = 0;
};

WorkerPool::WorkerPool(int num_threads) {
  if (num_threads < 0) throw OptionsError("WorkerPool: num_threads = " + std::to_string(num_threads) + ": must be >= 0");
  const int n = num_threads > 0 ? num_threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  impl_ = std::make_unique<Impl>(n);
}

WorkerPool::~WorkerPool() {
  std::unique_lock<std::mutex> lock(impl_->mutex);
  impl_->idle.wait(lock, [this] { return impl_->pending == 0; });
}

int WorkerPool::num_threads() const { return impl_->arena.max_concurrency(); }

void WorkerPool::ParallelFor(size_t n, const std::function<void(size_t)>& fn) {
  if (n == 0) return;
  impl_->arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1), [&](const tbb::blocked_range<size_t>& range) {
      for (size_t i = range.begin(); i != range.end(); ++i) fn(i);
    });
  });
}

std::future<void> WorkerPool::Submit(std::function<void()> fn) {
  auto task = std::make_shared<std::packaged_task<void()>>(std::move(fn));
  std::future<void> done = task->get_future();
  {
    std::lock_guard<std::mutex> lock(impl_->mutex);
    ++impl_->pending;
  }
  Impl* impl = impl_.get();
  impl_->arena.enqueue([task, impl] {
    (*task)();
    std::lock_guard<std::mutex> lock(impl->mutex);
    if (--impl->pending == 0) impl->idle.notify_all();
  });
  return done;
}

}  // namespace smnet
