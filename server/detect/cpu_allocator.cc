#include "server/detect/cpu_allocator.h"

#include <cstdlib>
#include <map>
#include <mutex>
#include <new>
#include <vector>

#include <c10/core/Allocator.h>
#include <c10/core/CPUAllocator.h>

namespace smnet::detect {
namespace {

// LibTorch's CPU alignment; every block starts with a header of this size holding its byte count, so the
// data pointer alone identifies the block (some LibTorch code requires data pointer == context).
constexpr size_t kAlignment = 64;
constexpr size_t kCacheThreshold = size_t{1} << 20;

// The smallest size class >= n: powers of two split into 8 steps, so the rounding waste is below 1/8.
size_t SizeClass(size_t n) {
  size_t power = kCacheThreshold;
  while (power * 2 <= n) power *= 2;
  const size_t step = power / 8;
  return (n + step - 1) / step * step;
}

class CachingCpuAllocator final : public c10::Allocator {
 public:
  c10::DataPtr allocate(size_t n) const override {
    if (n == 0) return {nullptr, nullptr, &Delete, c10::Device(c10::DeviceType::CPU)};
    void* data = Allocate(n);
    return {data, data, &Delete, c10::Device(c10::DeviceType::CPU)};
  }
  c10::DeleterFnPtr raw_deleter() const override { return &Delete; }

  static CachingCpuAllocator& Instance() {
    static CachingCpuAllocator* instance = new CachingCpuAllocator();  // never destroyed: tensors may outlive main
    return *instance;
  }

  CachingCpuAllocatorStats Stats() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return stats_;
  }

 private:
  void* Allocate(size_t n) const {
    const bool cached = n >= kCacheThreshold;
    const size_t bytes = cached ? SizeClass(n) : n;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ++stats_.allocations;
      if (cached) {
        stats_.bytes_in_use += static_cast<int64_t>(bytes);
        auto it = free_.find(bytes);
        if (it != free_.end() && !it->second.empty()) {
          void* data = it->second.back();
          it->second.pop_back();
          ++stats_.cache_hits;
          stats_.bytes_cached -= static_cast<int64_t>(bytes);
          return data;
        }
      }
    }
    void* base = std::aligned_alloc(kAlignment, (bytes + kAlignment + kAlignment - 1) / kAlignment * kAlignment);
    if (base == nullptr) throw std::bad_alloc();
    *static_cast<size_t*>(base) = bytes;
    return static_cast<char*>(base) + kAlignment;
  }

  static void Delete(void* data) {
    if (data == nullptr) return;
    void* base = static_cast<char*>(data) - kAlignment;
    const size_t bytes = *static_cast<size_t*>(base);
    if (bytes < kCacheThreshold) {
      std::free(base);
      return;
    }
    CachingCpuAllocator& self = Instance();
    std::lock_guard<std::mutex> lock(self.mutex_);
    self.free_[bytes].push_back(data);
    self.stats_.bytes_in_use -= static_cast<int64_t>(bytes);
    self.stats_.bytes_cached += static_cast<int64_t>(bytes);
  }

  mutable std::mutex mutex_;
  mutable std::map<size_t, std::vector<void*>> free_;
  mutable CachingCpuAllocatorStats stats_;
};

}  // namespace

void InstallCachingCpuAllocator() {
  static std::once_flag once;
  // Priority above LibTorch's default registration so that later default registrations do not replace it.
  std::call_once(once, [] { c10::SetCPUAllocator(&CachingCpuAllocator::Instance(), /*priority=*/100); });
}

CachingCpuAllocatorStats GetCachingCpuAllocatorStats() {
  return CachingCpuAllocator::Instance().Stats();
}

}  // namespace smnet::detect
