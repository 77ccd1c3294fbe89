// The CPU threads LibTorch computes with: its intra-op pool, and the pool of the OpenBLAS its matrix
// products call, which torch::set_num_threads does not size (OpenBLAS starts one thread per core).
#pragma once

namespace smnet::torch_io {

// Sizes both pools to `threads` for the whole process; 0 leaves them as they are (every core by default).
void SetCpuThreads(int threads);

// OpenBLAS's pool size, or -1 when the process does not run on OpenBLAS.
int BlasThreads();

}  // namespace smnet::torch_io
