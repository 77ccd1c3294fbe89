#include "server/torch_io/cpu_threads.h"

#include <ATen/Parallel.h>

// OpenBLAS's own controls; weak, so that a build against another BLAS links and leaves it alone.
extern "C" void openblas_set_num_threads(int threads) __attribute__((weak));
extern "C" int openblas_get_num_threads() __attribute__((weak));

namespace smnet::torch_io {

void SetCpuThreads(int threads) {
  if (threads <= 0) return;
  at::set_num_threads(threads);
  if (openblas_set_num_threads != nullptr) openblas_set_num_threads(threads);
}

int BlasThreads() {
  return openblas_get_num_threads != nullptr ? openblas_get_num_threads() : -1;
}

}  // namespace smnet::torch_io
