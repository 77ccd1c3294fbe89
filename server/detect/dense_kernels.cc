#include "server/detect/dense_kernels.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "common/error.h"

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define SMNET_DENSE_X86 1
#endif

namespace smnet::detect {
namespace {

// Rows of a group block of ApplyMlpMaxPool: about 1 MiB of the widest temporary at 256 channels.
constexpr int kBlockRows = 1024;

// One output row at a time, skipping zero inputs (ReLU outputs are often zero).
void DensePortable(const DenseLayer& layer, const float* in, int rows, float* out) {
  const int width = layer.out_width;
  for (int r = 0; r < rows; ++r) {
    const float* x = in + static_cast<size_t>(r) * layer.in_width;
    float* y = out + static_cast<size_t>(r) * width;
    std::copy(layer.bias.begin(), layer.bias.end(), y);
    for (int c = 0; c < layer.in_width; ++c) {
      const float v = x[c];
      if (v == 0.0f) continue;
      const float* w = layer.weight.data() + static_cast<size_t>(c) * width;
      for (int j = 0; j < width; ++j) y[j] += v * w[j];
    }
    if (layer.relu) {
      for (int j = 0; j < width; ++j) y[j] = std::max(y[j], 0.0f);
    }
  }
}

#ifdef SMNET_DENSE_X86
// R rows by 16 outputs starting at j0, accumulated in 2 R registers over all inputs.
template <int R>
__attribute__((target("avx2,fma"))) inline void DenseBlockAvx2(const DenseLayer& layer, const float* x, int j0,
                                                               float* y) {
  const int in_width = layer.in_width, width = layer.out_width;
  const float* weight = layer.weight.data() + j0;
  __m256 lo[R], hi[R];
  const __m256 b0 = _mm256_loadu_ps(layer.bias.data() + j0), b1 = _mm256_loadu_ps(layer.bias.data() + j0 + 8);
  for (int i = 0; i < R; ++i) {
    lo[i] = b0;
    hi[i] = b1;
  }
  for (int c = 0; c < in_width; ++c) {
    const float* w = weight + static_cast<size_t>(c) * width;
    const __m256 w0 = _mm256_loadu_ps(w), w1 = _mm256_loadu_ps(w + 8);
    for (int i = 0; i < R; ++i) {
      const __m256 v = _mm256_broadcast_ss(x + static_cast<size_t>(i) * in_width + c);
      lo[i] = _mm256_fmadd_ps(v, w0, lo[i]);
      hi[i] = _mm256_fmadd_ps(v, w1, hi[i]);
    }
  }
  const __m256 zero = _mm256_setzero_ps();
  for (int i = 0; i < R; ++i) {
    if (layer.relu) {
      lo[i] = _mm256_max_ps(lo[i], zero);
      hi[i] = _mm256_max_ps(hi[i], zero);
    }
    _mm256_storeu_ps(y + static_cast<size_t>(i) * width + j0, lo[i]);
    _mm256_storeu_ps(y + static_cast<size_t>(i) * width + j0 + 8, hi[i]);
  }
}

// DenseBlockAvx2<rows> for 1 <= rows <= R: a block's last rows run in one block of their count.
template <int R>
__attribute__((target("avx2,fma"))) inline void DenseRowsAvx2(int rows, const DenseLayer& layer, const float* x, int j0,
                                                              float* y) {
  if constexpr (R > 1) {
    if (rows < R) return DenseRowsAvx2<R - 1>(rows, layer, x, j0, y);
  }
  DenseBlockAvx2<R>(layer, x, j0, y);
}

// Six rows at a time (12 accumulators, 2 weight registers, 1 broadcast: 15 of the 16 AVX2 registers), the
// last rows in one block of their count.
__attribute__((target("avx2,fma"))) void DenseAvx2(const DenseLayer& layer, const float* in, int rows, float* out) {
  constexpr int kRows = 6;
  for (int r = 0; r < rows; r += kRows) {
    const float* x = in + static_cast<size_t>(r) * layer.in_width;
    float* y = out + static_cast<size_t>(r) * layer.out_width;
    for (int j0 = 0; j0 < layer.out_width; j0 += 16) {
      DenseRowsAvx2<kRows>(std::min(kRows, rows - r), layer, x, j0, y);
    }
  }
}

// R rows by 32 outputs starting at j0, accumulated in 2 R registers over all inputs.
template <int R>
__attribute__((target("avx512f"))) inline void DenseBlockAvx512(const DenseLayer& layer, const float* x, int j0,
                                                                float* y) {
  const int in_width = layer.in_width, width = layer.out_width;
  const float* weight = layer.weight.data() + j0;
  __m512 lo[R], hi[R];
  const __m512 b0 = _mm512_loadu_ps(layer.bias.data() + j0), b1 = _mm512_loadu_ps(layer.bias.data() + j0 + 16);
  for (int i = 0; i < R; ++i) {
    lo[i] = b0;
    hi[i] = b1;
  }
  for (int c = 0; c < in_width; ++c) {
    const float* w = weight + static_cast<size_t>(c) * width;
    const __m512 w0 = _mm512_loadu_ps(w), w1 = _mm512_loadu_ps(w + 16);
    for (int i = 0; i < R; ++i) {
      const __m512 v = _mm512_set1_ps(x[static_cast<size_t>(i) * in_width + c]);
      lo[i] = _mm512_fmadd_ps(v, w0, lo[i]);
      hi[i] = _mm512_fmadd_ps(v, w1, hi[i]);
    }
  }
  const __m512 zero = _mm512_setzero_ps();
  for (int i = 0; i < R; ++i) {
    if (layer.relu) {
      lo[i] = _mm512_max_ps(lo[i], zero);
      hi[i] = _mm512_max_ps(hi[i], zero);
    }
    _mm512_storeu_ps(y + static_cast<size_t>(i) * width + j0, lo[i]);
    _mm512_storeu_ps(y + static_cast<size_t>(i) * width + j0 + 16, hi[i]);
  }
}

// DenseBlockAvx512<rows> for 1 <= rows <= R.
template <int R>
__attribute__((target("avx512f"))) inline void DenseRowsAvx512(int rows, const DenseLayer& layer, const float* x,
                                                               int j0, float* y) {
  if constexpr (R > 1) {
    if (rows < R) return DenseRowsAvx512<R - 1>(rows, layer, x, j0, y);
  }
  DenseBlockAvx512<R>(layer, x, j0, y);
}

// Twelve rows at a time (24 accumulators, 2 weight registers, 1 broadcast of the 32 AVX-512 registers), the
// last rows in one block of their count.
__attribute__((target("avx512f"))) void DenseAvx512(const DenseLayer& layer, const float* in, int rows, float* out) {
  constexpr int kRows = 12;
  for (int r = 0; r < rows; r += kRows) {
    const float* x = in + static_cast<size_t>(r) * layer.in_width;
    float* y = out + static_cast<size_t>(r) * layer.out_width;
    for (int j0 = 0; j0 < layer.out_width; j0 += 32) {
      DenseRowsAvx512<kRows>(std::min(kRows, rows - r), layer, x, j0, y);
    }
  }
}
#endif

}  // namespace

const std::vector<DenseKernel>& SupportedDenseKernels() {
  static const std::vector<DenseKernel> kernels = [] {
    std::vector<DenseKernel> supported = {DenseKernel::kPortable};
#ifdef SMNET_DENSE_X86
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) supported.push_back(DenseKernel::kAvx2);
    if (__builtin_cpu_supports("avx512f")) supported.push_back(DenseKernel::kAvx512);
#endif
    return supported;
  }();
  return kernels;
}

const NamedTensor& FindTensor(const NamedTensors& tensors, const std::string& name, size_t count,
                              const std::string& engine) {
  const auto it = tensors.find(name);
  if (it == tensors.end()) throw InputError(engine + ": the model has no tensor '" + name + "'");
  if (it->second.values.size() != count) {
    throw InputError(engine + ": tensor '" + name + "' has " + std::to_string(it->second.values.size()) +
                     " values, its options need " + std::to_string(count));
  }
  return it->second;
}

int PaddedWidth(int channels) {
  return (channels + kDenseLanes - 1) / kDenseLanes * kDenseLanes;
}

DenseLayer MakeDenseLayer(const float* weight, int out_channels, int in_channels, int in_width, const float* bias,
                          const BatchNormParams* batch_norm, bool relu) {
  SMNET_CHECK(out_channels > 0 && in_channels > 0 && in_width >= in_channels);
  DenseLayer layer;
  layer.in_width = in_width;
  layer.out_channels = out_channels;
  layer.out_width = PaddedWidth(out_channels);
  layer.relu = relu;
  layer.weight.assign(static_cast<size_t>(in_width) * layer.out_width, 0.0f);
  layer.bias.assign(static_cast<size_t>(layer.out_width), 0.0f);
  for (int o = 0; o < out_channels; ++o) {
    // Folding y = s (W x + b - mean) + beta with s = gamma / sqrt(var + eps), in double.
    double scale = 1.0, shift = bias != nullptr ? bias[o] : 0.0;
    if (batch_norm != nullptr) {
      SMNET_CHECK(static_cast<int>(batch_norm->gamma.size()) == out_channels);
      scale = batch_norm->gamma[o] / std::sqrt(static_cast<double>(batch_norm->var[o]) + batch_norm->eps);
      shift = scale * (shift - batch_norm->mean[o]) + batch_norm->beta[o];
    }
    layer.bias[static_cast<size_t>(o)] = static_cast<float>(shift);
    for (int c = 0; c < in_channels; ++c) {
      layer.weight[static_cast<size_t>(c) * layer.out_width + o] =
          static_cast<float>(scale * weight[static_cast<size_t>(o) * in_channels + c]);
    }
  }
  return layer;
}

void ApplyDense(const DenseLayer& layer, const float* in, int rows, float* out) {
  ApplyDense(layer, in, rows, out, SupportedDenseKernels().back());
}

void ApplyDense(const DenseLayer& layer, const float* in, int rows, float* out, DenseKernel kernel) {
  switch (kernel) {
#ifdef SMNET_DENSE_X86
    case DenseKernel::kAvx2:
      DenseAvx2(layer, in, rows, out);
      return;
    case DenseKernel::kAvx512:
      DenseAvx512(layer, in, rows, out);
      return;
#else
    case DenseKernel::kAvx2:
    case DenseKernel::kAvx512:
      break;
#endif
    case DenseKernel::kPortable:
      DensePortable(layer, in, rows, out);
      return;
  }
  throw Error("ApplyDense: this CPU or build has no such kernel");
}

std::vector<float> ApplyMlp(const std::vector<DenseLayer>& layers, const float* in, int rows) {
  SMNET_CHECK(!layers.empty());
  // Intermediate results in per-thread buffers that keep their pages between calls.
  thread_local std::vector<float> x, y;
  const float* from = in;
  for (size_t i = 0; i + 1 < layers.size(); ++i) {
    const size_t need = static_cast<size_t>(rows) * layers[i].out_width;
    if (y.size() < need) y.resize(need);
    ApplyDense(layers[i], from, rows, y.data());
    x.swap(y);
    from = x.data();
  }
  std::vector<float> out(static_cast<size_t>(rows) * layers.back().out_width);
  ApplyDense(layers.back(), from, rows, out.data());
  return out;
}

void ApplyMlpMaxPool(const std::vector<DenseLayer>& layers, int groups, int group_size, const FillGroupRows& gather,
                     float* out) {
  SMNET_CHECK(!layers.empty() && group_size > 0);
  size_t widest = static_cast<size_t>(layers.front().in_width);
  for (const DenseLayer& layer : layers) widest = std::max(widest, static_cast<size_t>(layer.out_width));
  const int block = std::max(1, kBlockRows / group_size);
  // Per-thread buffers that keep their pages between calls (fresh pages cost more than the layers).
  thread_local std::vector<float> x, y;
  const size_t need = static_cast<size_t>(block) * group_size * widest;
  if (x.size() < need) x.resize(need);
  if (y.size() < need) y.resize(need);
  const int width = layers.back().out_width;
  for (int g0 = 0; g0 < groups; g0 += block) {
    const int count = std::min(block, groups - g0);
    const int rows = count * group_size;
    gather(g0, count, x.data());
    const float* from = x.data();
    for (const DenseLayer& layer : layers) {
      ApplyDense(layer, from, rows, y.data());
      x.swap(y);
      from = x.data();
    }
    for (int g = 0; g < count; ++g) {
      float* pooled = out + static_cast<size_t>(g0 + g) * width;
      const float* rows_of_group = x.data() + static_cast<size_t>(g) * group_size * width;
      std::copy(rows_of_group, rows_of_group + width, pooled);
      for (int k = 1; k < group_size; ++k) {
        const float* row = rows_of_group + static_cast<size_t>(k) * width;
        for (int j = 0; j < width; ++j) pooled[j] = std::max(pooled[j], row[j]);
      }
    }
  }
}

}  // namespace smnet::detect
