#include "server/detect/dense_kernels.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace smnet::detect {
namespace {

std::vector<float> Random(size_t n, std::mt19937_64* rng, float lo = -1.0f, float hi = 1.0f) {
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (float& x : v) x = u(*rng);
  return v;
}

// A convolution with bias and batch norm, its shape chosen to need row and channel padding.
struct Conv {
  int out = 37, in = 19;
  std::vector<float> weight, bias;
  BatchNormParams bn;
};

Conv RandomConv(int out, int in, std::mt19937_64* rng) {
  Conv conv;
  conv.out = out;
  conv.in = in;
  conv.weight = Random(static_cast<size_t>(out) * in, rng);
  conv.bias = Random(static_cast<size_t>(out), rng);
  conv.bn.gamma = Random(static_cast<size_t>(out), rng, 0.5f, 2.0f);
  conv.bn.beta = Random(static_cast<size_t>(out), rng);
  conv.bn.mean = Random(static_cast<size_t>(out), rng);
  conv.bn.var = Random(static_cast<size_t>(out), rng, 0.1f, 3.0f);
  return conv;
}

// relu(batch_norm(W x + b)) of one input row, in double, straight from the definitions.
std::vector<double> Reference(const Conv& conv, const float* x) {
  std::vector<double> y(static_cast<size_t>(conv.out));
  for (int o = 0; o < conv.out; ++o) {
    double v = conv.bias[static_cast<size_t>(o)];
    for (int c = 0; c < conv.in; ++c)
      v += static_cast<double>(conv.weight[static_cast<size_t>(o * conv.in + c)]) * x[c];
    v = conv.bn.gamma[static_cast<size_t>(o)] * (v - conv.bn.mean[static_cast<size_t>(o)]) /
            std::sqrt(static_cast<double>(conv.bn.var[static_cast<size_t>(o)]) + conv.bn.eps) +
        conv.bn.beta[static_cast<size_t>(o)];
    y[static_cast<size_t>(o)] = std::max(v, 0.0);
  }
  return y;
}

TEST(DenseKernels, FoldedLayerMatchesConvolutionBatchNormAndReluOnEveryKernel) {
  std::mt19937_64 rng(7);
  const Conv conv = RandomConv(37, 19, &rng);
  const int in_width = 21, rows = 29;  // padded inputs; 29 rows leave tails after blocks of 6 and of 12
  const DenseLayer layer =
      MakeDenseLayer(conv.weight.data(), conv.out, conv.in, in_width, conv.bias.data(), &conv.bn, true);
  ASSERT_EQ(layer.out_width, 64);
  std::vector<float> in = Random(static_cast<size_t>(rows) * in_width, &rng);
  // What lies in the padding columns must not matter.
  for (int r = 0; r < rows; ++r)
    in[static_cast<size_t>(r * in_width + 19)] = in[static_cast<size_t>(r * in_width + 20)] = 1e6f;
  for (const DenseKernel kernel : SupportedDenseKernels()) {
    std::vector<float> out(static_cast<size_t>(rows) * layer.out_width, -1.0f);
    ApplyDense(layer, in.data(), rows, out.data(), kernel);
    for (int r = 0; r < rows; ++r) {
      const std::vector<double> expected = Reference(conv, in.data() + static_cast<size_t>(r) * in_width);
      for (int o = 0; o < layer.out_width; ++o) {
        const double want = o < conv.out ? expected[static_cast<size_t>(o)] : 0.0;
        ASSERT_NEAR(out[static_cast<size_t>(r * layer.out_width + o)], want, 1e-4)
            << "kernel " << static_cast<int>(kernel) << " row " << r << " output " << o;
      }
    }
  }
}

TEST(DenseKernels, LayerWithoutBatchNormOrReluKeepsNegativeOutputs) {
  std::mt19937_64 rng(8);
  const std::vector<float> weight = Random(16 * 5, &rng), bias = Random(16, &rng);
  const DenseLayer layer = MakeDenseLayer(weight.data(), 16, 5, 5, bias.data(), nullptr, false);
  const std::vector<float> in = Random(5, &rng);
  std::vector<float> out(static_cast<size_t>(layer.out_width));
  ApplyDense(layer, in.data(), 1, out.data());
  int negative = 0;
  for (int o = 0; o < 16; ++o) {
    double want = bias[static_cast<size_t>(o)];
    for (int c = 0; c < 5; ++c)
      want += static_cast<double>(weight[static_cast<size_t>(o * 5 + c)]) * in[static_cast<size_t>(c)];
    EXPECT_NEAR(out[static_cast<size_t>(o)], want, 1e-5);
    negative += out[static_cast<size_t>(o)] < 0.0f;
  }
  EXPECT_GT(negative, 0);
}

TEST(DenseKernels, MlpMaxPoolEqualsTheMaxOfTheMlpOverEachGroup) {
  std::mt19937_64 rng(9);
  const Conv a = RandomConv(32, 7, &rng), b = RandomConv(40, 32, &rng);
  std::vector<DenseLayer> mlp;
  mlp.push_back(MakeDenseLayer(a.weight.data(), a.out, a.in, a.in, a.bias.data(), &a.bn, true));
  mlp.push_back(MakeDenseLayer(b.weight.data(), b.out, b.in, mlp.back().out_width, b.bias.data(), &b.bn, true));
  const int groups = 70, group_size = 20;  // 51 groups per block of 1024 rows: two blocks, the second partial
  const std::vector<float> in = Random(static_cast<size_t>(groups) * group_size * a.in, &rng);
  const std::vector<float> all = ApplyMlp(mlp, in.data(), groups * group_size);
  std::vector<float> pooled(static_cast<size_t>(groups) * mlp.back().out_width);
  int gathered = 0;
  ApplyMlpMaxPool(
      mlp, groups, group_size,
      [&](int first, int count, float* rows) {
        gathered += count;
        std::copy_n(in.data() + static_cast<size_t>(first) * group_size * a.in,
                    static_cast<size_t>(count) * group_size * a.in, rows);
      },
      pooled.data());
  EXPECT_EQ(gathered, groups);
  const int width = mlp.back().out_width;
  for (int g = 0; g < groups; ++g) {
    for (int o = 0; o < width; ++o) {
      float want = 0.0f;
      for (int k = 0; k < group_size; ++k)
        want = std::max(want, all[static_cast<size_t>((g * group_size + k) * width + o)]);
      ASSERT_EQ(pooled[static_cast<size_t>(g * width + o)], want) << "group " << g << " output " << o;
    }
  }
}

}  // namespace
}  // namespace smnet::detect
