// A caching CPU allocator for LibTorch: large tensor buffers are kept on size-class free lists and
// reused, because on the 2-core VMs fresh pages cost about 3 ms per MB in page faults and a training
// step or a batched forward allocates and frees the same large buffers every time.
#pragma once

#include <cstddef>
#include <cstdint>

namespace smnet::detect {

struct CachingCpuAllocatorStats {
  int64_t allocations = 0;        // allocate() calls since installation
  int64_t cache_hits = 0;         // of those, served from a free list
  int64_t bytes_cached = 0;       // bytes on the free lists now
  int64_t bytes_in_use = 0;       // bytes of live large blocks now
};

// Makes the caching allocator LibTorch's CPU allocator (idempotent, thread-safe). Blocks of at least
// 1 MiB are rounded up to a size class (at most 1/8 larger) and cached when freed; smaller ones go
// straight to the heap. Cached memory is never returned, so the process keeps its peak footprint.
void InstallCachingCpuAllocator();

// Counters of the installed allocator (all zero before InstallCachingCpuAllocator).
CachingCpuAllocatorStats GetCachingCpuAllocatorStats();

}  // namespace smnet::detect
