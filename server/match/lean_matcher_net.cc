#include "server/match/lean_matcher_net.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "common/error.h"

namespace smnet::match {
namespace {

// Names the engine in the errors of a model file that does not fit.
constexpr const char* kEngine = "lean matcher";

using detect::DenseLayer;
using detect::NamedTensor;
using detect::NamedTensors;

// Pairs of the attention MLP per block: 384 rows of 256 floats stay within the L2 cache.
constexpr int kPairBlock = 384;

// Linear layers "PREFIX.{2k}" of `widths` from `in` channels over rows of `in_width` floats, ReLU after
// every layer but the last, as matcher_nets.cc's Mlp builds them.
std::vector<DenseLayer> ReadMlp(const NamedTensors& tensors, const std::string& prefix, int in, int in_width,
                                const std::vector<int>& widths, size_t first = 0) {
  std::vector<DenseLayer> layers;
  for (size_t k = first; k < widths.size(); ++k) {
    const int from = k == 0 ? in : widths[k - 1];
    const std::string name = prefix + "." + std::to_string(2 * k);
    const NamedTensor& w =
        detect::FindTensor(tensors, name + ".weight", static_cast<size_t>(widths[k]) * from, kEngine);
    const NamedTensor& b = detect::FindTensor(tensors, name + ".bias", static_cast<size_t>(widths[k]), kEngine);
    layers.push_back(detect::MakeDenseLayer(w.values.data(), widths[k], from, in_width, b.values.data(), nullptr,
                                            k + 1 < widths.size()));
    in_width = layers.back().out_width;
  }
  return layers;
}

}  // namespace

LeanMatcherNet::LeanMatcherNet(const MatcherNetOptions& options, const NamedTensors& tensors) : options_(options) {
  options_.Check();
  const int dim = options_.descriptor_dim, d = options_.projection_dim;
  const NamedTensor& pw = detect::FindTensor(tensors, "projection.weight", static_cast<size_t>(d) * dim, kEngine);
  const NamedTensor& pb = detect::FindTensor(tensors, "projection.bias", static_cast<size_t>(d), kEngine);
  projection_ = detect::MakeDenseLayer(pw.values.data(), d, dim, dim, pb.values.data(), nullptr, false);
  dustbin_score_ = detect::FindTensor(tensors, "dustbin_score", 1, kEngine).values[0];
  if (options_.kind != "smnet") return;

  // The first attention layer over [h_i; h_j] is W_own h_i + W_other h_j + b: two layers over the objects.
  const std::vector<int>& widths = options_.attention_mlp;
  const int w1 = widths[0];
  const NamedTensor& aw = detect::FindTensor(tensors, "attention.0.weight", static_cast<size_t>(w1) * 2 * d, kEngine);
  const NamedTensor& ab = detect::FindTensor(tensors, "attention.0.bias", static_cast<size_t>(w1), kEngine);
  std::vector<float> own(static_cast<size_t>(w1) * d), other(own.size());
  for (int o = 0; o < w1; ++o) {
    const float* row = aw.values.data() + static_cast<size_t>(o) * 2 * d;
    std::copy_n(row, d, own.data() + static_cast<size_t>(o) * d);
    std::copy_n(row + d, d, other.data() + static_cast<size_t>(o) * d);
  }
  const int h_width = projection_.out_width;
  attention_own_ = detect::MakeDenseLayer(own.data(), w1, d, h_width, ab.values.data(), nullptr, false);
  attention_other_ = detect::MakeDenseLayer(other.data(), w1, d, h_width, nullptr, nullptr, false);
  attention_rest_ = ReadMlp(tensors, "attention", 2 * d, attention_own_.out_width, widths, 1);
  dustbin_ = ReadMlp(tensors, "dustbin", 2 * d, 2 * d, options_.dustbin_mlp);
}

LeanMatcherNet::Couplings LeanMatcherNet::Score(const float* descriptors_a, int m, const float* descriptors_b,
                                                int n) const {
  const int dim = options_.descriptor_dim, width = projection_.out_width, d = options_.projection_dim;
  // Both maps through the projection together.
  std::vector<float> input(static_cast<size_t>(m + n) * dim);
  std::copy_n(descriptors_a, static_cast<size_t>(m) * dim, input.data());
  std::copy_n(descriptors_b, static_cast<size_t>(n) * dim, input.data() + static_cast<size_t>(m) * dim);
  std::vector<float> h(static_cast<size_t>(m + n) * width);
  if (m + n > 0) detect::ApplyDense(projection_, input.data(), m + n, h.data());
  using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::Map<const RowMajor, 0, Eigen::OuterStride<>> all(h.data(), m + n, d, Eigen::OuterStride<>(width));
  Couplings out;
  out.scores = (all.topRows(m) * all.bottomRows(n).transpose()).cast<double>();
  out.corner = dustbin_score_;
  if (options_.kind == "smnet") {
    const Eigen::VectorXd z = AttentionDustbins(h, m, n);
    out.dustbin_a = z.head(m);
    out.dustbin_b = z.tail(n);
  } else {
    out.dustbin_a = Eigen::VectorXd::Constant(m, dustbin_score_);
    out.dustbin_b = Eigen::VectorXd::Constant(n, dustbin_score_);
  }
  return out;
}

Eigen::VectorXd LeanMatcherNet::AttentionDustbins(const std::vector<float>& h, int m, int n) const {
  const int total = m + n, width = projection_.out_width, d = options_.projection_dim;
  const int w1 = attention_own_.out_width;  // padded: the rest's first layer reads rows of this width
  std::vector<float> own(static_cast<size_t>(total) * w1), other(own.size());
  if (total > 0) {
    detect::ApplyDense(attention_own_, h.data(), total, own.data());
    detect::ApplyDense(attention_other_, h.data(), total, other.data());
  }
  // The attention logit of every pair (i, j), i of either map and j of the other, in i-major order, from
  // blocks of kPairBlock pairs that may span several i.
  const auto other_of = [&](int i) { return i < m ? std::pair<int, int>{m, n} : std::pair<int, int>{0, m}; };
  const size_t num_pairs = 2 * static_cast<size_t>(m) * n;
  std::vector<float> logits(num_pairs);
  std::vector<float> pairs(static_cast<size_t>(kPairBlock) * w1);
  const bool relu_first = !attention_rest_.empty();
  int i = 0, j = 0;  // the next pair
  for (size_t p0 = 0; p0 < num_pairs; p0 += kPairBlock) {
    const int count = static_cast<int>(std::min<size_t>(kPairBlock, num_pairs - p0));
    for (int k = 0; k < count; ++k) {
      while (j >= other_of(i).second) {
        ++i;
        j = 0;
      }
      const float* own_i = own.data() + static_cast<size_t>(i) * w1;
      const float* other_j = other.data() + static_cast<size_t>(other_of(i).first + j) * w1;
      float* x = pairs.data() + static_cast<size_t>(k) * w1;
      for (int c = 0; c < w1; ++c) x[c] = relu_first ? std::max(own_i[c] + other_j[c], 0.0f) : own_i[c] + other_j[c];
      ++j;
    }
    if (relu_first) {
      const std::vector<float> y = detect::ApplyMlp(attention_rest_, pairs.data(), count);
      const int yw = attention_rest_.back().out_width;
      for (int k = 0; k < count; ++k) logits[p0 + static_cast<size_t>(k)] = y[static_cast<size_t>(k) * yw];
    } else {
      for (int k = 0; k < count; ++k) logits[p0 + static_cast<size_t>(k)] = pairs[static_cast<size_t>(k) * w1];
    }
  }
  // Rows of the dustbin MLP: [h_i; a_i], a_i = softmax over the other map's j (in double) of the logits, times
  // h_j; per map, its [rows][cols] softmax weights times the other map's h [cols][width] on the dense kernels.
  const int dustbin_width = dustbin_.front().in_width;
  std::vector<float> rows(static_cast<size_t>(total) * dustbin_width, 0.0f);
  for (int r = 0; r < total; ++r) {
    std::copy_n(h.data() + static_cast<size_t>(r) * width, d, rows.data() + static_cast<size_t>(r) * dustbin_width);
  }
  // Map A's objects attend over B's, then B's over A's; `logits` holds A's m x n, then B's n x m.
  struct Side {
    size_t first, count, other_first, cols, logits_at;
  };
  const size_t um = static_cast<size_t>(m), un = static_cast<size_t>(n);
  std::vector<double> weight;
  for (const Side& side : {Side{0, um, um, un, 0}, Side{um, un, 0, um, um * un}}) {
    if (side.count == 0 || side.cols == 0) continue;  // nothing to attend to: a_i = 0
    const size_t cols = side.cols;
    detect::DenseLayer mean;  // weights: the other map's h, one input per object
    mean.in_width = detect::PaddedWidth(static_cast<int>(cols));
    mean.out_channels = d;
    mean.out_width = width;
    mean.weight.assign(static_cast<size_t>(mean.in_width) * width, 0.0f);
    std::copy_n(h.data() + side.other_first * width, cols * width, mean.weight.data());
    mean.bias.assign(static_cast<size_t>(width), 0.0f);
    std::vector<float> softmax(side.count * mean.in_width, 0.0f);
    weight.resize(cols);
    for (size_t k = 0; k < side.count; ++k) {
      const float* logit = logits.data() + side.logits_at + k * cols;
      const double top = *std::max_element(logit, logit + cols);
      double sum = 0.0;
      for (size_t c = 0; c < cols; ++c) sum += weight[c] = std::exp(logit[c] - top);
      for (size_t c = 0; c < cols; ++c) softmax[k * mean.in_width + c] = static_cast<float>(weight[c] / sum);
    }
    std::vector<float> means(side.count * width);
    detect::ApplyDense(mean, softmax.data(), static_cast<int>(side.count), means.data());
    for (size_t k = 0; k < side.count; ++k) {
      std::copy_n(means.data() + k * width, d, rows.data() + (side.first + k) * dustbin_width + d);
    }
  }
  Eigen::VectorXd z(total);
  if (total == 0) return z;
  const std::vector<float> scores = detect::ApplyMlp(dustbin_, rows.data(), total);
  const int zw = dustbin_.back().out_width;
  for (int i = 0; i < total; ++i) z(i) = scores[static_cast<size_t>(i) * zw];
  return z;
}

}  // namespace smnet::match
