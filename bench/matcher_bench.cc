// 3D-SMNet matching speed on one core: the matcher network (projection, attention dustbins in both
// directions), 100 log-domain Sinkhorn iterations and mutual-best decoding for two maps of n objects with
// 256-d descriptors, as LearnedMatcher::Match runs them (weights are random: speed does not depend on them).
// Run: ./build/bin/matcher_bench --benchmark_min_time=1   (issue target: 40 x 40 in at most 2 ms)
#include <benchmark/benchmark.h>

#include <torch/torch.h>

#include "server/match/matcher_nets.h"

namespace smnet::match {
namespace {

// range(0): objects per map; range(1): 0 for "sinkhorn" (one learned dustbin), 1 for "smnet".
void BM_MatchMaps(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::manual_seed(1);
  MatcherNetOptions options;
  options.kind = state.range(1) == 1 ? "smnet" : "sinkhorn";
  MatcherNet net(options);
  net->eval();
  const int64_t n = state.range(0);
  const torch::Tensor a = torch::randn({n, options.descriptor_dim});
  const torch::Tensor b = torch::randn({n, options.descriptor_dim});
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    const MatcherNetImpl::Output out = net->forward(a, b);
    const std::vector<std::pair<int, int>> pairs = DecodeMutualBest(out.log_p, 0.2);
    benchmark::DoNotOptimize(pairs.data());
  }
  state.SetLabel(options.kind);
}
BENCHMARK(BM_MatchMaps)->Args({10, 1})->Args({40, 0})->Args({40, 1})->Args({100, 1})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace smnet::match

BENCHMARK_MAIN();
