// Time of the PointNet++ sampling and grouping operations on CPU at VoteNet's sizes, on a 20k-point
// cloud the size of one detection window (4 x 4 x 3 m).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <random>
#include <vector>

#include "server/detect/pointnet_ops.h"

namespace smnet::detect {
namespace {

constexpr int kNumPoints = 20000;
constexpr int kNumCentres = 2048;
constexpr int kNumKnown = 1024;
constexpr float kRadius = 0.2f;
constexpr int kGroupSize = 64;

// Cloud 0 fills the window uniformly; cloud 1 is a scanned room corner (floor and two walls, 1 cm
// noise), where balls on surfaces hold about k points as in real windows.
std::vector<float> MakeCloud(int kind) {
  std::mt19937_64 rng(7 + kind);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  std::uniform_int_distribution<int> surface(0, 2);
  std::vector<float> xyz;
  xyz.reserve(3 * kNumPoints);
  for (int i = 0; i < kNumPoints; ++i) {
    float p[3] = {4.0f * u(rng), 4.0f * u(rng), 3.0f * u(rng)};
    if (kind == 1) p[surface(rng)] = noise(rng);
    xyz.insert(xyz.end(), p, p + 3);
  }
  return xyz;
}

const std::vector<float>& Cloud(int kind) {
  static const std::vector<float> clouds[2] = {MakeCloud(0), MakeCloud(1)};
  return clouds[kind];
}

// The first `count` FPS picks of a cloud, as VoteNet's set abstraction and feature propagation see them.
std::vector<float> SampledPoints(const std::vector<float>& xyz, int count) {
  std::vector<float> sampled;
  for (const int32_t i : FurthestPointSample(xyz.data(), kNumPoints, count)) {
    sampled.insert(sampled.end(), xyz.begin() + 3 * i, xyz.begin() + 3 * i + 3);
  }
  return sampled;
}

void BM_FurthestPointSample(benchmark::State& state) {
  const std::vector<float>& xyz = Cloud(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    std::vector<int32_t> picks = FurthestPointSample(xyz.data(), kNumPoints, kNumCentres);
    benchmark::DoNotOptimize(picks.data());
  }
}

void BM_BallQuery(benchmark::State& state) {
  const std::vector<float>& xyz = Cloud(static_cast<int>(state.range(0)));
  const std::vector<float> centres = SampledPoints(xyz, kNumCentres);
  std::vector<int32_t> idx(static_cast<size_t>(kNumCentres) * kGroupSize);
  for (auto _ : state) {
    BallQuery(xyz.data(), kNumPoints, centres.data(), kNumCentres, kRadius, kGroupSize, idx.data());
    benchmark::DoNotOptimize(idx.data());
  }
}

void BM_ThreeNearest(benchmark::State& state) {
  const std::vector<float>& xyz = Cloud(static_cast<int>(state.range(0)));
  const std::vector<float> known = SampledPoints(xyz, kNumKnown);
  std::vector<int32_t> idx(3 * static_cast<size_t>(kNumPoints));
  std::vector<float> dist2(3 * static_cast<size_t>(kNumPoints));
  for (auto _ : state) {
    ThreeNearest(xyz.data(), kNumPoints, known.data(), kNumKnown, idx.data(), dist2.data());
    benchmark::DoNotOptimize(idx.data());
  }
}

void CloudArgs(benchmark::internal::Benchmark* benchmark) {
  benchmark->ArgName("room_corner")->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_FurthestPointSample)->Apply(CloudArgs);
// These two run on TBB's threads, so wall time is the measure.
BENCHMARK(BM_BallQuery)->Apply(CloudArgs)->UseRealTime();
BENCHMARK(BM_ThreeNearest)->Apply(CloudArgs)->UseRealTime();

}  // namespace
}  // namespace smnet::detect

BENCHMARK_MAIN();
