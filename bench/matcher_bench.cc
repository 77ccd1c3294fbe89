// 3D-SMNet matching speed on one core, as LearnedMatcher::Match runs it: the matcher network (projection,
// attention dustbins in both directions), then 100 double-precision Sinkhorn iterations and the mutual-best
// decoding, for two maps of n objects with 256-d descriptors (random weights: speed does not depend on
// them), with the paper's network sizes and with those of the shipped models/matcher-smnet.pt.
// Run: ./build/bin/matcher_bench   (issue 21's targets: 40 x 40 in at most 0.5 ms, 100 x 100 in 3 ms)
#include <benchmark/benchmark.h>

#include <torch/torch.h>

#include "server/match/learned_matchers.h"
#include "server/match/matcher_nets.h"
#include "server/match/optimal_transport.h"
#include "server/torch_io/cpu_threads.h"

namespace smnet::match {
namespace {

// range(0): objects per map; range(1): 0 for "sinkhorn" (one learned dustbin), 1 for "smnet" with the paper's
// sizes, 2 for "smnet" with the shipped model's; range(2): 0 for LibTorch's couplings (the reference), 1 for
// the lean ones LearnedMatcher runs. One core either way.
void BM_MatchMaps(benchmark::State& state) {
  torch_io::SetCpuThreads(1);
  torch::manual_seed(1);
  MatcherNetOptions options;
  if (state.range(1) == 2) options = LearnedMatcher("models/matcher-smnet.pt").options().net;
  options.kind = state.range(1) >= 1 ? "smnet" : "sinkhorn";
  MatcherNet net(options);
  net->eval();
  const int64_t n = state.range(0);
  const torch::Tensor a = torch::randn({n, options.descriptor_dim});
  const torch::Tensor b = torch::randn({n, options.descriptor_dim});
  const bool lean = state.range(2) == 1;
  const LeanMatcherNet engine = MakeLeanMatcherNet(net);
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    const Eigen::MatrixXd log_p =
        lean ? InferLogAssignment(engine, a.data_ptr<float>(), static_cast<int>(n), b.data_ptr<float>(), static_cast<int>(n))
             : InferLogAssignment(net, a, b);
    const std::vector<std::pair<int, int>> pairs = DecodeMutualBest(log_p, 0.2);
    benchmark::DoNotOptimize(pairs.data());
  }
  const std::string sizes = state.range(1) == 2 ? " shipped sizes" : state.range(1) == 1 ? " paper sizes" : "";
  state.SetLabel(options.kind + sizes + (lean ? " lean" : " torch"));
}
BENCHMARK(BM_MatchMaps)->ArgsProduct({{10, 40, 100}, {0, 1, 2}, {0, 1}})->Unit(benchmark::kMillisecond);

// The Sinkhorn iterations and decoding alone on n x n scores, the part this project wrote outside LibTorch.
void BM_Sinkhorn(benchmark::State& state) {
  const Eigen::Index n = state.range(0);
  const Eigen::MatrixXd scores = Eigen::MatrixXd::Random(n, n) * 5.0;
  const Eigen::VectorXd dustbins = Eigen::VectorXd::Constant(n, 1.0);
  for (auto _ : state) {
    const Eigen::MatrixXd log_p = SinkhornLogAssignment(scores, dustbins, dustbins, 1.0, 100);
    benchmark::DoNotOptimize(DecodeMutualBest(log_p, 0.2).data());
  }
}
BENCHMARK(BM_Sinkhorn)->Arg(40)->Arg(100)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace smnet::match

BENCHMARK_MAIN();
