#include "server/detect/lean_votenet.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "common/error.h"
#include "server/detect/pointnet_ops.h"

namespace smnet::detect {
namespace {

// Names the engine in the errors of a model file that does not fit.
constexpr const char* kEngine = "lean detector";

BatchNormParams ReadBatchNorm(const NamedTensors& tensors, const std::string& prefix, int channels) {
  const size_t n = static_cast<size_t>(channels);
  BatchNormParams bn;
  bn.gamma = FindTensor(tensors, prefix + ".weight", n, kEngine).values;
  bn.beta = FindTensor(tensors, prefix + ".bias", n, kEngine).values;
  bn.mean = FindTensor(tensors, prefix + ".running_mean", n, kEngine).values;
  bn.var = FindTensor(tensors, prefix + ".running_var", n, kEngine).values;
  return bn;  // eps: LibTorch's default, which VoteNetImpl's batch norms use
}

// A SharedMlp2d ("PREFIX.layers.{3i}" convolution, "PREFIX.layers.{3i+1}" batch norm, ReLU) over rows whose
// first in_channels of in_width floats are real.
std::vector<DenseLayer> ReadSharedMlp(const NamedTensors& tensors, const std::string& prefix, int in_channels,
                                      int in_width, const std::vector<int>& widths) {
  std::vector<DenseLayer> layers;
  for (size_t i = 0; i < widths.size(); ++i) {
    const std::string conv = prefix + ".layers." + std::to_string(3 * i);
    const std::string norm = prefix + ".layers." + std::to_string(3 * i + 1);
    const NamedTensor& w = FindTensor(tensors, conv + ".weight", static_cast<size_t>(widths[i]) * in_channels, kEngine);
    const BatchNormParams bn = ReadBatchNorm(tensors, norm, widths[i]);
    layers.push_back(MakeDenseLayer(w.values.data(), widths[i], in_channels, in_width, nullptr, &bn, true));
    in_channels = widths[i];
    in_width = layers.back().out_width;
  }
  return layers;
}

// A Conv1d with bias ("PREFIX.weight", "PREFIX.bias"), optionally followed by the batch norm `norm` and ReLU.
DenseLayer ReadConv1d(const NamedTensors& tensors, const std::string& prefix, int out_channels, int in_channels,
                      int in_width, const std::string& norm) {
  const NamedTensor& w =
      FindTensor(tensors, prefix + ".weight", static_cast<size_t>(out_channels) * in_channels, kEngine);
  const NamedTensor& b = FindTensor(tensors, prefix + ".bias", static_cast<size_t>(out_channels), kEngine);
  if (norm.empty())
    return MakeDenseLayer(w.values.data(), out_channels, in_channels, in_width, b.values.data(), nullptr, false);
  const BatchNormParams bn = ReadBatchNorm(tensors, norm, out_channels);
  return MakeDenseLayer(w.values.data(), out_channels, in_channels, in_width, b.values.data(), &bn, true);
}

// The rows `indices` of xyz[][3].
std::vector<float> GatherPositions(const float* xyz, const std::vector<int32_t>& indices) {
  std::vector<float> out(indices.size() * 3);
  for (size_t i = 0; i < indices.size(); ++i) std::copy_n(xyz + 3 * static_cast<size_t>(indices[i]), 3, &out[3 * i]);
  return out;
}

// A set abstraction's grouping of xyz[n][3]: FPS centroids, their ball-query neighbours; returns the
// centroids' positions.
std::vector<float> Group(const SetAbstractionOptions& o, const float* xyz, int n, std::vector<int32_t>* centroids,
                         std::vector<int32_t>* grouped) {
  *centroids = FurthestPointSample(xyz, n, o.num_centroids);
  std::vector<float> centres = GatherPositions(xyz, *centroids);
  grouped->resize(static_cast<size_t>(o.num_centroids) * o.num_samples);
  BallQuery(xyz, n, centres.data(), o.num_centroids, static_cast<float>(o.radius), o.num_samples, grouped->data());
  return centres;
}

// The three nearest of known[m][3] to each of unknown[n][3] and their interpolation weights.
void Interpolation(const std::vector<float>& unknown, const std::vector<float>& known, std::vector<int32_t>* nearest,
                   std::vector<float>* weights) {
  const int n = static_cast<int>(unknown.size() / 3), m = static_cast<int>(known.size() / 3);
  nearest->resize(static_cast<size_t>(n) * 3);
  weights->resize(nearest->size());
  std::vector<float> dist2(nearest->size());
  ThreeNearest(unknown.data(), n, known.data(), m, nearest->data(), dist2.data());
  ThreeInterpolationWeights(dist2.data(), n, weights->data());
}

// The positions of a crop's points (points[n][7]), xyz[n][3].
std::vector<float> Positions(const float* points, int n) {
  std::vector<float> xyz(static_cast<size_t>(n) * 3);
  for (int i = 0; i < n; ++i) {
    std::copy_n(points + static_cast<size_t>(i) * kVoteNetInputColumns, 3, &xyz[3 * static_cast<size_t>(i)]);
  }
  return xyz;
}

// The last `channels` columns of a crop's points, [n][channels].
std::vector<float> Features(const float* points, int n, int channels) {
  std::vector<float> features(static_cast<size_t>(n) * channels);
  for (int i = 0; i < n; ++i) {
    std::copy_n(points + static_cast<size_t>(i + 1) * kVoteNetInputColumns - channels, channels,
                &features[static_cast<size_t>(i) * channels]);
  }
  return features;
}

}  // namespace

LeanVoteNet::LeanVoteNet(const VoteNetOptions& options, const NamedTensors& tensors) : options_(options) {
  options_.Check();
  // Features pass between layers in padded rows; widths that need no padding keep the concatenations simple.
  std::vector<int> passed = {options_.fp1_mlp.back(), options_.fp2_mlp.back()};
  for (const SetAbstractionOptions& o : options_.sa) passed.push_back(o.mlp.back());
  for (int width : passed) {
    if (width % kDenseLanes != 0) {
      throw InputError(
          "lean detector: feature widths of the set abstractions and feature propagations must be "
          "multiples of " +
          std::to_string(kDenseLanes) + ", got " + std::to_string(width) + " (use engine: torch)");
    }
  }
  int channels = options_.use_color ? 4 : 1;
  std::vector<int> sa_channels;
  for (size_t i = 0; i < options_.sa.size(); ++i) {
    const SetAbstractionOptions& o = options_.sa[i];
    sa_.push_back(
        {o, ReadSharedMlp(tensors, "sa" + std::to_string(i + 1) + ".mlp", 3 + channels, 3 + channels, o.mlp)});
    channels = o.mlp.back();
    sa_channels.push_back(channels);
  }
  fp1_ = ReadSharedMlp(tensors, "fp1.mlp", sa_channels[3] + sa_channels[2], sa_channels[3] + sa_channels[2],
                       options_.fp1_mlp);
  fp2_ = ReadSharedMlp(tensors, "fp2.mlp", options_.fp1_mlp.back() + sa_channels[1],
                       options_.fp1_mlp.back() + sa_channels[1], options_.fp2_mlp);
  const int f = options_.SeedFeatureDim();
  voting_.push_back(ReadConv1d(tensors, "voting.conv1", f, f, f, "voting.bn1"));
  voting_.push_back(ReadConv1d(tensors, "voting.conv2", f, f, voting_.back().out_width, "voting.bn2"));
  voting_.push_back(ReadConv1d(tensors, "voting.conv3", 3 + f, f, voting_.back().out_width, ""));
  aggregation_.options.num_centroids = options_.num_proposals;
  aggregation_.options.radius = options_.proposal_radius;
  aggregation_.options.num_samples = options_.proposal_num_samples;
  aggregation_.options.mlp = options_.proposal_mlp;
  aggregation_.options.normalize_xyz = true;
  aggregation_.mlp = ReadSharedMlp(tensors, "proposal.aggregation.mlp", 3 + f, 3 + f, options_.proposal_mlp);
  const int width = options_.proposal_mlp.back();
  proposal_.push_back(
      ReadConv1d(tensors, "proposal.conv1", width, width, aggregation_.mlp.back().out_width, "proposal.bn1"));
  proposal_.push_back(ReadConv1d(tensors, "proposal.conv2", width, width, proposal_.back().out_width, "proposal.bn2"));
  proposal_.push_back(ReadConv1d(tensors, "proposal.conv3", NumHeadOutputs(), width, proposal_.back().out_width, ""));
}

int LeanVoteNet::NumHeadOutputs() const {
  return 2 + 3 + 2 * options_.num_heading_bins + 4 * options_.NumClasses() + options_.NumClasses();
}

bool IsMirrorImage(const float* a, const float* b, int n) {
  // Each of x and y is negated or kept for every row alike, as the first row where it is not zero says.
  bool negated[2] = {false, false};
  for (int c = 0; c < 2; ++c) {
    for (int i = 0; i < n; ++i) {
      const size_t at = static_cast<size_t>(i) * kVoteNetInputColumns + c;
      if (a[at] != 0.0f) {
        negated[c] = b[at] != a[at];
        break;
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    const float* p = a + static_cast<size_t>(i) * kVoteNetInputColumns;
    const float* q = b + static_cast<size_t>(i) * kVoteNetInputColumns;
    for (int c = 0; c < 2; ++c) {
      if (q[c] != (negated[c] ? -p[c] : p[c])) return false;
    }
    for (int c = 2; c < kVoteNetInputColumns; ++c) {
      if (q[c] != p[c]) return false;
    }
  }
  return true;
}

LeanVoteNetGeometry LeanVoteNet::Geometry(const float* points, int n) const {
  SMNET_CHECK(n >= options_.sa[0].num_centroids);
  const std::vector<float> xyz = Positions(points, n);
  LeanVoteNetGeometry g;
  g.centroids.resize(sa_.size());
  g.grouped.resize(sa_.size());
  std::vector<std::vector<float>> centres(sa_.size());
  for (size_t l = 0; l < sa_.size(); ++l) {
    const std::vector<float>& in = l == 0 ? xyz : centres[l - 1];
    centres[l] = Group(sa_[l].options, in.data(), static_cast<int>(in.size() / 3), &g.centroids[l], &g.grouped[l]);
  }
  Interpolation(centres[2], centres[3], &g.fp1_nearest, &g.fp1_weights);
  Interpolation(centres[1], centres[2], &g.fp2_nearest, &g.fp2_weights);
  return g;
}

LeanVoteNet::SetAbstractionResult LeanVoteNet::RunSetAbstraction(const SetAbstraction& sa, const Grouping& grouping,
                                                                 const float* xyz, const float* features,
                                                                 int feature_width) const {
  const int m = sa.options.num_centroids, k = sa.options.num_samples;
  SetAbstractionResult out;
  out.xyz = GatherPositions(xyz, grouping.indices);
  const int in_width = sa.mlp.front().in_width;
  const float scale = sa.options.normalize_xyz ? static_cast<float>(sa.options.radius) : 1.0f;
  // A row per (centroid, neighbour): the neighbour's offset to its centroid (over the radius), then its features.
  const FillGroupRows gather = [&](int first, int count, float* rows) {
    for (int g = first; g < first + count; ++g) {
      const float* c = out.xyz.data() + 3 * static_cast<size_t>(g);
      for (int j = 0; j < k; ++j) {
        const int32_t p = grouping.grouped[static_cast<size_t>(g) * k + j];
        float* row = rows + (static_cast<size_t>(g - first) * k + j) * in_width;
        for (int a = 0; a < 3; ++a) row[a] = (xyz[3 * static_cast<size_t>(p) + a] - c[a]) / scale;
        std::copy_n(features + static_cast<size_t>(p) * feature_width, in_width - 3, row + 3);
      }
    }
  };
  out.features.resize(static_cast<size_t>(m) * sa.mlp.back().out_width);
  ApplyMlpMaxPool(sa.mlp, m, k, gather, out.features.data());
  return out;
}

std::vector<float> LeanVoteNet::RunFeaturePropagation(const std::vector<DenseLayer>& mlp, int n, const int32_t* nearest,
                                                      const float* weights, const float* skip, int skip_width,
                                                      const float* known, int known_width) const {
  // Rows of the interpolated known features, then the skip features, as VoteNet concatenates them.
  const int in_width = mlp.front().in_width;
  std::vector<float> rows(static_cast<size_t>(n) * in_width, 0.0f);
  for (int i = 0; i < n; ++i) {
    float* row = rows.data() + static_cast<size_t>(i) * in_width;
    for (int t = 0; t < 3; ++t) {
      const float w = weights[3 * static_cast<size_t>(i) + t];
      const float* f = known + static_cast<size_t>(nearest[3 * static_cast<size_t>(i) + t]) * known_width;
      for (int c = 0; c < known_width; ++c) row[c] += w * f[c];
    }
    std::copy_n(skip + static_cast<size_t>(i) * skip_width, in_width - known_width, row + known_width);
  }
  return ApplyMlp(mlp, rows.data(), n);
}

LeanVoteNetOutput LeanVoteNet::Forward(const float* points, int n, const LeanVoteNetGeometry& geometry) const {
  SMNET_CHECK(n >= options_.sa[0].num_centroids);
  SMNET_CHECK(geometry.centroids.size() == sa_.size() && geometry.grouped.size() == sa_.size());
  const int channels = options_.use_color ? 4 : 1;
  const std::vector<float> xyz = Positions(points, n), features = Features(points, n, channels);
  const auto grouping = [&](int l) { return Grouping{geometry.centroids[l], geometry.grouped[l]}; };
  const int w1 = sa_[0].mlp.back().out_width, w2 = sa_[1].mlp.back().out_width, w3 = sa_[2].mlp.back().out_width;
  const SetAbstractionResult l1 = RunSetAbstraction(sa_[0], grouping(0), xyz.data(), features.data(), channels);
  const SetAbstractionResult l2 = RunSetAbstraction(sa_[1], grouping(1), l1.xyz.data(), l1.features.data(), w1);
  const SetAbstractionResult l3 = RunSetAbstraction(sa_[2], grouping(2), l2.xyz.data(), l2.features.data(), w2);
  const SetAbstractionResult l4 = RunSetAbstraction(sa_[3], grouping(3), l3.xyz.data(), l3.features.data(), w3);
  const int s = options_.NumSeeds(), f = options_.SeedFeatureDim();
  const std::vector<float> f3 = RunFeaturePropagation(fp1_, options_.sa[2].num_centroids, geometry.fp1_nearest.data(),
                                                      geometry.fp1_weights.data(), l3.features.data(), w3,
                                                      l4.features.data(), sa_[3].mlp.back().out_width);
  LeanVoteNetOutput out;
  out.seed_xyz = l2.xyz;
  out.seed_features = RunFeaturePropagation(fp2_, s, geometry.fp2_nearest.data(), geometry.fp2_weights.data(),
                                            l2.features.data(), w2, f3.data(), fp1_.back().out_width);
  out.seed_indices.resize(static_cast<size_t>(s));
  for (int i = 0; i < s; ++i) {
    out.seed_indices[static_cast<size_t>(i)] =
        geometry.centroids[0][static_cast<size_t>(geometry.centroids[1][static_cast<size_t>(i)])];
  }

  // Votes: an offset and a feature residual per seed; features L2-normalised with a 1e-6 floor.
  const std::vector<float> residual = ApplyMlp(voting_, out.seed_features.data(), s);
  const int rw = voting_.back().out_width;
  out.vote_xyz.resize(static_cast<size_t>(s) * 3);
  out.vote_features.resize(static_cast<size_t>(s) * f);
  for (int i = 0; i < s; ++i) {
    const float* r = residual.data() + static_cast<size_t>(i) * rw;
    for (int a = 0; a < 3; ++a)
      out.vote_xyz[3 * static_cast<size_t>(i) + a] = out.seed_xyz[3 * static_cast<size_t>(i) + a] + r[a];
    float* v = out.vote_features.data() + static_cast<size_t>(i) * f;
    const float* seed = out.seed_features.data() + static_cast<size_t>(i) * f;
    double norm2 = 0.0;
    for (int c = 0; c < f; ++c) {
      v[c] = seed[c] + r[3 + c];
      norm2 += static_cast<double>(v[c]) * v[c];
    }
    const float inv = 1.0f / std::max(static_cast<float>(std::sqrt(norm2)), 1e-6f);
    for (int c = 0; c < f; ++c) v[c] *= inv;
  }

  // Proposals: vote clusters, their pooled features, two layers and the heads.
  std::vector<int32_t> cluster_centres;
  Group(aggregation_.options, out.vote_xyz.data(), s, &cluster_centres, &out.proposal_seed_indices);
  const SetAbstractionResult clusters = RunSetAbstraction(aggregation_, {cluster_centres, out.proposal_seed_indices},
                                                          out.vote_xyz.data(), out.vote_features.data(), f);
  out.proposal_xyz = clusters.xyz;
  const int p = options_.num_proposals;
  const DenseLayer& last = proposal_.back();
  std::vector<float> x(static_cast<size_t>(p) * proposal_[0].out_width),
      y(static_cast<size_t>(p) * proposal_[1].out_width);
  ApplyDense(proposal_[0], clusters.features.data(), p, x.data());
  ApplyDense(proposal_[1], x.data(), p, y.data());
  const int d = options_.proposal_mlp.back(), dw = proposal_[1].out_width;
  out.proposal_features.resize(static_cast<size_t>(p) * d);
  for (int i = 0; i < p; ++i)
    std::copy_n(y.data() + static_cast<size_t>(i) * dw, d, out.proposal_features.data() + static_cast<size_t>(i) * d);
  std::vector<float> heads(static_cast<size_t>(p) * last.out_width);
  ApplyDense(last, y.data(), p, heads.data());
  const int h = NumHeadOutputs();
  out.heads.resize(static_cast<size_t>(p) * h);
  for (int i = 0; i < p; ++i)
    std::copy_n(heads.data() + static_cast<size_t>(i) * last.out_width, h,
                out.heads.data() + static_cast<size_t>(i) * h);
  return out;
}

}  // namespace smnet::detect
