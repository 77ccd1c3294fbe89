// Fused CPU kernels for the 1x1 convolutions of PointNet++ and VoteNet at inference: each layer is a dense
// layer with batch norm folded into its weights, run over rows of points in a point-major layout (one row
// of channels per point, contiguous), with the max pool over each group of neighbours fused in. Torch-free.
//
// Layout: a layer reads rows of `in_width` floats and writes rows of `out_width` floats, where out_width
// is out_channels rounded up to a multiple of kDenseLanes; the padding channels are exactly zero, and a
// following layer built with in_width = that padded width ignores them (zero weights).
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

namespace smnet::detect {

// Output rows are padded to a multiple of this many floats (two AVX-512 or four AVX2 registers).
constexpr int kDenseLanes = 32;

// The kernels ApplyDense can run: portable C++, AVX2 + FMA (6 rows x 16 outputs in registers), AVX-512
// (12 rows x 32 outputs). On the development machine they reach about 110 and 205 GFLOP/s on one core.
enum class DenseKernel { kPortable, kAvx2, kAvx512 };

// The kernels this CPU runs, slowest first; ApplyDense uses the last.
const std::vector<DenseKernel>& SupportedDenseKernels();

// A tensor of a model file, flattened row-major, with its shape: what lean engines build their layers from.
struct NamedTensor {
  std::vector<int64_t> shape;
  std::vector<float> values;
};
// A model's tensors by module name ("sa1.mlp.layers.0.weight").
using NamedTensors = std::map<std::string, NamedTensor>;

// The tensor `name` of `count` values; InputError "ENGINE: ..." naming a missing tensor or a wrong size.
const NamedTensor& FindTensor(const NamedTensors& tensors, const std::string& name, size_t count,
                              const std::string& engine);

// Eval-mode batch norm of one layer's outputs: y = gamma (x - mean) / sqrt(var + eps) + beta.
struct BatchNormParams {
  std::vector<float> gamma, beta, mean, var;
  double eps = 1e-5;
};

// One dense layer, out = relu?(W in + b), weights stored [in_width][out_width] (input-major) so that
// a block of outputs is one contiguous load per input channel.
struct DenseLayer {
  int in_width = 0;      // floats per input row (real inputs first, then zero-weighted padding)
  int out_channels = 0;  // real outputs
  int out_width = 0;     // floats per output row, out_channels rounded up to kDenseLanes
  bool relu = false;
  std::vector<float> weight;  // [in_width][out_width]
  std::vector<float> bias;    // [out_width]
};

// A layer from a convolution's weights `weight` [out_channels][in_channels] (row-major), its bias (null
// for none) and its batch norm (null for none), folded. in_width >= in_channels.
DenseLayer MakeDenseLayer(const float* weight, int out_channels, int in_channels, int in_width, const float* bias,
                          const BatchNormParams* batch_norm, bool relu);

// Rows rounded up to kDenseLanes: the row width of a layer input with `channels` real channels.
int PaddedWidth(int channels);

// out[rows][layer.out_width] = layer(in[rows][layer.in_width]) with the CPU's fastest kernel, or with
// `kernel` (one of SupportedDenseKernels(), for tests and benchmarks).
void ApplyDense(const DenseLayer& layer, const float* in, int rows, float* out);
void ApplyDense(const DenseLayer& layer, const float* in, int rows, float* out, DenseKernel kernel);

// The layers in order over in[rows][layers.front().in_width]; returns rows x layers.back().out_width.
std::vector<float> ApplyMlp(const std::vector<DenseLayer>& layers, const float* in, int rows);

// Writes the input rows of groups [first, first + count): count * group_size rows of in_width floats.
using FillGroupRows = std::function<void(int first, int count, float* rows)>;

// The layers over each of `groups` groups of `group_size` rows, then the max over each group's rows:
// out[groups][layers.back().out_width]. Gathers and runs blocks of groups so that the temporaries stay in
// cache. The per-group max is PointNet's symmetric function.
void ApplyMlpMaxPool(const std::vector<DenseLayer>& layers, int groups, int group_size, const FillGroupRows& gather,
                     float* out);

}  // namespace smnet::detect
