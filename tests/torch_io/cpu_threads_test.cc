// SetCpuThreads sizes LibTorch's intra-op pool and OpenBLAS's together, and 0 leaves both as they are.
#include "server/torch_io/cpu_threads.h"

#include <ATen/Parallel.h>
#include <gtest/gtest.h>

namespace smnet::torch_io {
namespace {

TEST(CpuThreads, SizesLibTorchsAndOpenBlassPoolsTogether) {
  for (int threads : {1, 3}) {
    SetCpuThreads(threads);
    EXPECT_EQ(at::get_num_threads(), threads);
    // The project's install script installs OpenBLAS (libopenblas0-pthread), which LibTorch calls.
    ASSERT_NE(BlasThreads(), -1) << "this build does not run on OpenBLAS";
    EXPECT_EQ(BlasThreads(), threads);
  }
  SetCpuThreads(0);  // leaves the 3 set last
  EXPECT_EQ(at::get_num_threads(), 3);
  EXPECT_EQ(BlasThreads(), 3);
}

}  // namespace
}  // namespace smnet::torch_io
