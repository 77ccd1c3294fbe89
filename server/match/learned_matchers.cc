#include "server/match/learned_matchers.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <iomanip>
#include <random>
#include <sstream>

#include <torch/torch.h>

#include "common/error.h"
#include "common/hungarian.h"
#include "common/options.h"
#include "server/match/hungarian_matchers.h"
#include "server/match/matcher_nets.h"
#include "server/match/optimal_transport.h"
#include "server/torch_io/cpu_threads.h"
#include "server/torch_io/model_archive.h"

namespace smnet::match {
namespace {

constexpr const char* kKind = "smnet.matcher";
constexpr int64_t kVersion = 1;
constexpr const char* kWhat = "matcher model";

bool IsTripletKind(const std::string& kind) { return kind == "h1l" || kind == "h2l" || kind == "h3l"; }

std::string IntList(const std::vector<int>& values) {
  std::ostringstream out;
  out << "[";
  for (size_t i = 0; i < values.size(); ++i) out << (i ? ", " : "") << values[i];
  out << "]";
  return out.str();
}

void GetInts(const OptionsNode& node, const char* key, std::vector<int>* values) {
  if (!node.Has(key)) return;
  std::vector<double> numbers;
  node.Get(key, &numbers);
  values->clear();
  for (double x : numbers) {
    if (x != static_cast<int>(x)) throw OptionsError(node.Where(key) + "expected whole numbers");
    values->push_back(static_cast<int>(x));
  }
}

// The options section that rebuilds `options` (the model file keeps it next to the weights).
std::string ToYaml(const LearnedMatcherOptions& options) {
  std::ostringstream out;
  out << std::setprecision(17) << "kind: " << options.kind << "\ndescriptor_dim: " << options.descriptor_dim
      << "\nprojection: " << IntList(options.projection) << "\nmatch_threshold: " << options.match_threshold
      << "\nnet: {projection_dim: " << options.net.projection_dim
      << ", attention_mlp: " << IntList(options.net.attention_mlp) << ", dustbin_mlp: " << IntList(options.net.dustbin_mlp)
      << ", sinkhorn_iterations: " << options.net.sinkhorn_iterations
      << ", initial_dustbin: " << options.net.initial_dustbin << "}\n";
  return out.str();
}

void ReadMatcherOptions(const OptionsNode& node, LearnedMatcherOptions* options) {
  node.Get("kind", &options->kind);
  node.Get("descriptor_dim", &options->descriptor_dim);
  GetInts(node, "projection", &options->projection);
  node.Get("match_threshold", &options->match_threshold);
  if (node.Has("net")) {
    const OptionsNode net = node.Child("net");
    net.Get("projection_dim", &options->net.projection_dim);
    GetInts(net, "attention_mlp", &options->net.attention_mlp);
    GetInts(net, "dustbin_mlp", &options->net.dustbin_mlp);
    net.Get("sinkhorn_iterations", &options->net.sinkhorn_iterations);
    net.Get("initial_dustbin", &options->net.initial_dustbin);
    net.CheckNoUnknownKeys();
  }
  // The network's own kind and input length follow the matcher's.
  options->net.kind = options->kind == "sinkhorn" ? "sinkhorn" : "smnet";
  options->net.descriptor_dim = options->descriptor_dim;
}

// H-nL's projection: linear layers with ReLU between them.
class ProjectionNetImpl : public torch::nn::Module {
 public:
  ProjectionNetImpl(int in, const std::vector<int>& widths) {
    for (size_t i = 0; i < widths.size(); ++i) {
      layers_->push_back(torch::nn::Linear(i == 0 ? in : widths[i - 1], widths[i]));
      if (i + 1 < widths.size()) layers_->push_back(torch::nn::ReLU());
    }
    register_module("layers", layers_);
  }
  torch::Tensor forward(const torch::Tensor& x) { return layers_->forward(x); }

 private:
  torch::nn::Sequential layers_;
};
TORCH_MODULE(ProjectionNet);

// The networks of one learned matcher: a projection (H-nL) or an optimal-transport net.
struct Networks {
  LearnedMatcherOptions options;
  ProjectionNet projection{nullptr};
  MatcherNet net{nullptr};

  explicit Networks(const LearnedMatcherOptions& o) : options(o) {
    if (IsTripletKind(o.kind)) {
      projection = ProjectionNet(o.descriptor_dim, o.projection);
    } else {
      net = MatcherNet(o.net);
    }
  }
  torch::nn::Module& module() { return projection ? static_cast<torch::nn::Module&>(*projection) : *net; }
};

torch::Tensor DescriptorTensor(const std::vector<Detection>& objects, int dim, const char* map) {
  torch::Tensor t = torch::empty({static_cast<int64_t>(objects.size()), dim});
  for (size_t i = 0; i < objects.size(); ++i) {
    if (static_cast<int>(objects[i].descriptor.size()) != dim) {
      throw InputError(std::string("matcher: object ") + std::to_string(i) + " of map " + map + " has a descriptor of " +
                       std::to_string(objects[i].descriptor.size()) + " values, expected " + std::to_string(dim));
    }
    std::copy(objects[i].descriptor.begin(), objects[i].descriptor.end(), t[static_cast<int64_t>(i)].data_ptr<float>());
  }
  return t;
}

void CheckEpisode(const MatchEpisode& e, int dim) {
  DescriptorTensor(e.a, dim, "A");
  DescriptorTensor(e.b, dim, "B");
  const int m = static_cast<int>(e.a.size()), n = static_cast<int>(e.b.size());
  auto bad = [&](const std::string& what) { throw InputError("matcher training episode " + e.id + ": " + what); };
  for (const auto& [i, j] : e.pairs) {
    if (i < 0 || i >= m || j < 0 || j >= n) bad("pair index out of range");
  }
  for (int i : e.unmatched_a) {
    if (i < 0 || i >= m) bad("unmatched A index out of range");
  }
  for (int j : e.unmatched_b) {
    if (j < 0 || j >= n) bad("unmatched B index out of range");
  }
}

torch::Tensor TripletLoss(ProjectionNet& projection, const std::vector<MatchEpisode>& episodes,
                          const std::vector<std::array<size_t, 4>>& triplets, size_t begin, size_t end, int dim,
                          double margin) {
  torch::Tensor anchors = torch::empty({static_cast<int64_t>(end - begin), dim});
  torch::Tensor positives = torch::empty_like(anchors), negatives = torch::empty_like(anchors);
  for (size_t k = begin; k < end; ++k) {
    const auto& [e, i, j, n] = triplets[k];
    const int64_t row = static_cast<int64_t>(k - begin);
    auto copy = [&](const std::vector<float>& d, torch::Tensor& to) { std::copy(d.begin(), d.end(), to[row].data_ptr<float>()); };
    copy(episodes[e].a[i].descriptor, anchors);
    copy(episodes[e].b[j].descriptor, positives);
    copy(episodes[e].b[n].descriptor, negatives);
  }
  const torch::Tensor fa = projection->forward(anchors), fp = projection->forward(positives),
                      fn = projection->forward(negatives);
  return torch::relu((fa - fp).norm(2, 1) - (fa - fn).norm(2, 1) + margin).mean();
}

}  // namespace

std::string LearnedMatcherName(const std::string& kind) {
  if (kind == "h1l") return "H-1L";
  if (kind == "h2l") return "H-2L";
  if (kind == "h3l") return "H-3L";
  if (kind == "sinkhorn") return "Sinkhorn";
  if (kind == "smnet") return "3D-SMNet";
  throw OptionsError("matcher kind must be h1l, h2l, h3l, sinkhorn or smnet, got '" + kind + "'");
}

void LearnedMatcherOptions::Check() const {
  LearnedMatcherName(kind);
  CheckOptionRange("LearnedMatcherOptions", "descriptor_dim", descriptor_dim, 1, 65536);
  if (IsTripletKind(kind)) {
    const size_t depth = static_cast<size_t>(kind[1] - '0');
    if (projection.size() != depth) {
      throw OptionsError("LearnedMatcherOptions.projection must have " + std::to_string(depth) + " widths for " + kind);
    }
    for (int w : projection) CheckOptionRange("LearnedMatcherOptions", "projection", w, 1, 65536);
  } else {
    net.Check();
    if (net.kind != (kind == "sinkhorn" ? "sinkhorn" : "smnet") || net.descriptor_dim != descriptor_dim) {
      throw OptionsError("LearnedMatcherOptions.net must have the matcher's kind and descriptor_dim");
    }
  }
  CheckOptionRange("LearnedMatcherOptions", "match_threshold", match_threshold, 0.0, 1.0);
}

MatcherTrainerOptions MatcherTrainerOptions::ForKind(const std::string& kind) {
  MatcherTrainerOptions options;
  options.matcher.kind = kind;
  options.matcher.net.kind = kind == "sinkhorn" ? "sinkhorn" : "smnet";
  if (kind == "h2l") options.matcher.projection = {256, 256};
  if (kind == "h3l") options.matcher.projection = {256, 256, 256};
  if (!IsTripletKind(kind)) {
    options.batch_size = 8;
    options.learning_rate = 5e-3;
  }
  return options;
}

void MatcherTrainerOptions::Check() const {
  matcher.Check();
  CheckOptionRange("MatcherTrainerOptions", "epochs", epochs, 1, 100000);
  CheckOptionRange("MatcherTrainerOptions", "batch_size", batch_size, 1, 100000);
  CheckOptionRange("MatcherTrainerOptions", "learning_rate", learning_rate, 1e-8, 1.0);
  CheckOptionRange("MatcherTrainerOptions", "triplet_margin", triplet_margin, 0.0, 100.0);
  CheckOptionRange("MatcherTrainerOptions", "threads", threads, 0, 1024);
}

void ReadOptions(const OptionsNode& node, MatcherTrainerOptions* options) {
  ReadMatcherOptions(node, &options->matcher);
  node.Get("epochs", &options->epochs);
  node.Get("batch_size", &options->batch_size);
  node.Get("learning_rate", &options->learning_rate);
  node.Get("triplet_margin", &options->triplet_margin);
  node.Get("threads", &options->threads);
  node.Get("device", &options->device);
  int64_t seed = static_cast<int64_t>(options->seed);
  node.Get("seed", &seed);
  options->seed = static_cast<uint64_t>(seed);
  node.CheckNoUnknownKeys();
  options->Check();
}

std::string MatcherTrainingSummary::BriefReport() const {
  std::ostringstream out;
  out << std::setprecision(4) << "matcher training: " << epoch_loss.size() << " epochs in " << seconds << " s";
  if (!epoch_loss.empty()) out << ", loss " << epoch_loss.front() << " -> " << epoch_loss.back();
  return out.str();
}

MatcherTrainingSummary TrainMatcher(const std::vector<MatchEpisode>& train, const MatcherTrainerOptions& options,
                                    const std::string& path) {
  options.Check();
  const int dim = options.matcher.descriptor_dim;
  for (const MatchEpisode& e : train) CheckEpisode(e, dim);
  torch_io::SetCpuThreads(options.threads);
  const auto start = std::chrono::steady_clock::now();
  torch::manual_seed(options.seed);
  std::mt19937_64 rng(options.seed);
  Networks nets(options.matcher);
  torch::optim::Adam adam(nets.module().parameters(), torch::optim::AdamOptions(options.learning_rate));
  MatcherTrainingSummary summary;
  const bool triplet = IsTripletKind(options.matcher.kind);
  for (int epoch = 0; epoch < options.epochs; ++epoch) {
    double loss_sum = 0.0;
    int batches = 0;
    if (triplet) {
      // Anchor: an A object with a match; positive: its match; negative: another B object of the episode.
      std::vector<std::array<size_t, 4>> triplets;
      for (size_t e = 0; e < train.size(); ++e) {
        const size_t n = train[e].b.size();
        if (n < 2) continue;
        for (const auto& [i, j] : train[e].pairs) {
          size_t negative = std::uniform_int_distribution<size_t>(0, n - 2)(rng);
          if (negative >= static_cast<size_t>(j)) ++negative;
          triplets.push_back({e, static_cast<size_t>(i), static_cast<size_t>(j), negative});
        }
      }
      if (triplets.empty()) throw InputError("matcher training: no episode has a matched pair and two B objects");
      std::shuffle(triplets.begin(), triplets.end(), rng);
      for (size_t begin = 0; begin < triplets.size(); begin += static_cast<size_t>(options.batch_size)) {
        const size_t end = std::min(triplets.size(), begin + static_cast<size_t>(options.batch_size));
        const torch::Tensor loss =
            TripletLoss(nets.projection, train, triplets, begin, end, dim, options.triplet_margin);
        adam.zero_grad();
        loss.backward();
        adam.step();
        loss_sum += loss.item<double>();
        ++batches;
      }
    } else {
      std::vector<size_t> order;
      for (size_t e = 0; e < train.size(); ++e) {
        const MatchEpisode& ep = train[e];
        if (!ep.pairs.empty() || !ep.unmatched_a.empty() || !ep.unmatched_b.empty()) order.push_back(e);
      }
      if (order.empty()) throw InputError("matcher training: every episode is empty");
      std::shuffle(order.begin(), order.end(), rng);
      for (size_t begin = 0; begin < order.size(); begin += static_cast<size_t>(options.batch_size)) {
        const size_t end = std::min(order.size(), begin + static_cast<size_t>(options.batch_size));
        torch::Tensor loss = torch::zeros({});
        for (size_t k = begin; k < end; ++k) {
          const MatchEpisode& e = train[order[k]];
          const auto out = nets.net->forward(DescriptorTensor(e.a, dim, "A"), DescriptorTensor(e.b, dim, "B"));
          loss = loss + MatchingLoss(out.log_p, e.pairs, e.unmatched_a, e.unmatched_b);
        }
        loss = loss / static_cast<double>(end - begin);
        adam.zero_grad();
        loss.backward();
        adam.step();
        loss_sum += loss.item<double>();
        ++batches;
      }
    }
    summary.epoch_loss.push_back(loss_sum / batches);
  }
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  torch::serialize::OutputArchive archive, weights;
  torch_io::WriteHeader(kKind, kVersion, &archive);
  archive.write("options", c10::IValue(ToYaml(options.matcher)));
  nets.module().save(weights);
  archive.write("weights", weights);
  torch_io::SaveArchive(archive, path);
  return summary;
}

struct LearnedMatcher::Impl {
  explicit Impl(const LearnedMatcherOptions& options) : nets(options) {}
  Networks nets;
  // The optimal-transport net's couplings on the lean kernels, built once its weights are loaded.
  std::unique_ptr<LeanMatcherNet> lean;
};

LearnedMatcher::LearnedMatcher(const std::string& path) {
  torch::serialize::InputArchive archive;
  torch_io::LoadArchive(path, &archive);
  torch_io::CheckHeader(&archive, kKind, kVersion, kWhat, path);
  const std::string yaml = torch_io::ReadString(&archive, "options", kWhat, path);
  LearnedMatcherOptions options;
  try {
    ReadMatcherOptions(OptionsNode::Parse(yaml, path + " options"), &options);
    options.Check();
  } catch (const OptionsError& e) {
    throw InputError(path + ": bad matcher options: " + e.what());
  }
  impl_ = std::make_unique<Impl>(options);
  try {
    torch::serialize::InputArchive weights;
    torch_io::ReadArchive(&archive, "weights", kWhat, path, &weights);
    impl_->nets.module().load(weights);
  } catch (const c10::Error& e) {
    throw InputError(path + ": weights do not fit the matcher options: " + e.what_without_backtrace());
  }
  impl_->nets.module().eval();
  if (impl_->nets.net) impl_->lean = std::make_unique<LeanMatcherNet>(MakeLeanMatcherNet(impl_->nets.net));
}

LearnedMatcher::~LearnedMatcher() = default;
LearnedMatcher::LearnedMatcher(LearnedMatcher&&) noexcept = default;
LearnedMatcher& LearnedMatcher::operator=(LearnedMatcher&&) noexcept = default;

std::string LearnedMatcher::name() const { return LearnedMatcherName(impl_->nets.options.kind); }
const LearnedMatcherOptions& LearnedMatcher::options() const { return impl_->nets.options; }

MatchResult LearnedMatcher::Match(const std::vector<Detection>& a, const std::vector<Detection>& b) const {
  return MatchWithThreshold(a, b, impl_->nets.options.match_threshold);
}

bool LearnedMatcher::HasThreshold() const { return !IsTripletKind(impl_->nets.options.kind); }

MatchResult LearnedMatcher::MatchWithThreshold(const std::vector<Detection>& a, const std::vector<Detection>& b,
                                               double threshold) const {
  torch::NoGradGuard no_grad;
  const LearnedMatcherOptions& options = impl_->nets.options;
  const torch::Tensor da = DescriptorTensor(a, options.descriptor_dim, "A");
  const torch::Tensor db = DescriptorTensor(b, options.descriptor_dim, "B");
  const int64_t m = da.size(0), n = db.size(0);
  Eigen::MatrixXd scores(m, n);
  std::vector<std::pair<int, int>> pairs;
  if (IsTripletKind(options.kind)) {
    ProjectionNet projection = impl_->nets.projection;
    const torch::Tensor distances =
        m > 0 && n > 0 ? torch::cdist(projection->forward(da), projection->forward(db)).to(torch::kDouble).contiguous()
                       : torch::zeros({m, n}, torch::kDouble);
    const Eigen::MatrixXd cost = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        distances.data_ptr<double>(), m, n);
    scores = -cost;
    const std::vector<int> assignment = SolveAssignment(cost);
    for (size_t i = 0; i < assignment.size(); ++i) {
      if (assignment[i] >= 0) pairs.emplace_back(static_cast<int>(i), assignment[i]);
    }
  } else {
    const Eigen::MatrixXd log_p = InferLogAssignment(*impl_->lean, da.data_ptr<float>(), static_cast<int>(m),
                                                     db.data_ptr<float>(), static_cast<int>(n));
    scores = log_p.topLeftCorner(m, n).array().exp().matrix();
    pairs = DecodeMutualBest(log_p, threshold);
  }
  return MakeMatchResult(std::move(scores), std::move(pairs));
}

std::unique_ptr<Matcher> MakeMatcher(const std::string& spec) {
  if (spec == "h-l2") return std::make_unique<HungarianL2Matcher>();
  if (spec.rfind("h-m=", 0) == 0) return std::make_unique<HungarianMahalanobisMatcher>(MahalanobisMetric::Read(spec.substr(4)));
  return std::make_unique<LearnedMatcher>(spec);
}

}  // namespace smnet::match
